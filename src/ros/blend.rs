//! The blend from the robot's last `/joint_states` into a motion (parameter `blend_s`): a
//! controller that starts the trajectory on receipt (stamp 0) then starts where the robot is,
//! not with a jump to the motion's first frame.
//!
//! [`blend_from_state`] prepends points from the state (at `time_from_start` 0) to the motion's
//! first frame, timed by the quintic smoothstep `10 t^3 - 15 t^4 + 6 t^5` (zero velocity and
//! acceleration at both ends), shifts the motion's points by `blend_s`, and refills the
//! velocities (and accelerations, when the trajectory has them) by finite differences over the
//! whole trajectory, like [`super::service::to_trajectory`]. The root trajectory and the result's
//! root poses hold the first root pose during the blend and are shifted alike, so every
//! published time stays aligned.
use super::msgs::{
    Duration, JointState, JointTrajectory, JointTrajectoryPoint, MultiDofJointTrajectory,
    MultiDofJointTrajectoryPoint, Pose, Twist,
};
use super::service::differences;

/// Longest `blend_s`, seconds.
pub const MAX_BLEND_S: f64 = 10.0;

/// The quintic smoothstep on `[0, 1]`: 0 to 1 with zero first and second derivatives at the ends.
pub fn smoothstep5(t: f64) -> f64 {
    let t = t.clamp(0.0, 1.0);
    t * t * t * (10.0 + t * (-15.0 + 6.0 * t))
}

/// The start of the blend: per joint of `joint_names`, the state's position of the joint of that
/// name, else (a joint missing from the message, or a non-finite value) `first[i]`.
pub fn start_positions(joint_names: &[String], first: &[f64], state: &JointState) -> Vec<f64> {
    joint_names
        .iter()
        .zip(first)
        .map(|(name, &q)| {
            state
                .name
                .iter()
                .position(|n| n == name)
                .and_then(|k| state.position.get(k).copied())
                .filter(|v| v.is_finite())
                .unwrap_or(q)
        })
        .collect()
}

/// Blends `traj` (and `root`, `root_poses`) from `state` over `blend_s` seconds (see the module
/// docs). The blend's points are at most the motion's point spacing apart (`blend_s` / n with
/// n = ceil(blend_s / spacing)). Returns false, changing nothing, when `blend_s` is not positive
/// or the trajectory has no points.
pub fn blend_from_state(
    traj: &mut JointTrajectory,
    root: &mut MultiDofJointTrajectory,
    root_poses: &mut Vec<Pose>,
    state: &JointState,
    blend_s: f64,
) -> bool {
    if blend_s.is_nan() || blend_s <= 0.0 || traj.points.is_empty() {
        return false;
    }
    let t = |p: &JointTrajectoryPoint| p.time_from_start.as_secs_f64();
    let spacing = match traj.points.get(1) {
        Some(b) if t(b) > t(&traj.points[0]) => t(b) - t(&traj.points[0]),
        _ => blend_s,
    };
    let n = ((blend_s / spacing - 1e-9).ceil() as usize).max(1);
    let step = blend_s / n as f64;
    let first = traj.points[0].positions.clone();
    let start = start_positions(&traj.joint_names, &first, state);
    let accelerations = !traj.points[0].accelerations.is_empty();
    let mut points: Vec<JointTrajectoryPoint> = (0..n)
        .map(|k| {
            let s = smoothstep5(k as f64 / n as f64);
            JointTrajectoryPoint {
                positions: start
                    .iter()
                    .zip(&first)
                    .map(|(a, b)| a + (b - a) * s)
                    .collect(),
                time_from_start: Duration::from_secs_f64(k as f64 * step),
                ..Default::default()
            }
        })
        .collect();
    for mut p in std::mem::take(&mut traj.points) {
        p.time_from_start = Duration::from_secs_f64(t(&p) + blend_s);
        points.push(p);
    }
    let times: Vec<f64> = points.iter().map(t).collect();
    let positions: Vec<Vec<f64>> = points.iter().map(|p| p.positions.clone()).collect();
    let velocities = differences(&positions, &times);
    let accel = if accelerations {
        differences(&velocities, &times)
    } else {
        vec![vec![]; points.len()]
    };
    for ((p, v), a) in points.iter_mut().zip(velocities).zip(accel) {
        p.velocities = v;
        p.accelerations = a;
    }
    traj.points = points;

    if let Some(r0) = root.points.first().cloned() {
        let zero = |v: &[Twist]| vec![Twist::default(); v.len()];
        let mut held: Vec<MultiDofJointTrajectoryPoint> = (0..n)
            .map(|k| MultiDofJointTrajectoryPoint {
                transforms: r0.transforms.clone(),
                velocities: zero(&r0.velocities),
                accelerations: zero(&r0.accelerations),
                time_from_start: Duration::from_secs_f64(k as f64 * step),
            })
            .collect();
        for mut p in std::mem::take(&mut root.points) {
            p.time_from_start = Duration::from_secs_f64(p.time_from_start.as_secs_f64() + blend_s);
            held.push(p);
        }
        root.points = held;
    }
    if let Some(&p0) = root_poses.first() {
        root_poses.splice(0..0, std::iter::repeat_n(p0, n));
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros::msgs::{Point, Transform};

    fn motion(frames: usize, dt: f64) -> (JointTrajectory, MultiDofJointTrajectory, Vec<Pose>) {
        let names: Vec<String> = ["a", "b", "c"].iter().map(|s| s.to_string()).collect();
        let q = |i: usize| {
            let x = i as f64 * dt;
            vec![0.5 + 0.3 * x, -0.4 + 0.1 * x * x, 1.0 - 0.2 * x]
        };
        let points = (0..frames)
            .map(|i| JointTrajectoryPoint {
                positions: q(i),
                velocities: vec![0.0; 3],
                accelerations: vec![0.0; 3],
                time_from_start: Duration::from_secs_f64(i as f64 * dt),
                ..Default::default()
            })
            .collect();
        let traj = JointTrajectory {
            joint_names: names,
            points,
            ..Default::default()
        };
        let pose = |i: usize| Pose {
            position: Point {
                x: i as f64 * 0.01,
                y: 0.0,
                z: 0.9,
            },
            ..Default::default()
        };
        let root = MultiDofJointTrajectory {
            joint_names: vec!["pelvis".into()],
            points: (0..frames)
                .map(|i| MultiDofJointTrajectoryPoint {
                    transforms: vec![Transform {
                        translation: crate::ros::msgs::Vector3 {
                            x: pose(i).position.x,
                            y: 0.0,
                            z: 0.9,
                        },
                        ..Default::default()
                    }],
                    velocities: vec![Twist::default()],
                    accelerations: vec![],
                    time_from_start: Duration::from_secs_f64(i as f64 * dt),
                })
                .collect(),
            ..Default::default()
        };
        (traj, root, (0..frames).map(pose).collect())
    }

    #[test]
    fn smoothstep_is_flat_at_both_ends() {
        assert_eq!((smoothstep5(0.0), smoothstep5(1.0)), (0.0, 1.0));
        assert!((smoothstep5(0.5) - 0.5).abs() < 1e-12);
        let h = 1e-5;
        assert!(smoothstep5(h) / h < 1e-8, "zero slope at 0");
        assert!((1.0 - smoothstep5(1.0 - h)) / h < 1e-8, "zero slope at 1");
        for i in 0..100 {
            assert!(smoothstep5((i + 1) as f64 / 100.0) > smoothstep5(i as f64 / 100.0));
        }
    }

    #[test]
    fn the_blend_starts_at_the_state_and_reaches_the_motion_at_blend_s() {
        let dt = 0.05;
        let (orig, orig_root, orig_poses) = motion(20, dt);
        let (mut traj, mut root, mut poses) = (orig.clone(), orig_root.clone(), orig_poses.clone());
        // "b" is missing from the state (keeps the motion's first value); "x" is not a joint.
        let state = JointState {
            name: vec!["c".into(), "x".into(), "a".into()],
            position: vec![0.1, 7.0, 0.1],
            ..Default::default()
        };
        let blend_s = 0.5;
        assert!(blend_from_state(
            &mut traj, &mut root, &mut poses, &state, blend_s
        ));
        let n = 10; // 0.5 s at the motion's 0.05 s spacing
        let p = &traj.points;
        assert_eq!(p.len(), orig.points.len() + n);
        assert_eq!(p[0].positions, [0.1, -0.4, 0.1], "first point: the state");
        assert_eq!(p[0].time_from_start.as_secs_f64(), 0.0);
        // Continuity: the motion's first frame is at blend_s, then the motion shifted.
        assert_eq!(p[n].positions, orig.points[0].positions);
        for (i, o) in orig.points.iter().enumerate() {
            let t = p[n + i].time_from_start.as_secs_f64();
            assert!((t - (o.time_from_start.as_secs_f64() + blend_s)).abs() < 1e-8);
            assert_eq!(p[n + i].positions, o.positions);
        }
        // Times strictly increasing, the spacing the motion's.
        for w in p.windows(2) {
            let d = w[1].time_from_start.as_secs_f64() - w[0].time_from_start.as_secs_f64();
            assert!((d - dt).abs() < 1e-8, "{d}");
        }
        // Positions within the range between the state and the first frame (within any joint
        // limits both satisfy), monotone, and the step into the motion small.
        for j in 0..3 {
            let (lo, hi) = {
                let (a, b) = (p[0].positions[j], p[n].positions[j]);
                (a.min(b), a.max(b))
            };
            for (k, point) in p[..=n].iter().enumerate() {
                let q = point.positions[j];
                assert!(
                    q >= lo - 1e-12 && q <= hi + 1e-12,
                    "joint {j} point {k}: {q}"
                );
            }
            // Zero velocity at the start; velocities are the finite differences of positions.
            let v0 = p[0].velocities[j];
            assert!(v0.abs() < 0.02 * (hi - lo) / dt + 1e-12, "{v0}");
            for k in 1..p.len() - 1 {
                let fd = (p[k + 1].positions[j] - p[k - 1].positions[j]) / (2.0 * dt);
                assert!((p[k].velocities[j] - fd).abs() < 1e-6);
            }
        }
        assert!(p
            .iter()
            .all(|q| q.velocities.len() == 3 && q.accelerations.len() == 3));
        // The root holds its first pose during the blend, then the motion's, shifted alike.
        assert_eq!(root.points.len(), p.len());
        for (a, b) in root.points.iter().zip(p) {
            assert_eq!(a.time_from_start, b.time_from_start);
        }
        for k in 0..=n {
            assert_eq!(root.points[k].transforms, orig_root.points[0].transforms);
        }
        let mut last = orig_root.points.last().cloned().unwrap();
        last.time_from_start = root.points.last().unwrap().time_from_start;
        assert_eq!(root.points.last(), Some(&last));
        assert_eq!(poses.len(), p.len());
        assert!(poses[..=n].iter().all(|q| *q == orig_poses[0]));
        assert_eq!(poses[n..], orig_poses[..]);
    }

    #[test]
    fn no_blend_without_time_or_points_and_a_blend_shorter_than_a_frame() {
        let (mut traj, mut root, mut poses) = motion(5, 0.05);
        let state = JointState::default();
        let before = traj.clone();
        assert!(!blend_from_state(
            &mut traj, &mut root, &mut poses, &state, 0.0
        ));
        assert_eq!(traj, before);
        let mut empty = JointTrajectory::default();
        assert!(!blend_from_state(
            &mut empty, &mut root, &mut poses, &state, 1.0
        ));
        // 0.02 s < the 0.05 s spacing: one blend point; an empty state keeps every first value.
        assert!(blend_from_state(
            &mut traj, &mut root, &mut poses, &state, 0.02
        ));
        assert_eq!(traj.points.len(), 6);
        assert_eq!(traj.points[0].positions, before.points[0].positions);
        assert!((traj.points[1].time_from_start.as_secs_f64() - 0.02).abs() < 1e-8);
        // 0.12 s: three points 0.04 s apart (no wider than the motion's spacing).
        let (mut traj, mut root, mut poses) = motion(5, 0.05);
        assert!(blend_from_state(
            &mut traj, &mut root, &mut poses, &state, 0.12
        ));
        assert_eq!(traj.points.len(), 8);
        assert!((traj.points[1].time_from_start.as_secs_f64() - 0.04).abs() < 1e-8);
    }
}
