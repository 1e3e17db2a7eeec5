//! [`UrdfRetargeter`]: the node's [`Retargeter`], `crate::robot::retarget` onto the humanoid URDF.
use super::{Candidate, Retargeter, RobotMotion};
use crate::robot::{retarget, Humanoid};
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
