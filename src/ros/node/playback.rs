//! `/joint_states` and `/tf` playback (parameter `playback`): the motion last published, replayed
//! in real time at its own rate (the output rate; [`FPS`] before any motion), holding its last
//! frame. [`Playback`] holds the frames; the frame for a
//! time and the messages of a frame are pure functions.
use crate::pipeline::FPS;
use crate::ros::msgs::{
    Header, JointState, MotionResult, Pose, TfMessage, Time, Transform, TransformStamped, Vector3,
};
use std::time::Instant;

/// What the current `/joint_states` playback shows.
#[derive(Debug, Clone)]
pub struct Playback {
    /// Joint names of the positions.
    pub names: Vec<String>,
    /// Joint positions and root pose per frame; never empty.
    pub frames: Vec<(Vec<f64>, Pose)>,
    /// Frames per second (the trajectory's point spacing).
    pub rate_hz: f64,
    /// When the playback began.
    pub started: Instant,
}

impl Playback {
    /// Before any motion: every joint at 0, the root at the world origin.
    pub fn idle(names: Vec<String>) -> Playback {
        Playback {
            frames: vec![(vec![0.0; names.len()], Pose::default())],
            names,
            rate_hz: FPS as f64,
            started: Instant::now(),
        }
    }

    /// The motion of a published result, starting now, at the rate of its points.
    pub fn of_result(r: &MotionResult) -> Playback {
        let p = &r.trajectory.points;
        let dt = match p.get(1) {
            Some(b) => b.time_from_start.as_secs_f64() - p[0].time_from_start.as_secs_f64(),
            None => 0.0,
        };
        Playback {
            rate_hz: if dt > 0.0 { 1.0 / dt } else { FPS as f64 },
            names: r.trajectory.joint_names.clone(),
            frames: r
                .trajectory
                .points
                .iter()
                .map(|p| p.positions.clone())
                .zip(r.root_poses.iter().copied())
                .collect(),
            started: Instant::now(),
        }
    }

    /// The frame shown `elapsed_s` after the start: [`frame_index`] over these frames.
    pub fn frame_at(&self, elapsed_s: f64) -> usize {
        frame_index(elapsed_s, self.frames.len(), self.rate_hz)
    }

    /// The `/joint_states` message of frame `i`.
    pub fn joint_state(&self, i: usize, stamp: Time) -> JointState {
        JointState {
            header: Header {
                stamp,
                frame_id: String::new(),
            },
            name: self.names.clone(),
            position: self.frames[i].0.clone(),
            velocity: vec![],
            effort: vec![],
        }
    }

    /// The `/tf` message of frame `i`: the root link's pose in the world frame.
    pub fn tf(&self, i: usize, stamp: Time, world_frame: &str, root_link: &str) -> TfMessage {
        let pose = &self.frames[i].1;
        TfMessage {
            transforms: vec![TransformStamped {
                header: Header {
                    stamp,
                    frame_id: world_frame.to_string(),
                },
                child_frame_id: root_link.to_string(),
                transform: Transform {
                    translation: Vector3 {
                        x: pose.position.x,
                        y: pose.position.y,
                        z: pose.position.z,
                    },
                    rotation: pose.orientation,
                },
            }],
        }
    }
}

/// The frame shown `elapsed_s` after the start of a `frames`-frame motion at `rate_hz`: it
/// advances in real time and holds the last frame once the motion is over.
pub fn frame_index(elapsed_s: f64, frames: usize, rate_hz: f64) -> usize {
    ((elapsed_s * rate_hz + 1e-9) as usize).min(frames - 1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros::msgs::{JointTrajectoryPoint, Point};

    #[test]
    fn frame_index_follows_time_and_clamps_at_the_last_frame() {
        let fps = FPS as f64;
        let dt = 1.0 / fps;
        assert_eq!(frame_index(0.0, 80, fps), 0);
        assert_eq!(frame_index(0.5 * dt, 80, fps), 0);
        assert_eq!(frame_index(3.5 * dt, 80, fps), 3);
        assert_eq!(frame_index(79.5 * dt, 80, fps), 79);
        assert_eq!(frame_index(1000.0, 80, fps), 79, "holds the last frame");
        assert_eq!(frame_index(5.0, 1, fps), 0, "the idle pose is one frame");
        assert_eq!(frame_index(1.0, 198, 50.0), 50, "at the output rate");
    }

    #[test]
    fn playback_messages_of_a_result_frame() {
        let pose = |z: f64| Pose {
            position: Point { x: 1.0, y: 2.0, z },
            ..Default::default()
        };
        let mut r = MotionResult::default();
        r.trajectory.joint_names = vec!["a".into(), "b".into()];
        r.trajectory.points = (0..3)
            .map(|f| JointTrajectoryPoint {
                positions: vec![f as f64, -(f as f64)],
                time_from_start: crate::ros::msgs::Duration::from_secs_f64(f as f64 * 0.02),
                ..Default::default()
            })
            .collect();
        r.root_poses = (0..3).map(|f| pose(f as f64 / 10.0)).collect();
        let p = Playback::of_result(&r);
        assert_eq!(p.frames.len(), 3);
        assert!((p.rate_hz - 50.0).abs() < 1e-6, "{}", p.rate_hz);
        assert_eq!(p.frame_at(0.021), 1);
        let i = p.frame_at(10.0);
        assert_eq!(i, 2, "long after the end: the last frame");
        let stamp = Time { sec: 3, nanosec: 4 };
        let js = p.joint_state(i, stamp);
        assert_eq!(js.name, ["a", "b"]);
        assert_eq!(js.position, [2.0, -2.0]);
        assert_eq!(js.header.stamp, stamp);
        let tf = p.tf(i, stamp, "world", "pelvis");
        assert_eq!(tf.transforms.len(), 1);
        let t = &tf.transforms[0];
        assert_eq!(
            (t.header.frame_id.as_str(), t.child_frame_id.as_str()),
            ("world", "pelvis")
        );
        assert_eq!(
            (
                t.transform.translation.x,
                t.transform.translation.y,
                t.transform.translation.z
            ),
            (1.0, 2.0, 0.2)
        );

        let idle = Playback::idle(vec!["a".into(), "b".into(), "c".into()]);
        assert_eq!(idle.frame_at(3.0), 0);
        assert_eq!(idle.joint_state(0, stamp).position, [0.0; 3]);
    }
}
