//! The committed URDF equals the generated one, parses with urdf-rs, and is a well-formed tree.
mod common;

use reindiffuse_core::motion::skeleton::T2M;
use reindiffuse_core::robot::{generate_urdf, Humanoid, JointKind, URDF_PATH};

#[test]
fn committed_urdf_matches_generator() {
    let path = common::repo().join(URDF_PATH);
    let generated = generate_urdf(&T2M);
    if std::env::var("REINDIFFUSE_BLESS").is_ok() {
        let tmp = path.with_extension("urdf.tmp");
        std::fs::write(&tmp, &generated).unwrap();
        std::fs::rename(&tmp, &path).unwrap();
    }
    let committed = std::fs::read_to_string(&path).expect("urdf/humanoid.urdf is committed");
    assert!(
        committed == generated,
        "urdf/humanoid.urdf is stale: run REINDIFFUSE_BLESS=1 cargo test --test robot_urdf"
    );
}

#[test]
fn urdf_is_a_rooted_tree_with_a_link_per_skeleton_joint() {
    let path = common::repo().join(URDF_PATH);
    let h = Humanoid::load(&path).unwrap();
    assert_eq!(h.links[0].name, "pelvis");
    for (j, &l) in h.skeleton_links.iter().enumerate() {
        assert_eq!(h.links[l].name, T2M.joint_names[j]);
    }
    let base = h.link_index("base_link").unwrap();
    assert_eq!(h.links[base].parent, Some(0));
    assert_eq!(h.links[base].kind, JointKind::Fixed);
    let revolute = h
        .links
        .iter()
        .filter(|l| l.kind == JointKind::Revolute)
        .count();
    assert_eq!(revolute, 16 * 3, "16 ball joints of three revolutes");
    // Limits: every movable joint has lower < upper, revolutes within a human range (< 2 pi).
    for &l in &h.dof_links {
        let [lo, hi] = h.links[l].limits;
        assert!(
            lo < hi && hi - lo < std::f64::consts::TAU,
            "{}",
            h.links[l].joint_name
        );
    }
    // Every skeleton link but the toes carries collision geometry.
    for (j, &l) in h.skeleton_links.iter().enumerate() {
        if ![10, 11].contains(&j) {
            assert!(!h.links[l].collisions.is_empty(), "{}", T2M.joint_names[j]);
        }
    }
    // The rest pose reproduces the skeleton's offsets (REP 103: x = z_hml, y = x_hml, z = y_hml).
    let mut poses = Vec::new();
    h.forward_kinematics(
        &nalgebra::Isometry3::identity(),
        &vec![0.0; h.num_dofs()],
        &mut poses,
    );
    let pos = h.skeleton_positions(&poses);
    for c in 1..22 {
        let p = T2M.parents[c].unwrap();
        let len = T2M.bone_lengths_m[c] as f64;
        let got: f64 = (0..3)
            .map(|k| (pos[c][k] - pos[p][k]).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(
            (got - len).abs() < 1e-6,
            "{} bone length",
            T2M.joint_names[c]
        );
        if [16, 17].contains(&c) {
            continue; // collar -> shoulder: lateral in the rest pose (t2m's raw offset is down)
        }
        let o = T2M.offsets_m()[c];
        let want = [o[2] as f64, o[0] as f64, o[1] as f64];
        for k in 0..3 {
            assert!(
                (pos[c][k] - pos[p][k] - want[k]).abs() < 1e-6,
                "{} axis {k}",
                T2M.joint_names[c]
            );
        }
    }
    // Masses: a ~70 kg adult.
    let robot = urdf_rs::read_file(&path).unwrap();
    let mass: f64 = robot.links.iter().map(|l| l.inertial.mass.value).sum();
    assert!((60.0..80.0).contains(&mass), "total mass {mass}");
}

#[test]
fn bad_urdf_is_an_error() {
    assert!(Humanoid::from_urdf_str("<robot name=\"x\"><link name=\"a\"/></robot>").is_err());
    assert!(Humanoid::load("/nonexistent/robot.urdf").is_err());
}
