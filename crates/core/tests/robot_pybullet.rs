//! A second engine: pybullet loads urdf/humanoid.urdf, is posed from `reindiffuse retarget`'s
//! TRAJ.json, and must put every skeleton link where our FK does. The same for real robots
//! through their joint maps (the Unitree G1, TALOS; STL collision meshes): link positions, and
//! the feet's collision geometry never more than 1 cm below a ground plane.
mod common;
use std::process::Command;

#[test]
fn pybullet_agrees_with_our_fk() {
    let Some(py) = std::env::var_os("REINDIFFUSE_PYTHON") else {
        eprintln!("skipping: REINDIFFUSE_PYTHON is unset (pybullet peer)");
        return;
    };
    let root = common::repo();
    let input =
        if let Some(shared) = common::shared("reference/mdm_outputs/walk_pick_up_toolbox_0.npy") {
            shared
        } else {
            eprintln!("../shared absent: using the real-motion-free fallback (rest pose)");
            let d = tempfile::tempdir().unwrap().keep();
            let sk = &reindiffuse_core::motion::skeleton::T2M;
            let off = sk.offsets_m();
            let mut a = ndarray::Array3::<f32>::zeros((4, 22, 3));
            for t in 0..4 {
                for c in 0..22 {
                    let base = match sk.parents[c] {
                        Some(p) => [a[[t, p, 0]], a[[t, p, 1]], a[[t, p, 2]]],
                        None => [0.0, 0.9, 0.1 * t as f32],
                    };
                    for k in 0..3 {
                        a[[t, c, k]] = base[k] + off[c][k];
                    }
                }
            }
            let p = d.join("rest.npy");
            ndarray_npy::write_npy(&p, &a).unwrap();
            p
        };
    let dir = tempfile::tempdir().unwrap();
    let traj = dir.path().join("traj.json");
    let bin = env!("CARGO_BIN_EXE_reindiffuse-core");
    let st = Command::new(bin)
        .arg("retarget")
        .arg(&input)
        .arg("-o")
        .arg(&traj)
        .status()
        .unwrap();
    assert!(st.success());
    let urdf = root.join("urdf/humanoid.urdf");
    let v = pybullet_pose(&py, &[urdf.as_os_str(), traj.as_os_str()]);
    eprintln!("pybullet vs reindiffuse FK: {v}");
    assert!(v["frames"].as_u64().unwrap() > 0);
    assert!(v["max_err_m"].as_f64().unwrap() < 1e-4, "{v}");
}

/// Runs `scripts/pybullet_pose.py` with `args`; the `RESULT {json}` line it prints (pybullet
/// prints banners and warnings on stdout too).
fn pybullet_pose(py: &std::ffi::OsStr, args: &[&std::ffi::OsStr]) -> serde_json::Value {
    let root = common::repo();
    let out = Command::new(py)
        .arg(root.join("scripts/pybullet_pose.py"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    let line = stdout
        .lines()
        .find_map(|l| l.strip_prefix("RESULT "))
        .expect("a RESULT line");
    serde_json::from_str(line).unwrap()
}

#[test]
fn pybullet_poses_real_robots_like_our_fk_with_feet_above_the_ground() {
    let Some(py) = std::env::var_os("REINDIFFUSE_PYTHON") else {
        eprintln!("skipping: REINDIFFUSE_PYTHON is unset (pybullet peer)");
        return;
    };
    let root = common::repo();
    let Some(input) = common::shared("reference/humanml3d/new_joints/012314.npy") else {
        eprintln!("skipping: ../shared absent (the real motion 012314)");
        return;
    };
    let share = reindiffuse_core::robot::assets::example_robot_data().unwrap();
    for name in ["g1.yaml", "talos.yaml"] {
        let map = reindiffuse_core::robot::JointMap::load(root.join("urdf").join(name)).unwrap();
        let feet = map.feet.map(|l| map.robot.links[l].name.clone()).join(",");
        let dir = tempfile::tempdir().unwrap();
        let traj = dir.path().join("traj.json");
        let st = Command::new(env!("CARGO_BIN_EXE_reindiffuse-core"))
            .arg("retarget")
            .arg(&input)
            .arg("--robot")
            .arg(root.join("urdf").join(name))
            .args(["--rate", "50", "-o"])
            .arg(&traj)
            .status()
            .unwrap();
        assert!(st.success());
        let package = format!("example-robot-data={}", share.display());
        let v = pybullet_pose(
            &py,
            &[
                map.urdf_path.as_os_str(),
                traj.as_os_str(),
                "--package".as_ref(),
                package.as_ref(),
                "--feet".as_ref(),
                feet.as_ref(),
            ],
        );
        eprintln!("{name}: pybullet vs reindiffuse {v}");
        assert!(v["frames"].as_u64().unwrap() > 400);
        assert!(v["max_err_m"].as_f64().unwrap() < 1e-4, "{name}: {v}");
        assert!(v["foot_min_z_m"].as_f64().unwrap() > -0.01, "{name}: {v}");
    }
}
