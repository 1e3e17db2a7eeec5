//! [`RapierChecker`]: the node's [`MotionChecker`], the rapier ground scene plus the paper's joint
//! metrics, and the reward that picks the best candidate.
use super::{Candidate, CheckReport, MotionChecker, RobotMotion};
use crate::eval::physical::physical_metrics;
use crate::physics::{GroundParams, GroundScene};
use crate::robot::{retarget, Humanoid};
use anyhow::Result;
use std::sync::Arc;

/// The physics check: the rapier ground scene (`crate::physics::GroundScene::check`: ground
/// penetration of every robot link, limb self-intersection) on the retargeted robot, plus the
/// paper's four joint metrics (`crate::eval::physical::physical_metrics`) on the generated
/// skeleton motion. It always checks the humanoid: a motion on another robot or at another rate
/// is retargeted onto the humanoid at the motion's rate for the check.
///
/// Reward (higher is better, 0 for a clean motion): `-(skate_ratio + (float + penetrate + clip)
/// / (frames * CONTACT_HEIGHT_M) + (rapier penetrating frames + self-intersection frames) /
/// frames)`: each joint metric per frame in units of the paper's 5 cm threshold, the rapier
/// findings as the fraction of frames with a violation.
pub struct RapierChecker {
    humanoid: Arc<Humanoid>,
    scene: GroundScene,
}

impl RapierChecker {
    /// A flat ground at height 0 (`GroundParams::default()`).
    pub fn new(humanoid: Arc<Humanoid>) -> Self {
        RapierChecker {
            humanoid,
            scene: GroundScene::new(GroundParams::default()),
        }
    }
}

impl RapierChecker {
    /// Whether `robot` is `c` on this checker's humanoid at `c`'s frames.
    fn is_humanoid_motion(&self, c: &Candidate, robot: &RobotMotion) -> bool {
        robot.joint_names == self.humanoid.joint_names
            && robot.frames.len() == c.joints_m.shape()[0]
            && (robot.fps - c.fps as f64).abs() < 1e-9
    }
}

impl MotionChecker for RapierChecker {
    fn name(&self) -> String {
        "rapier ground scene + eval::physical joint metrics".to_string()
    }

    fn check(&mut self, c: &Candidate, robot: &RobotMotion) -> Result<CheckReport> {
        let m = physical_metrics(c.joints_m.view(), c.skeleton);
        // The gate judges the human motion on the humanoid, frame for frame with the joint
        // metrics: a motion retargeted onto another robot (`robot_map`) or resampled
        // (`output_rate_hz`) is checked on the humanoid's own retargeting at the motion's rate.
        let on_humanoid;
        let robot = if self.is_humanoid_motion(c, robot) {
            robot
        } else {
            on_humanoid = retarget(&self.humanoid, c.joints_m.view(), c.fps as f64)?;
            &on_humanoid
        };
        let rapier = self.scene.check(&self.humanoid, robot)?;
        Ok(CheckReport::from_checks(&m, &rapier))
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::{goal, humanoid};
    use super::super::{Gate, MotionSource, Retargeter, StandInGenerator, UrdfRetargeter};
    use super::*;
    use crate::motion::skeleton::T2M;

    #[test]
    fn real_retarget_and_rapier_check_of_the_stand_in_walk() {
        let h = humanoid();
        let rt = UrdfRetargeter::new(h.clone());
        let mut ck = RapierChecker::new(h.clone());
        let a = StandInGenerator::default()
            .generate(&goal("a person walks forward", 4.0), 0)
            .unwrap();
        let m = rt.retarget(&a).unwrap();
        assert_eq!(m.frames.len(), 80);
        assert_eq!(m.joint_names, h.joint_names);
        assert_eq!(rt.joint_names(), h.joint_names.as_slice());
        assert!(m
            .frames
            .iter()
            .all(|f| f.positions.iter().all(|v| v.is_finite())));
        let r = ck.check(&a, &m).unwrap();
        // The same metrics as eval::physical, not a copy.
        let pm = physical_metrics(a.joints_m.view(), &T2M);
        assert_eq!(
            (r.skate_ratio, r.float_m),
            (pm.skate_ratio as f32, pm.float_m as f32)
        );
        assert!(r.penetrate_m < 1e-6 && r.float_m < 1e-6, "{r:?}");
        assert!(r.skate_ratio < 0.2, "{r:?}");
        // The robot's soles rest on the ground and the arms clear the body.
        assert!(
            r.rapier_max_penetration_m < 0.01 && r.rapier_self_collision_frames == 0,
            "{r:?}"
        );

        // Lifted 30 cm: every frame floats; sunk 50 cm: rapier sees the robot in the ground.
        let mut up = a.clone();
        up.joints_m
            .index_axis_mut(ndarray::Axis(2), 1)
            .mapv_inplace(|v| v + 0.3);
        let ru = ck.check(&up, &rt.retarget(&up).unwrap()).unwrap();
        assert!((ru.float_m / 80.0 - 0.3).abs() < 0.01, "{ru:?}");
        assert!(ru.reward < r.reward - 4.0, "{ru:?} vs {r:?}");
        let mut down = a.clone();
        down.joints_m
            .index_axis_mut(ndarray::Axis(2), 1)
            .mapv_inplace(|v| v - 0.5);
        let rd = ck.check(&down, &rt.retarget(&down).unwrap()).unwrap();
        assert!(rd.penetrate_m / 80.0 > 0.45, "{rd:?}");
        assert_eq!(rd.rapier_penetrating_frames, 80, "{rd:?}");
        assert!(rd.rapier_max_penetration_m > 0.4, "{rd:?}");
        let gate = Gate {
            max_skate_ratio: 0.2,
            max_float_m: 0.05,
            max_penetrate_m: 0.05,
            max_clip_m: 0.02,
            max_rapier_penetration_m: 0.05,
        };
        assert!(!gate.passes(&ru) && !gate.passes(&rd));
    }

    /// A motion resampled to 50 Hz (or on another robot) is judged on the humanoid at the
    /// motion's 20 fps: the same report as the humanoid's own retargeting.
    #[test]
    fn a_resampled_motion_is_checked_on_the_humanoid_at_the_motion_rate() {
        use super::super::TargetRetargeter;
        use crate::robot::Target;
        let h = humanoid();
        let mut ck = RapierChecker::new(h.clone());
        let a = StandInGenerator::default()
            .generate(&goal("a person walks forward", 2.0), 0)
            .unwrap();
        let at_20 = UrdfRetargeter::new(h.clone()).retarget(&a).unwrap();
        let at_50 = TargetRetargeter::new(Target::Humanoid((*h).clone()), Some(50.0), "urdf")
            .retarget(&a)
            .unwrap();
        assert_eq!(at_50.frames.len(), 98);
        let r20 = ck.check(&a, &at_20).unwrap();
        let r50 = ck.check(&a, &at_50).unwrap();
        assert_eq!(r50.frames, 40);
        assert_eq!(r20, r50);
    }
}
