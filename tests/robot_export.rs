//! The files tracking pipelines load, loaded as they load them: `reindiffuse retarget --csv`
//! through BeyondMimic's `np.loadtxt(file, delimiter=",")` (HybridRobotics/whole_body_tracking
//! `scripts/csv_to_npz.py`), `--gmr` through GMR's `load_robot_motion` (YanjieZe/GMR
//! `general_motion_retargeting/data_loader.py`, its body copied verbatim below), both against
//! TRAJ.json, in the test Python (`REINDIFFUSE_PYTHON`: numpy and nothing else); `generate`'s
//! `[N, T, 22, 3]` batches through `--index`; and feet given by sole frames without geometry
//! (TALOS's `left_sole_link`, `urdf/talos_soles.yaml`).
mod common;
use ndarray::{Array3, Axis};
use rand::SeedableRng;
use reindiffuse::motion::io::write_npy;
use reindiffuse::robot::ik::lowest_point_z;
use reindiffuse::robot::{JointMap, Target};
use reindiffuse::synth::{families::Family, generate_family};
use std::path::{Path, PathBuf};
use std::process::Output;

/// The tracking-policy rate.
const RATE_HZ: f64 = 50.0;
/// The G1's movable joints.
const G1_DOFS: usize = 29;
/// How far a planted foot's lowest collision point may be from the ground at the median, metres:
/// the targets aim the median planted frame at it.
const PLANTED_FOOT_TOLERANCE_M: f64 = 0.005;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn map_path(name: &str) -> PathBuf {
    root().join("urdf").join(name)
}

/// The real HumanML3D motion 012314, or `None` (printed) without ../shared.
fn real() -> Option<Array3<f32>> {
    let p = common::shared("reference/humanml3d/new_joints/012314.npy")?;
    Some(
        reindiffuse::motion::io::read_npy(&p)
            .unwrap()
            .into_dimensionality()
            .unwrap(),
    )
}

/// A corpus walk (exists without ../shared).
fn procedural() -> Array3<f32> {
    let mut rng = rand::rngs::StdRng::seed_from_u64(7);
    generate_family(Family::Walk, &mut rng).joints
}

fn real_or_procedural() -> Array3<f32> {
    real().unwrap_or_else(|| {
        eprintln!("../shared absent: a corpus walk instead of 012314");
        procedural()
    })
}

fn python() -> Option<std::ffi::OsString> {
    let p = std::env::var_os("REINDIFFUSE_PYTHON");
    if p.is_none() {
        eprintln!("skipping the Python loads: REINDIFFUSE_PYTHON is unset (numpy peer)");
    }
    p
}

fn run(args: &[&std::ffi::OsStr]) -> Output {
    let o = common::reindiffuse().args(args).output().unwrap();
    eprintln!(
        "reindiffuse {:?}: {}{}",
        args,
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

fn save(dir: &Path, name: &str, a: ndarray::ArrayD<f32>) -> PathBuf {
    let p = dir.join(name);
    write_npy(&p, &a).unwrap();
    p
}

/// The consumers' loads, against TRAJ.json: argv = TRAJ.json, CSV, pickle, rate.
const CONSUMERS_PY: &str = r#"
import json, pickle, sys, warnings
import numpy as np

# A numpy that warns about the pickle (e.g. a deprecated module path) fails the test.
warnings.simplefilter("error")
traj_path, csv_path, pkl_path, rate = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
def read_json(path):
    with open(path) as f:
        return json.load(f)

traj = read_json(traj_path)
names = traj["joint_names"]
frames = traj["frames"]
T, n = len(frames), len(names)
root_pos = np.array([f["root"]["position"] for f in frames], dtype=np.float64)
root_rot = np.array([f["root"]["orientation"] for f in frames], dtype=np.float64)  # xyzw
dof_pos = np.array([[f["positions"][j] for j in names] for f in frames], dtype=np.float64)
tol = 1e-8

# BeyondMimic, scripts/csv_to_npz.py MotionLoader._load_motion (frame_range None).
motion = np.loadtxt(csv_path, delimiter=",")
assert motion.shape == (T, 7 + n), motion.shape
assert np.abs(motion[:, :3] - root_pos).max() <= tol
assert np.abs(motion[:, 3:7] - root_rot).max() <= tol
assert np.abs(motion[:, 7:] - dof_pos).max() <= tol
side = read_json(csv_path + ".json")
assert side["fps"] == rate and side["frames"] == T, side
assert side["joint_names"] == names and side["columns"][7:] == names, side["columns"]
assert f"--input_fps {rate}" in side["consumer_hint"], side["consumer_hint"]

# GMR, general_motion_retargeting/data_loader.py, verbatim.
def load_robot_motion(motion_file):
    """
    Load robot motion data from a pickle file.
    """
    with open(motion_file, "rb") as f:
        motion_data = pickle.load(f)
        motion_fps = motion_data["fps"]
        motion_root_pos = motion_data["root_pos"]
        motion_root_rot = motion_data["root_rot"][:, [3, 0, 1, 2]] # from xyzw to wxyz
        motion_dof_pos = motion_data["dof_pos"]
        motion_local_body_pos = motion_data["local_body_pos"]
        motion_link_body_list = motion_data["link_body_list"]
    return motion_data, motion_fps, motion_root_pos, motion_root_rot, motion_dof_pos, motion_local_body_pos, motion_link_body_list

data, fps, rpos, rrot_wxyz, dpos, lbp, lbl = load_robot_motion(pkl_path)
assert sorted(data) == sorted(
    ["fps", "root_pos", "root_rot", "dof_pos", "local_body_pos", "link_body_list"]), sorted(data)
assert fps == rate and type(fps) is int, (fps, type(fps))
for key, want, shape in [("root_pos", root_pos, (T, 3)), ("root_rot", root_rot, (T, 4)),
                         ("dof_pos", dof_pos, (T, n))]:
    a = data[key]
    assert type(a) is np.ndarray and a.dtype == np.float64 and a.shape == shape, (key, a)
    assert a.flags.c_contiguous and a.flags.writeable, (key, a.flags)
    assert np.abs(a - want).max() <= tol, key
assert np.abs(np.linalg.norm(data["root_rot"], axis=1) - 1.0).max() < 1e-9
assert np.abs(rrot_wxyz - root_rot[:, [3, 0, 1, 2]]).max() <= tol
assert lbp is None and lbl is None
print(f"consumers ok: {T} frames, {n} joints, numpy {np.__version__}")
"#;

/// Retargets `joints` to the G1 at 50 Hz with `--csv` and `--gmr` and loads both files as their
/// consumers do.
fn exports_load_as_their_consumers_load_them(joints: Array3<f32>, what: &str) {
    let dir = tempfile::tempdir().unwrap();
    let input = save(dir.path(), "x.npy", joints.into_dyn());
    let (traj, csv, pkl) = (
        dir.path().join("x_g1.json"),
        dir.path().join("x_g1.csv"),
        dir.path().join("x_g1.pkl"),
    );
    let o = run(&[
        "retarget".as_ref(),
        input.as_os_str(),
        "--robot".as_ref(),
        map_path("g1.yaml").as_os_str(),
        "-o".as_ref(),
        traj.as_os_str(),
        "--rate".as_ref(),
        "50".as_ref(),
        "--csv".as_ref(),
        csv.as_os_str(),
        "--gmr".as_ref(),
        pkl.as_os_str(),
    ]);
    assert!(o.status.success(), "{what}: retarget failed");
    let out = String::from_utf8_lossy(&o.stdout);
    // The rate where the user sees it.
    assert!(
        out.contains(&format!(
            "wrote {} (50 Hz: csv_to_npz.py --input_fps 50)",
            csv.display()
        )),
        "{what}: {out}"
    );
    assert!(out.contains("fps 50"), "{what}: {out}");
    let text = std::fs::read_to_string(&csv).unwrap();
    assert!(
        text.lines().all(|l| l.split(',').count() == 7 + G1_DOFS),
        "{what}: a CSV row is not 36 columns"
    );
    let Some(py) = python() else { return };
    let o = std::process::Command::new(py)
        .arg("-c")
        .arg(CONSUMERS_PY)
        .args([&traj, &csv, &pkl])
        .arg(format!("{RATE_HZ}"))
        .output()
        .unwrap();
    eprintln!(
        "{what}: {}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(o.status.success(), "{what}: a consumer could not load it");
}

#[test]
fn the_real_motions_csv_and_pickle_load_in_beyondmimic_and_gmr() {
    let Some(j) = real() else { return };
    exports_load_as_their_consumers_load_them(j, "012314 -> G1");
}

#[test]
fn a_corpus_walks_csv_and_pickle_load_in_beyondmimic_and_gmr() {
    exports_load_as_their_consumers_load_them(procedural(), "corpus walk -> G1");
}

#[test]
fn a_header_row_only_behind_its_flag() {
    let dir = tempfile::tempdir().unwrap();
    let input = save(dir.path(), "x.npy", procedural().into_dyn());
    let (traj, csv, pkl) = (
        dir.path().join("t.json"),
        dir.path().join("h.csv"),
        dir.path().join("r.pkl"),
    );
    let o = run(&[
        "retarget".as_ref(),
        input.as_os_str(),
        "-o".as_ref(),
        traj.as_os_str(),
        "--csv".as_ref(),
        csv.as_os_str(),
        "--csv-header".as_ref(),
    ]);
    assert!(o.status.success());
    let text = std::fs::read_to_string(&csv).unwrap();
    let header = text.lines().next().unwrap();
    assert!(header.starts_with("root_x,root_y,root_z,root_qx,root_qy,root_qz,root_qw,"));
    // The t2m humanoid at its own 20 fps: the rate printed is the motion's.
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("(20 Hz: csv_to_npz.py --input_fps 20)"),
        "no rate printed"
    );
    // A rate BeyondMimic's integer --input_fps cannot take is said so.
    let o = run(&[
        "retarget".as_ref(),
        input.as_os_str(),
        "-o".as_ref(),
        traj.as_os_str(),
        "--rate".as_ref(),
        "29.97".as_ref(),
        "--csv".as_ref(),
        csv.as_os_str(),
        "--gmr".as_ref(),
        pkl.as_os_str(),
    ]);
    assert!(o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("warning") && err.contains("not an integer"),
        "{err}"
    );
    // GMR's fps is then a float (an int only when the rate is integral).
    let Some(py) = python() else { return };
    let o = std::process::Command::new(py)
        .arg("-c")
        .arg(
            "import pickle, sys\n\
             with open(sys.argv[1], 'rb') as f:\n    fps = pickle.load(f)['fps']\n\
             assert type(fps) is float and fps == 29.97, fps",
        )
        .arg(&pkl)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn generates_batches_retarget_and_check_by_index() {
    let j = real_or_procedural();
    // Sample 1 is sample 0 moved 0.5 m along HumanML3D's x.
    let mut shifted = j.clone();
    shifted.index_axis_mut(Axis(2), 0).mapv_inplace(|x| x + 0.5);
    let batch = ndarray::stack(Axis(0), &[j.view(), shifted.view()]).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let batch_p = save(dir.path(), "batch.npy", batch.into_dyn());
    let slice_p = save(dir.path(), "slice.npy", shifted.into_dyn());
    let g1 = map_path("g1.yaml");
    let retarget = |input: &Path, index: &str, out: &str| {
        let o = dir.path().join(out);
        let r = run(&[
            "retarget".as_ref(),
            input.as_os_str(),
            "--index".as_ref(),
            index.as_ref(),
            "--robot".as_ref(),
            g1.as_os_str(),
            "--rate".as_ref(),
            "50".as_ref(),
            "-o".as_ref(),
            o.as_os_str(),
        ]);
        (r, o)
    };
    let (r, from_batch) = retarget(&batch_p, "1", "b1.json");
    assert!(r.status.success());
    let (r, from_slice) = retarget(&slice_p, "0", "s.json");
    assert!(r.status.success());
    let (r, first) = retarget(&batch_p, "0", "b0.json");
    assert!(r.status.success());
    let read = |p: &Path| std::fs::read(p).unwrap();
    assert_eq!(
        read(&from_batch),
        read(&from_slice),
        "--index 1 is not the [T, 22, 3] slice's trajectory"
    );
    assert_ne!(read(&first), read(&from_batch), "--index picked nothing");
    let (r, _) = retarget(&batch_p, "5", "b5.json");
    assert!(!r.status.success());
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("--index 5") && err.contains("holds 2 motions"),
        "{err}"
    );
    // `check` reads the same way.
    let check = |input: &Path, index: &str| {
        run(&[
            "check".as_ref(),
            input.as_os_str(),
            "--index".as_ref(),
            index.as_ref(),
            "--json".as_ref(),
        ])
    };
    let (a, b) = (check(&batch_p, "1"), check(&slice_p, "0"));
    assert!(a.status.success() && b.status.success());
    assert_eq!(a.stdout, b.stdout);
    let bad = check(&batch_p, "2");
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--index 2"));
}

#[test]
fn talos_with_its_sole_frames_stands_on_the_ground_like_its_ankle_map() {
    let soles = JointMap::load(map_path("talos_soles.yaml")).unwrap();
    let ankles = JointMap::load(map_path("talos.yaml")).unwrap();
    let name = |m: &JointMap, l: usize| m.robot.links[l].name.clone();
    assert_eq!(
        soles.soles.map(|l| name(&soles, l)),
        ["left_sole_link", "right_sole_link"]
    );
    // The geometry is the link each sole frame is fixed to; the ankle map's soles are its feet.
    assert_eq!(soles.feet, ankles.feet);
    assert_eq!(ankles.soles, ankles.feet);
    // TALOS's sole frames are its soles: at rest each lies on the bottom of its foot's geometry.
    let rest = soles.rest_poses();
    for side in 0..2 {
        let (foot, sole) = (soles.feet[side], soles.soles[side]);
        let gap = rest[sole].translation.z - lowest_point_z(&soles.robot, foot, &rest[foot]);
        eprintln!(
            "{}: {gap:.5} m above its foot's lowest point at rest",
            name(&soles, sole)
        );
        assert!(gap.abs() < 1e-3, "{}: {gap} m", name(&soles, sole));
    }
    let j = real_or_procedural();
    let ta = Target::Mapped(Box::new(soles.clone()));
    let traj = ta.retarget(j.view(), 20.0, Some(RATE_HZ)).unwrap();
    let reference = Target::Mapped(Box::new(ankles))
        .retarget(j.view(), 20.0, Some(RATE_HZ))
        .unwrap();
    let e = &traj.fk_error;
    eprintln!(
        "TALOS (sole frames) 012314: error mean {:.4} m, max {:.4} m; ankle map {:.4} / {:.4}",
        e.mean_m, e.max_m, reference.fk_error.mean_m, reference.fk_error.max_m
    );
    // Same quality as the ankle map (the same geometry carries the feet).
    assert!((e.mean_m - reference.fk_error.mean_m).abs() < 1e-9);
    assert!((e.max_m - reference.fk_error.max_m).abs() < 1e-9);
    assert_eq!(traj.limits.as_ref().unwrap().position_violations, 0);
    // Feet on the ground: no collision point below it; on frames where the human foot is planted
    // (the map's own contact test on the 20 fps input; 20 fps frame t is 50 Hz frame 2.5 t) the
    // foot's lowest point is at the ground; the sole frames ride with their ankle links.
    let contact = soles.targets(j.view(), 20.0).unwrap().contact;
    let mut heights = vec![];
    let mut poses = vec![];
    let (mut lowest, mut planted, mut worst_planted) = (f64::INFINITY, 0, 0.0f64);
    for (t50, f) in traj.frames.iter().enumerate() {
        soles
            .robot
            .forward_kinematics(&f.root.isometry(), &f.positions, &mut poses);
        for (side, (&foot, &sole)) in soles.feet.iter().zip(&soles.soles).enumerate() {
            let z = lowest_point_z(&soles.robot, foot, &poses[foot]);
            lowest = lowest.min(z);
            // The sole frame is the foot link's pose times the fixed joint's origin.
            let want = poses[foot] * soles.robot.links[sole].origin;
            assert!((poses[sole].translation.vector - want.translation.vector).norm() < 1e-12);
            assert!(poses[sole].rotation.angle_to(&want.rotation) < 1e-12);
            // 50 Hz frames that fall on a 20 fps input frame.
            if t50 % 5 == 0 && contact[t50 * 2 / 5][side] {
                planted += 1;
                worst_planted = worst_planted.max(z.abs());
                heights.push(z);
            }
        }
    }
    heights.sort_by(f64::total_cmp);
    let q = |f: f64| heights[((heights.len() - 1) as f64 * f).round() as usize];
    eprintln!(
        "TALOS (sole frames): lowest collision point {lowest:.5} m; {planted} planted foot-frames \
         (50 Hz frames on a 20 fps input frame), height above the ground median {:.4} m, 75th \
         percentile {:.4} m, 90th {:.4} m, max {worst_planted:.4} m",
        q(0.5),
        q(0.75),
        q(0.9)
    );
    assert!(lowest >= -1e-9, "a foot {lowest:.5} m into the ground");
    assert!(planted > 10, "only {planted} planted foot-frames");
    // The targets aim the median planted frame at the ground (`JointMap::targets`); every
    // planted frame there is the stance-foot work of the IK, not the map's.
    assert!(
        q(0.5).abs() < PLANTED_FOOT_TOLERANCE_M,
        "planted feet {:.4} m from the ground at the median",
        q(0.5)
    );
    // Same quality as the ankle map: the same trajectory, frame for frame.
    assert_eq!(
        serde_json::to_string(&traj).unwrap(),
        serde_json::to_string(&reference).unwrap(),
        "the sole-frame map retargets differently from urdf/talos.yaml"
    );
    // The ground scene takes the geometry of the sole frames' links too.
    let mut scene = reindiffuse::physics::GroundScene::new(Default::default());
    let r = scene.check_mapped(&soles, &traj).unwrap();
    assert_eq!(r.frames, traj.frames.len());
    assert!(
        r.ground_penetration_max_m < 1e-4,
        "{}",
        r.ground_penetration_max_m
    );
}

#[test]
fn a_foot_frame_without_geometry_up_its_fixed_chain_is_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let good = std::fs::read_to_string(map_path("g1.yaml")).unwrap();
    let feet = "feet: {left: left_ankle_roll_link, right: right_ankle_roll_link}";
    assert!(good.contains(feet));
    let cases = [
        // Fixed to the pelvis, which has no collision geometry either (the root).
        (
            "imu_in_pelvis",
            &["imu_in_pelvis", "no collision geometry", "pelvis"][..],
        ),
        // No geometry, behind a revolute joint.
        ("waist_yaw_link", &["waist_yaw_link", "waist_yaw_joint"][..]),
        // Geometry, but no body follows the link: the ground scene's joint signals could not.
        (
            "left_ankle_pitch_link",
            &["left_ankle_pitch_link", "no body maps"][..],
        ),
    ];
    for (frame, needles) in cases {
        let p = dir.path().join("bad.yaml");
        let text = good.replace(
            feet,
            &format!("feet: {{left: {frame}, right: right_ankle_roll_link}}"),
        );
        std::fs::write(&p, text).unwrap();
        let err = format!("{:#}", JointMap::load(&p).unwrap_err());
        eprintln!("{frame}: {err}");
        for n in needles {
            assert!(err.contains(n), "{frame}: `{n}` not in: {err}");
        }
        assert!(err.contains("feet.left"), "{err}");
    }
}
