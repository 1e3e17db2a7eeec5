//! The ground scene on real motions and planted faults.
mod common;
use ndarray::Array3;
use reindiffuse_core::physics::{GroundParams, GroundScene};
use reindiffuse_core::robot::Humanoid;
use std::path::PathBuf;

/// The reference-data root, when it holds the reference motions.
fn shared() -> Option<PathBuf> {
    common::shared("reference").map(|_| common::shared_root())
}

fn load(rel: &str) -> Option<Array3<f32>> {
    let s = shared()?;
    Some(ndarray_npy::read_npy(s.join(rel)).unwrap())
}

const REAL: &str = "reference/humanml3d/new_joints/012314.npy";

#[test]
fn real_motion_is_clean_and_agrees_with_joint_metrics() {
    let Some(j) = load(REAL) else { return };
    let h = Humanoid::t2m();
    let mut scene = GroundScene::new(GroundParams::default());
    let r = scene.check_joints(&h, j.view(), 20.0).unwrap();
    eprintln!(
        "pen max {:.4} frames {} float {} ff {:.4} self {} agreement {:?}",
        r.ground_penetration_max_m,
        r.ground_penetration_frames,
        r.float_frames,
        r.foot_foot_penetration_max_m,
        r.self_intersection_frames,
        (
            r.agreement.contact,
            r.agreement.penetration,
            r.agreement.float,
            r.agreement.clipping,
            r.agreement.depth_correlation
        )
    );
    assert_eq!(r.frames, 170);
    // A real capture: no self-intersection, no foot clipping, the floor touched but not pierced.
    assert_eq!(
        r.self_intersection_frames,
        0,
        "{:?}",
        r.per_frame
            .iter()
            .flat_map(|f| f.self_intersections.clone())
            .take(5)
            .collect::<Vec<_>>()
    );
    assert_eq!(r.foot_foot_penetration_max_m, 0.0);
    // The foot (a sole box from under the ankle to the toe joint, a heel ball around the ankle)
    // stays where the joints put it: its lowest point follows the lowest of ankle - 5 cm and the
    // toe joint at heel strike and push-off too, within the ankle's few-mm stance variation.
    assert!(
        r.ground_penetration_max_m < 0.005,
        "{}",
        r.ground_penetration_max_m
    );
    // Geometry and joints see the same floor: the lowest points correlate, contact mostly agrees.
    assert!(
        r.agreement.depth_correlation.unwrap() > 0.8,
        "{:?}",
        r.agreement.depth_correlation
    );
    assert!(r.agreement.contact > 0.8, "{}", r.agreement.contact);
    assert!(r.agreement.penetration > 0.85 && r.agreement.clipping == 1.0);
    // The joint metric's float frames (lowest joint > 5 cm) are floating geometrically too.
    let jf = r
        .per_frame
        .iter()
        .filter(|f| f.joints.lowest_m > 0.05)
        .count();
    assert!(
        (r.float_frames as i64 - jf as i64).abs() <= (jf as i64 / 5).max(2),
        "{} vs {jf}",
        r.float_frames
    );
}

#[test]
fn lowered_motion_penetrates_by_the_shift_on_stance_frames() {
    let Some(j) = load(REAL) else { return };
    let h = Humanoid::t2m();
    let mut scene = GroundScene::new(GroundParams::default());
    let base = scene.check_joints(&h, j.view(), 20.0).unwrap();
    let mut low = j.clone();
    low.slice_mut(ndarray::s![.., .., 1])
        .mapv_inplace(|y| y - 0.03);
    let r = scene.check_joints(&h, low.view(), 20.0).unwrap();
    let mut stance = 0;
    for (a, b) in base.per_frame.iter().zip(&r.per_frame) {
        for k in 0..2 {
            if a.feet[k].clearance_m < 0.005 && a.feet[k].penetration_m == 0.0 {
                stance += 1;
                let want = 0.03 - a.feet[k].clearance_m;
                assert!(
                    (b.feet[k].penetration_m - want).abs() < 1e-3,
                    "frame {} foot {k}: {} vs {want}",
                    a.frame,
                    b.feet[k].penetration_m
                );
                assert!(b.feet[k].penetration_m > 0.025);
            }
        }
    }
    assert!(stance > 20, "{stance} stance foot-frames");
    assert!(r.ground_penetration_frames > base.ground_penetration_frames + 20);
    assert!((r.ground_penetration_max_m - 0.03 - base.ground_penetration_max_m).abs() < 0.005);
    // The joint metric sees it too.
    assert!(r.agreement.penetration > 0.8, "{}", r.agreement.penetration);
}

#[test]
fn feet_pushed_into_each_other_clip() {
    let Some(j) = load("reference/mdm_outputs/walk_pick_up_toolbox_0.npy") else {
        return;
    };
    let (bad, pushed) = common::faults::push_feet_together(&j);
    assert!(pushed.len() >= 10, "{} frames", pushed.len());
    let h = Humanoid::t2m();
    let mut scene = GroundScene::new(GroundParams::default());
    let clean = scene.check_joints(&h, j.view(), 20.0).unwrap();
    let r = scene.check_joints(&h, bad.view(), 20.0).unwrap();
    // Frames where the pushed toes are within the joint metric's clip distance in 3-D (a foot in
    // swing stays above the other one): the foot boxes must intersect there.
    let close: Vec<usize> = pushed
        .iter()
        .copied()
        .filter(|&t| r.per_frame[t].joints.foot_foot_distance_m < 0.05)
        .collect();
    let clipped = close
        .iter()
        .filter(|&&t| r.per_frame[t].foot_foot_penetration_m > 0.0)
        .count();
    eprintln!(
        "pushed {} close {} clipped {clipped} max {:.4} (clean max {:.4}) clip frames {} (clean {})",
        pushed.len(),
        close.len(),
        r.foot_foot_penetration_max_m,
        clean.foot_foot_penetration_max_m,
        r.foot_foot_frames,
        clean.foot_foot_frames
    );
    assert!(close.len() >= 6, "{}", close.len());
    assert!(
        clipped as f32 >= 0.9 * close.len() as f32,
        "{clipped} of {}",
        close.len()
    );
    assert!(r.foot_foot_penetration_max_m > 0.03);
    let clip_frames = |rep: &reindiffuse_core::physics::ContactReport| {
        rep.per_frame
            .iter()
            .filter(|f| f.foot_foot_penetration_m > 0.0)
            .count()
    };
    assert!(clip_frames(&r) >= clip_frames(&clean) + close.len() / 2);
}

#[test]
fn hand_in_chest_is_a_self_intersection() {
    let Some(j) = load(REAL) else { return };
    let bad = common::faults::left_hand_in_chest(&j, 100..120);
    let h = Humanoid::t2m();
    let mut scene = GroundScene::new(GroundParams::default());
    let r = scene.check_joints(&h, bad.view(), 20.0).unwrap();
    let hit: Vec<_> = r.per_frame[100..120]
        .iter()
        .filter(|f| {
            f.self_intersections.iter().any(|s| {
                s.a.starts_with("left_") && ["spine3", "spine2", "spine1"].contains(&s.b.as_str())
            })
        })
        .collect();
    assert!(hit.len() >= 18, "{} frames", hit.len());
    assert!(r.per_frame[..90]
        .iter()
        .all(|f| f.self_intersections.is_empty()));
    // The joint-based metrics cannot see it: no penetration / clipping change.
    assert!(r.per_frame[100..120]
        .iter()
        .all(|f| f.joints.foot_foot_distance_m > 0.05));
}

#[test]
fn ground_height_is_a_parameter() {
    let Some(j) = load(REAL) else { return };
    let h = Humanoid::t2m();
    let a = GroundScene::new(GroundParams::default())
        .check_joints(&h, j.view(), 20.0)
        .unwrap();
    let b = GroundScene::new(GroundParams {
        height_m: 0.03,
        friction: 0.5,
    })
    .check_joints(&h, j.view(), 20.0)
    .unwrap();
    for (x, y) in a.per_frame.iter().zip(&b.per_frame) {
        assert!(
            (x.lowest_m - 0.03 - y.lowest_m).abs() < 5e-4,
            "{} {}",
            x.lowest_m,
            y.lowest_m
        );
    }
}

#[test]
fn bad_input_is_an_error() {
    let h = Humanoid::t2m();
    let mut scene = GroundScene::new(GroundParams::default());
    assert!(scene
        .check_joints(&h, Array3::<f32>::zeros((0, 22, 3)).view(), 20.0)
        .is_err());
    assert!(scene
        .check_joints(&h, Array3::<f32>::zeros((4, 22, 2)).view(), 20.0)
        .is_err());
    let mut n = Array3::<f32>::zeros((4, 22, 3));
    n[[1, 1, 1]] = f32::INFINITY;
    assert!(scene.check_joints(&h, n.view(), 20.0).is_err());
}
