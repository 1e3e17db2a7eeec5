//! The dynamics check (`robot::dynamics`) on the Unitree G1 (urdf/g1.yaml): its rigid-body
//! dynamics against Pinocchio (centre of mass, centroidal momentum, floating-base inverse
//! dynamics on random states, 1e-6 relative), its contact problem against scipy (the same
//! least squares over linear friction pyramids), planted faults caught (a lean past the toes, a
//! pelvis floating in the air, an arm swing beyond the effort limits) and clean motions passing
//! what is robust with today's retarget (docs/robot.md, "Dynamic feasibility").
mod common;
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use reindiffuse::robot::dynamics::{
    inverse_dynamics, DynamicsModel, DynamicsParams, DynamicsReport, FloatingState, Workspace,
    GRAVITY_MPS2,
};
use reindiffuse::robot::{FkError, JointMap, RootPose, Target, TrajFrame, Trajectory};
use reindiffuse::synth::{families::Family, generate_family};
use serde_json::{json, Value};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

/// The tracking-policy rate.
const RATE_HZ: f64 = 50.0;

fn g1_map() -> JointMap {
    JointMap::load(Path::new(env!("CARGO_MANIFEST_DIR")).join("urdf/g1.yaml")).unwrap()
}

/// `$REINDIFFUSE_PYTHON`, or `None` with the reason printed (the test then skips).
fn python() -> Option<PathBuf> {
    match std::env::var_os("REINDIFFUSE_PYTHON") {
        Some(p) => Some(PathBuf::from(p)),
        None => {
            eprintln!(
                "skipping: REINDIFFUSE_PYTHON is not set (bash scripts/setup-test.sh, then \
                 REINDIFFUSE_PYTHON=$PWD/.deps/pyenv/bin/python)"
            );
            None
        }
    }
}

/// Runs `tests/py/SCRIPT` with `input` on stdin; its stdout as JSON.
fn run_py(py: &Path, script: &str, input: &Value) -> Value {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/py")
        .join(script);
    let mut child = Command::new(py)
        .arg(&path)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .unwrap();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(input.to_string().as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "{script} failed");
    serde_json::from_slice(&out.stdout).unwrap()
}

fn rel_error(a: &[f64], b: &[f64]) -> f64 {
    let d: f64 = a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum();
    let n: f64 = b.iter().map(|y| y * y).sum();
    (d / n.max(1e-300)).sqrt()
}

#[test]
fn rigid_body_dynamics_match_pinocchio_on_random_states() {
    let Some(py) = python() else { return };
    let map = g1_map();
    let robot = &map.robot;
    let mut rng = rand::rngs::StdRng::seed_from_u64(33);
    let mut ws = Workspace::default();
    let (mut states, mut ours) = (vec![], vec![]);
    let n = robot.num_dofs();
    for _ in 0..16 {
        let root = Isometry3::from_parts(
            Translation3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(0.4..1.0),
            ),
            UnitQuaternion::from_quaternion(Quaternion::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            )),
        );
        let q: Vec<f64> = robot
            .dof_links
            .iter()
            .map(|&l| {
                let [lo, hi] = robot.links[l].limits;
                rng.random_range(lo..hi)
            })
            .collect();
        let mut r6 = |s: f64| -> [f64; 6] { std::array::from_fn(|_| rng.random_range(-s..s)) };
        let (v, a) = (r6(2.0), r6(10.0));
        let qd: Vec<f64> = (0..n).map(|_| rng.random_range(-4.0..4.0)).collect();
        let qdd: Vec<f64> = (0..n).map(|_| rng.random_range(-40.0..40.0)).collect();
        let s = FloatingState {
            root,
            q: &q,
            base_velocity: v,
            qd: &qd,
            base_acceleration: a,
            qdd: &qdd,
        };
        ours.push(inverse_dynamics(robot, &s, &mut ws));
        let named = |x: &[f64]| -> Value {
            robot
                .joint_names
                .iter()
                .zip(x)
                .map(|(k, v)| (k.clone(), json!(v)))
                .collect::<serde_json::Map<_, _>>()
                .into()
        };
        let c = root.rotation.coords;
        states.push(json!({
            "root_pos": root.translation.vector.as_slice(),
            "root_quat_xyzw": [c.x, c.y, c.z, c.w],
            "q": named(&q), "v": v, "qd": named(&qd), "a": a, "qdd": named(&qdd),
        }));
    }
    let reply = run_py(
        &py,
        "pin_dynamics.py",
        &json!({"urdf": map.urdf_path, "states": states}),
    );
    let vec = |v: &Value| -> Vec<f64> {
        v.as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    };
    let mass = reindiffuse::robot::dynamics::mass_properties(robot).mass_kg;
    let (mut worst_com, mut worst_h, mut worst_tau) = (0.0f64, 0.0f64, 0.0f64);
    for (mine, pin) in ours.iter().zip(reply.as_array().unwrap()) {
        assert!((pin["mass"].as_f64().unwrap() - mass).abs() < 1e-9 * mass);
        worst_com = worst_com.max(rel_error(mine.com_m.as_slice(), &vec(&pin["com"])));
        worst_h = worst_h.max(rel_error(&mine.centroidal_momentum, &vec(&pin["hg"])));
        let mut tau_pin = vec(&pin["tau_base"]);
        tau_pin.extend(
            robot
                .joint_names
                .iter()
                .map(|k| pin["tau"][k].as_f64().unwrap()),
        );
        let mut tau = mine.base_wrench.to_vec();
        tau.extend(&mine.joint_torques);
        worst_tau = worst_tau.max(rel_error(&tau, &tau_pin));
    }
    eprintln!(
        "G1 vs Pinocchio, 16 random states: mass {mass:.4} kg, relative error CoM {worst_com:.2e}, \
         centroidal momentum {worst_h:.2e}, inverse dynamics {worst_tau:.2e}"
    );
    assert!(worst_com < 1e-6, "centre of mass {worst_com:.2e}");
    assert!(worst_h < 1e-6, "centroidal momentum {worst_h:.2e}");
    assert!(worst_tau < 1e-6, "inverse dynamics {worst_tau:.2e}");
}

/// A trajectory of the G1 holding one configuration per frame (root pose, joints) at 50 Hz.
fn trajectory(map: &JointMap, frames: Vec<(Isometry3<f64>, Vec<f64>)>) -> Trajectory {
    Trajectory {
        joint_names: map.robot.joint_names.clone(),
        link_names: vec![],
        fps: RATE_HZ,
        frames: frames
            .into_iter()
            .enumerate()
            .map(|(k, (root, q))| {
                let c = root.rotation.coords;
                TrajFrame {
                    t_s: k as f64 / RATE_HZ,
                    root: RootPose {
                        position: root.translation.vector.into(),
                        orientation: [c.x, c.y, c.z, c.w],
                    },
                    positions: q,
                    links: vec![],
                }
            })
            .collect(),
        fk_error: FkError::default(),
        limits: None,
    }
}

/// The lowest sole point of either foot for a root pose and configuration, metres.
fn lowest_sole_z(model: &DynamicsModel, root: &Isometry3<f64>, q: &[f64]) -> f64 {
    let mut poses = vec![];
    model.robot.forward_kinematics(root, q, &mut poses);
    (0..2)
        .flat_map(|k| {
            let pose = poses[model.feet[k]];
            model.foot_points[k].iter().map(move |p| p.world(&pose).z)
        })
        .fold(f64::INFINITY, f64::min)
}

/// The rest pose standing on the floor (soles at z = 0).
fn standing(map: &JointMap, model: &DynamicsModel) -> (Isometry3<f64>, Vec<f64>) {
    let q = map.rest_configuration();
    let mut root = Isometry3::identity();
    root.translation.vector.z = -lowest_sole_z(model, &root, &q);
    (root, q)
}

fn report(model: &DynamicsModel, traj: &Trajectory, what: &str) -> DynamicsReport {
    let r = model.check(traj, &DynamicsParams::default()).unwrap();
    let s = &r.summary;
    eprintln!(
        "{what}: {} frames ({} flight), residual contact mean {:.3} p95 {:.3} max {:.3}, flight \
         mean {:.3}, ZMP outside mean {:.3} m p95 {:.3} max {:.3} ({:.0}% of contact frames over), \
         effort max {:.2} ({} frame {}), feasible {}",
        s.frames,
        s.flight_frames,
        s.residual_contact.mean,
        s.residual_contact.p95,
        s.residual_contact.max,
        s.residual_flight.mean,
        s.zmp_outside_m.mean,
        s.zmp_outside_m.p95,
        s.zmp_outside_m.max,
        100.0 * s.zmp_outside_fraction,
        s.max_effort_ratio,
        s.max_effort_joint,
        s.max_effort_frame,
        s.feasible
    );
    r
}

#[test]
fn standing_still_is_feasible_and_balanced() {
    let map = g1_map();
    let model = DynamicsModel::from_map(&map).unwrap();
    let pose = standing(&map, &model);
    let r = report(&model, &trajectory(&map, vec![pose; 20]), "standing");
    for f in &r.per_frame {
        assert_eq!(f.feet_in_contact, [true, true]);
        // The floor carries the weight: no residual, the ZMP is the CoM's ground projection.
        assert!(
            f.residual_force_fraction < 1e-6,
            "{}",
            f.residual_force_fraction
        );
        let z = f.zmp_m.unwrap();
        assert!((z[0] - f.com_m[0]).abs() < 1e-9 && (z[1] - f.com_m[1]).abs() < 1e-9);
        assert_eq!(f.zmp_outside_m, Some(0.0));
        let fz: f64 = f.contact_forces_n.iter().map(|c| c[2]).sum();
        assert!((fz - model.mass_kg * GRAVITY_MPS2).abs() < 1e-3 * fz);
    }
    assert!(r.feasible());
}

#[test]
fn a_lean_past_the_toes_is_caught() {
    let map = g1_map();
    let model = DynamicsModel::from_map(&map).unwrap();
    let (root0, q) = standing(&map, &model);
    let mut poses = vec![];
    // Tip the whole robot forward about its toe line until the CoM is 20 cm beyond the toes.
    let toe_x = |root: &Isometry3<f64>, poses: &mut Vec<Isometry3<f64>>| {
        model.robot.forward_kinematics(root, &q, poses);
        (0..2)
            .flat_map(|k| model.foot_points[k].iter().map(move |p| (k, p)))
            .map(|(k, p)| p.world(&poses[model.feet[k]]).x)
            .fold(f64::NEG_INFINITY, f64::max)
    };
    let pivot = Vector3::new(toe_x(&root0, &mut poses), 0.0, 0.0);
    let tipped = |theta: f64| {
        let r = Isometry3::from_parts(
            Translation3::from(pivot),
            UnitQuaternion::from_axis_angle(&Vector3::y_axis(), theta),
        ) * Isometry3::translation(-pivot.x, 0.0, 0.0)
            * root0;
        let mut r = r;
        r.translation.vector.z -= lowest_sole_z(&model, &r, &q);
        r
    };
    let beyond = |theta: f64, poses: &mut Vec<Isometry3<f64>>| {
        let r = tipped(theta);
        let toe = toe_x(&r, poses);
        reindiffuse::robot::dynamics::center_of_mass(&model.robot, poses).x - toe
    };
    let (mut lo, mut hi) = (0.0, 1.2);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if beyond(mid, &mut poses) < 0.2 {
            lo = mid
        } else {
            hi = mid
        }
    }
    let root = tipped(lo);
    let r = report(
        &model,
        &trajectory(&map, vec![(root, q.clone()); 25]),
        "lean, CoM 20 cm past the toes",
    );
    for f in &r.per_frame {
        assert!(!f.flight);
        let d = f.zmp_outside_m.unwrap();
        assert!(
            (d - 0.2).abs() < 0.01,
            "frame {}: ZMP {d:.3} m outside",
            f.frame
        );
    }
    assert_eq!(r.summary.zmp_outside_fraction, 1.0);
    assert!(!r.feasible());
}

#[test]
fn a_pelvis_floating_in_the_air_is_caught_and_a_ballistic_flight_is_not() {
    let map = g1_map();
    let model = DynamicsModel::from_map(&map).unwrap();
    let (root0, q) = standing(&map, &model);
    let lifted = |dz: f64| {
        let mut r = root0;
        r.translation.vector.z += dz;
        (r, q.clone())
    };
    // Constant height, both feet 30 cm up: only a push from nowhere (m g) holds it there.
    let r = report(&model, &trajectory(&map, vec![lifted(0.3); 25]), "floating");
    assert_eq!(r.summary.flight_frames, 25);
    assert!((r.summary.residual_flight.mean - 1.0).abs() < 1e-9);
    assert!(!r.feasible());
    // A free fall from 30 cm up with 1.5 m/s upwards: a parabola in the air asks for nothing.
    let frames: Vec<_> = (0..20)
        .map(|k| {
            let t = k as f64 / RATE_HZ;
            lifted(0.3 + 1.5 * t - 0.5 * GRAVITY_MPS2 * t * t)
        })
        .collect();
    let r = report(&model, &trajectory(&map, frames), "ballistic flight");
    assert_eq!(r.summary.flight_frames, 20);
    assert!(
        r.summary.residual_flight.max < 1e-6,
        "{:?}",
        r.summary.residual_flight
    );
    assert!(r.feasible());
}

#[test]
fn an_arm_swing_beyond_the_effort_limits_is_caught() {
    let map = g1_map();
    let model = DynamicsModel::from_map(&map).unwrap();
    let (root, q0) = standing(&map, &model);
    let robot = &model.robot;
    let arms: Vec<usize> = ["left_shoulder_pitch_joint", "right_shoulder_pitch_joint"]
        .iter()
        .map(|n| robot.joint_names.iter().position(|j| j == n).unwrap())
        .collect();
    let swing = |amplitude: f64, hz: f64| {
        let frames = (0..100)
            .map(|k| {
                let t = k as f64 / RATE_HZ;
                let mut q = q0.clone();
                for &d in &arms {
                    q[d] += amplitude * (2.0 * std::f64::consts::PI * hz * t).sin();
                }
                (root, q)
            })
            .collect();
        trajectory(&map, frames)
    };
    // 1 rad at 3 Hz: 355 rad/s^2 at the turns, beyond the shoulders' 25 N m.
    let fast = report(&model, &swing(1.0, 3.0), "arm swing 1 rad at 3 Hz");
    assert!(
        fast.summary.max_effort_ratio > 1.5,
        "{}",
        fast.summary.max_effort_ratio
    );
    let shoulder_ratio = |r: &DynamicsReport| {
        r.per_frame
            .iter()
            .flat_map(|f| arms.iter().map(|&d| f.joint_torques_nm[d].abs()))
            .fold(0.0, f64::max)
            / robot.links[robot.dof_links[arms[0]]].effort_limit
    };
    let s = shoulder_ratio(&fast);
    eprintln!("shoulder pitch torque / effort limit: {s:.2}");
    assert!(s > 1.2, "shoulders at {s:.2} of their limit");
    assert!(fast.summary.effort_over_fraction > 0.3);
    assert!(!fast.feasible());
    // The same swing slowly (0.5 rad at 0.5 Hz) is within every limit.
    let slow = report(&model, &swing(0.5, 0.5), "arm swing 0.5 rad at 0.5 Hz");
    assert!(slow.summary.max_effort_ratio < 1.0);
    assert!(shoulder_ratio(&slow) < 0.5);
    assert_eq!(slow.summary.effort_over_fraction, 0.0);
}

/// The real motion 012314 (or a synthetic walk when ../shared is absent).
fn real_or_synthetic() -> (ndarray::Array3<f32>, &'static str) {
    common::real_or_synthetic()
}

#[test]
fn the_contact_problem_matches_scipy_with_friction_pyramids() {
    let Some(py) = python() else { return };
    let map = g1_map();
    let model = DynamicsModel::from_map(&map).unwrap();
    let (joints, what) = real_or_synthetic();
    let target = Target::Mapped(Box::new(map));
    let traj = target.retarget(joints.view(), 20.0, Some(RATE_HZ)).unwrap();
    let r = report(&model, &traj, what);
    let contact: Vec<_> = r.per_frame.iter().filter(|f| !f.flight).collect();
    assert!(contact.len() >= 8);
    let picked: Vec<_> = (0..8).map(|i| contact[i * contact.len() / 8]).collect();
    let (mg, leg) = (r.summary.mass_kg * GRAVITY_MPS2, r.summary.leg_length_m);
    let problems: Vec<Value> = picked
        .iter()
        .map(|f| {
            json!({"wrench": f.needed_wrench, "com": f.com_m, "points": f.contact_points_m,
                   "mu": r.summary.friction_mu, "force_scale": mg, "length_scale": leg})
        })
        .collect();
    let reply = run_py(
        &py,
        "contact_lsq.py",
        &json!({"edges": 64, "problems": problems}),
    );
    for (f, p) in picked.iter().zip(reply.as_array().unwrap()) {
        let ours = f.residual_force_fraction.hypot(f.residual_moment_fraction);
        let (inner, outer) = (
            p["inscribed"].as_f64().unwrap(),
            p["circumscribed"].as_f64().unwrap(),
        );
        eprintln!(
            "frame {:3}: {} points, residual (dimensionless) cone {ours:.6}, pyramids \
             {outer:.6}..{inner:.6}",
            f.frame,
            f.contact_points_m.len()
        );
        assert!(
            outer - 1e-6 <= ours && ours <= inner + 1e-4,
            "frame {}: {ours} outside [{outer}, {inner}]",
            f.frame
        );
    }
}

/// One row of the side-by-side table in docs/robot.md ("Dynamic feasibility").
fn table_row(what: &str, r: &DynamicsReport) {
    let s = &r.summary;
    let mut over: std::collections::BTreeMap<&str, usize> = Default::default();
    for f in r.per_frame.iter().filter(|f| f.effort_ratio > 1.0) {
        *over.entry(f.effort_joint.as_str()).or_default() += 1;
    }
    let mut over: Vec<_> = over.into_iter().collect();
    over.sort_by_key(|b| std::cmp::Reverse(b.1));
    eprintln!("  over effort: {:?}", &over[..over.len().min(4)]);
    eprintln!(
        "| {what} | {} | {} | {:.3} | {:.3} | {:.3} | {:.2} | {:.3} | {:.3} | {:.0}% | {:.2} | {:.0}% | {} |",
        s.frames,
        s.flight_frames,
        s.residual_contact.p50,
        s.residual_contact.mean,
        s.residual_contact.p95,
        s.residual_flight.p50,
        s.zmp_outside_m.p50,
        s.zmp_outside_m.p95,
        100.0 * s.zmp_outside_fraction,
        s.max_effort_ratio,
        100.0 * s.effort_over_fraction,
        if s.feasible { "yes" } else { "no" }
    );
}

const TABLE_HEADER: &str =
    "| motion (G1, 50 Hz) | frames | flight | residual contact p50 | mean | \
p95 | residual flight p50 | ZMP outside p50 (m) | p95 (m) | contact frames ZMP > 2 cm | effort \
max | frames over effort | feasible |";

/// What holds on the plain kinematic retarget (docs/robot.md), on the motions that stay on the ground (flight on under a tenth of the
/// frames): on the median contact frame the floor supplies the force the motion needs to within
/// `MEDIAN_CONTACT_RESIDUAL` of m g, and on the median frame no joint is beyond its effort
/// limit. The ZMP is outside the support on most frames of the plain retarget, and the flights
/// of runs and jumps ask for about 1 m g: the table shows it; what the check passes after the
/// balance filter is `tests/robot_balance.rs::the_check_passes_the_filtered_motions`.
const MEDIAN_CONTACT_RESIDUAL: f64 = 0.15;

fn assert_clean(what: &str, r: &DynamicsReport) {
    table_row(what, r);
    let s = &r.summary;
    if s.flight_frames * 10 >= s.frames {
        eprintln!(
            "  ({what}: flight on {} frames, not asserted)",
            s.flight_frames
        );
        return;
    }
    assert!(
        s.residual_contact.p50 < MEDIAN_CONTACT_RESIDUAL,
        "{what}: median contact residual {:.3}",
        s.residual_contact.p50
    );
    let mut effort: Vec<f64> = r.per_frame.iter().map(|f| f.effort_ratio).collect();
    effort.sort_by(f64::total_cmp);
    assert!(
        effort[effort.len() / 2] < 1.0,
        "{what}: median effort ratio"
    );
}

#[test]
fn clean_motions_side_by_side() {
    let map = g1_map();
    let model = DynamicsModel::from_map(&map).unwrap();
    let target = Target::Mapped(Box::new(map));
    eprintln!("{TABLE_HEADER}");
    if let Some(p) = common::shared("reference/humanml3d/new_joints/012314.npy") {
        let j: ndarray::Array3<f32> = reindiffuse::motion::io::read_npy(&p)
            .unwrap()
            .into_dimensionality()
            .unwrap();
        let traj = target.retarget(j.view(), 20.0, Some(RATE_HZ)).unwrap();
        assert_clean(
            "HumanML3D 012314",
            &model.check(&traj, &DynamicsParams::default()).unwrap(),
        );
    }
    for (i, fam) in Family::ALL.into_iter().enumerate() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(100 + i as u64);
        let m = generate_family(fam, &mut rng);
        let traj = target
            .retarget(m.joints.view(), 20.0, Some(RATE_HZ))
            .unwrap();
        let r = model.check(&traj, &DynamicsParams::default()).unwrap();
        assert_clean(&format!("corpus {}", fam.name()), &r);
    }
}

#[test]
fn the_shipped_models_motions_side_by_side() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/default");
    tch::set_num_threads(1);
    let ck = reindiffuse::model::Checkpoint::load(&dir, tch::Device::Cpu).unwrap();
    let prompts = [
        ("walk", "a person walks forward"),
        ("run", "a person runs forward"),
        ("jump", "a person jumps in place"),
        ("wave", "a person waves with the right hand"),
        ("kick", "a person kicks with the left leg"),
    ];
    let frames = 4 * ck.skeleton.fps as usize;
    let texts: Vec<&str> = prompts.iter().map(|p| p.1).collect();
    let motions = ck
        .sample_joints(&texts, &[frames; 5], 11, 50, ck.guidance(None))
        .unwrap();
    let map = g1_map();
    let model = DynamicsModel::from_map(&map).unwrap();
    let target = Target::Mapped(Box::new(map));
    eprintln!("{TABLE_HEADER}");
    for ((name, _), m) in prompts.iter().zip(&motions) {
        let traj = target.retarget(m.view(), 20.0, Some(RATE_HZ)).unwrap();
        let r = model.check(&traj, &DynamicsParams::default()).unwrap();
        assert_clean(&format!("model `{name}`"), &r);
    }
}

#[test]
fn check_robot_reports_the_dynamics_beside_the_ground_scene() {
    let mut rng = rand::rngs::StdRng::seed_from_u64(3);
    let joints = generate_family(Family::Walk, &mut rng).joints;
    let dir = tempfile::tempdir().unwrap();
    let npy = dir.path().join("walk.npy");
    ndarray_npy::write_npy(&npy, &joints).unwrap();
    let map_path = Path::new(env!("CARGO_MANIFEST_DIR")).join("urdf/g1.yaml");
    let out = common::reindiffuse()
        .arg("check")
        .arg(&npy)
        .arg("--robot")
        .arg(&map_path)
        .args(["--json", "--friction-mu", "0.5"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    // The rapier report's fields stay at the top level, the dynamics beside them.
    assert!(v["ground_penetration_max_m"].is_number());
    let s = &v["dynamics"]["summary"];
    // The same numbers as the library on the 50 Hz retarget.
    let map = g1_map();
    let model = DynamicsModel::from_map(&map).unwrap();
    let traj = Target::Mapped(Box::new(map))
        .retarget(joints.view(), 20.0, Some(RATE_HZ))
        .unwrap();
    let params = DynamicsParams {
        friction_mu: 0.5,
        ..DynamicsParams::default()
    };
    let r = model.check(&traj, &params).unwrap();
    assert_eq!(s["frames"].as_u64().unwrap() as usize, traj.frames.len());
    assert_eq!(s["friction_mu"].as_f64().unwrap(), 0.5);
    let mean = s["residual_contact"]["mean"].as_f64().unwrap();
    assert!((mean - r.summary.residual_contact.mean).abs() < 1e-9);
    assert_eq!(s["feasible"].as_bool().unwrap(), r.feasible());
    assert!(v["dynamics"]["per_frame"].as_array().unwrap().is_empty());
}
