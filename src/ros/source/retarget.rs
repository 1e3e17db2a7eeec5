//! The node's [`Retargeter`]s: [`TargetRetargeter`] (`crate::robot::Target`: the humanoid or a
//! joint-mapped robot, at the output rate; what the node runs) and [`UrdfRetargeter`]
//! (`crate::robot::retarget` onto the humanoid URDF at the motion's rate).
use super::{Candidate, Retargeter, RobotMotion};
use crate::robot::{retarget, Humanoid, Target};
use anyhow::{bail, Result};
use std::sync::Arc;

/// `crate::robot::retarget` onto the humanoid URDF (`urdf/humanoid.urdf`, the t2m skeleton's
/// robot): analytic joint-by-joint fit, limits respected, FK-checked.
pub struct UrdfRetargeter {
    humanoid: Arc<Humanoid>,
}

impl UrdfRetargeter {
    /// For `humanoid` (shared with the [`super::RapierChecker`]).
    pub fn new(humanoid: Arc<Humanoid>) -> Self {
        UrdfRetargeter { humanoid }
    }
}

impl Retargeter for UrdfRetargeter {
    fn name(&self) -> String {
        format!(
            "robot::retarget onto {} ({} joints)",
            self.humanoid.name,
            self.humanoid.num_dofs()
        )
    }
    fn joint_names(&self) -> &[String] {
        &self.humanoid.joint_names
    }
    fn retarget(&self, c: &Candidate) -> Result<RobotMotion> {
        if c.skeleton.name != self.humanoid.skeleton.name {
            bail!(
                "candidate is on the {} skeleton, the robot on {}",
                c.skeleton.name,
                self.humanoid.skeleton.name
            );
        }
        retarget(&self.humanoid, c.joints_m.view(), c.fps as f64)
    }
}

/// `crate::robot::Target::retarget`: onto the t2m humanoid or, through a joint map, any URDF
/// (parameter `robot_map`), resampled to `rate_hz` (parameter `output_rate_hz`; `None`: the
/// motion's own rate), joint position and velocity limits held.
pub struct TargetRetargeter {
    target: Target,
    rate_hz: Option<f64>,
    /// What the target is, for [`Retargeter::name`].
    label: String,
}

impl TargetRetargeter {
    /// For `target` at `rate_hz`; `label` says where the robot came from (a file name).
    pub fn new(target: Target, rate_hz: Option<f64>, label: impl Into<String>) -> Self {
        TargetRetargeter {
            target,
            rate_hz,
            label: label.into(),
        }
    }

    /// The robot retargeted onto.
    pub fn target(&self) -> &Target {
        &self.target
    }
}

impl Retargeter for TargetRetargeter {
    fn name(&self) -> String {
        let robot = self.target.robot();
        let how = match self.target {
            Target::Humanoid(_) => "robot::Target onto the humanoid",
            Target::Mapped(_) => "robot::Target through the joint map",
        };
        let rate = match self.rate_hz {
            Some(r) => format!("{r} Hz"),
            None => "the motion's rate".into(),
        };
        format!(
            "{how} {} ({}, {} joints) at {rate}",
            self.label,
            robot.name,
            robot.joint_names.len()
        )
    }
    fn joint_names(&self) -> &[String] {
        &self.target.robot().joint_names
    }
    fn retarget(&self, c: &Candidate) -> Result<RobotMotion> {
        let expected = match &self.target {
            Target::Humanoid(h) => h.skeleton.name,
            Target::Mapped(m) => m.skeleton.name,
        };
        if c.skeleton.name != expected {
            bail!(
                "candidate is on the {} skeleton, the robot on {expected}",
                c.skeleton.name
            );
        }
        self.target
            .retarget(c.joints_m.view(), c.fps as f64, self.rate_hz)
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::{goal, humanoid};
    use super::super::{MotionSource, StandInGenerator};
    use super::*;

    #[test]
    fn target_retargeter_resamples_the_humanoid_to_the_output_rate() {
        let h = humanoid();
        let rt = TargetRetargeter::new(Target::Humanoid((*h).clone()), Some(50.0), "urdf");
        let c = StandInGenerator::default()
            .generate(&goal("a person walks forward", 2.0), 0)
            .unwrap();
        let m = rt.retarget(&c).unwrap();
        assert_eq!(m.fps, 50.0);
        assert_eq!(m.joint_names, h.joint_names);
        assert_eq!(rt.joint_names(), h.joint_names.as_slice());
        // 40 frames at 20 fps span 1.95 s: 98 frames at 50 Hz.
        assert_eq!(m.frames.len(), 98);
        assert!(m.limits.is_some());
        assert!(rt.name().contains("at 50 Hz"), "{}", rt.name());
        let same = TargetRetargeter::new(Target::Humanoid((*h).clone()), None, "urdf");
        assert_eq!(same.retarget(&c).unwrap().frames.len(), 40);
    }
}
