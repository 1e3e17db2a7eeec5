//! The ground scene on a real robot's own collision geometry (the Unitree G1 through
//! urdf/g1.yaml: STL meshes as convex hulls): the real motion retargeted is clean on the ground,
//! and faults planted in the trajectory or in the human motion are found.
mod common;
use ndarray::Array3;
use reindiffuse_core::physics::{ContactReport, GroundParams, GroundScene};
use reindiffuse_core::robot::JointMap;

fn g1() -> JointMap {
    JointMap::load(common::repo().join("urdf/g1.yaml")).unwrap()
}

fn real() -> Option<Array3<f32>> {
    let p = common::shared("reference/humanml3d/new_joints/012314.npy")?;
    Some(ndarray_npy::read_npy(p).unwrap())
}

fn check(map: &JointMap, j: &Array3<f32>) -> (reindiffuse_core::robot::Trajectory, ContactReport) {
    let traj = map.retarget(j.view(), 20.0).unwrap();
    let r = GroundScene::new(GroundParams::default())
        .check_mapped(map, &traj)
        .unwrap();
    (traj, r)
}

#[test]
fn the_real_motion_on_the_g1_does_not_pierce_the_ground() {
    let Some(j) = real() else { return };
    let (_, r) = check(&g1(), &j);
    eprintln!(
        "G1 012314: pen max {:.4} frames {} float {} ff {:.4} self frames {}",
        r.ground_penetration_max_m,
        r.ground_penetration_frames,
        r.float_frames,
        r.foot_foot_penetration_max_m,
        r.self_intersection_frames
    );
    assert_eq!(r.frames, 170);
    assert!(
        r.ground_penetration_max_m < 0.005,
        "{}",
        r.ground_penetration_max_m
    );
    assert_eq!(r.foot_foot_penetration_max_m, 0.0);
    // Standing and walking: both feet are on the ground most of the time.
    let planted = r
        .per_frame
        .iter()
        .filter(|f| f.feet.iter().any(|s| s.contact))
        .count();
    assert!(planted > 150, "{planted} frames with a foot in contact");
}

#[test]
fn a_lowered_g1_penetrates_by_the_shift() {
    let Some(j) = real() else { return };
    let map = g1();
    let (mut traj, clean) = check(&map, &j);
    for f in &mut traj.frames {
        f.root.position[2] -= 0.03;
    }
    let r = GroundScene::new(GroundParams::default())
        .check_mapped(&map, &traj)
        .unwrap();
    assert!(r.ground_penetration_frames >= clean.ground_penetration_frames + 150);
    assert!(
        (r.ground_penetration_max_m - 0.03).abs() < 0.01,
        "{}",
        r.ground_penetration_max_m
    );
}

/// The G1's feet collide through four 5 mm sole spheres each (its URDF's collision geometry), and
/// retargeting keeps the robot's own leg geometry, so the fault is planted in the trajectory: the
/// right leg swung in to its adduction limit (hip roll 0.52 rad) crosses the left one. (Human feet
/// pushed together retarget to legs at the robot's hip width: nothing to find.)
#[test]
fn g1_legs_crossed_collide() {
    let Some(j) = real() else { return };
    let map = g1();
    let (mut traj, clean) = check(&map, &j);
    let roll = traj
        .joint_names
        .iter()
        .position(|n| n == "right_hip_roll_joint")
        .unwrap();
    let lim = map.robot.links[map.robot.dof_links[roll]].limits[1];
    for f in &mut traj.frames[60..80] {
        f.positions[roll] = lim;
    }
    let r = GroundScene::new(GroundParams::default())
        .check_mapped(&map, &traj)
        .unwrap();
    let legs = |rep: &ContactReport, t: usize| {
        let f = &rep.per_frame[t];
        f.foot_foot_penetration_m > 0.0
            || f.self_intersections.iter().any(|s| {
                let leg = |n: &str| n.contains("hip") || n.contains("knee") || n.contains("ankle");
                leg(&s.a) && leg(&s.b) && s.a.starts_with("left") != s.b.starts_with("left")
            })
    };
    let hit = (60..80).filter(|&t| legs(&r, t)).count();
    eprintln!(
        "legs crossed on frames 60..80: {hit} hit (clean {})",
        (0..170).filter(|&t| legs(&clean, t)).count()
    );
    // Walking, the swung leg meets the other only where the two pass side by side (the others
    // cross in front or behind it): a quarter of the frames.
    assert!(hit >= 5, "{hit} of 20");
    assert_eq!((0..170).filter(|&t| legs(&clean, t)).count(), 0);
}

#[test]
fn a_g1_hand_in_the_chest_is_a_self_intersection() {
    let Some(j) = real() else { return };
    let map = g1();
    let (_, clean) = check(&map, &j);
    let (_, r) = check(&map, &common::faults::left_hand_in_chest(&j, 100..120));
    let left_arm_in_torso = |rep: &ContactReport| {
        rep.per_frame[100..120]
            .iter()
            .filter(|f| {
                f.self_intersections
                    .iter()
                    .any(|s| s.a == "torso_link" && s.b.starts_with("left_"))
            })
            .count()
    };
    eprintln!(
        "left arm in torso on frames 100..120: {} (clean {})",
        left_arm_in_torso(&r),
        left_arm_in_torso(&clean)
    );
    assert!(left_arm_in_torso(&r) >= 15);
    assert!(left_arm_in_torso(&clean) <= 2);
}
