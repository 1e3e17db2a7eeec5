//! What a motion is retargeted onto: the t2m humanoid (analytic, exact) or any URDF through a
//! joint map (IK), and the one pipeline both share: retarget, resample to the output rate, hold
//! the velocity limits, measure the limits.

use anyhow::Result;
use nalgebra::Vector3;
use ndarray::ArrayView3;
use std::path::Path;

use super::design::ros_points;
use super::humanoid::Humanoid;
use super::joint_map::JointMap;
use super::model::Robot;
use super::retarget::{retarget, FkError, Trajectory};
use super::timing::{
    limit_report, limit_velocity, resample, resample_points, resampled_times, values_at_limits,
};

/// A retargeting target.
#[derive(Debug, Clone)]
pub enum Target {
    /// The project's t2m humanoid (or a URDF with a link per t2m joint).
    Humanoid(Humanoid),
    /// A robot through its joint map.
    Mapped(Box<JointMap>),
}

impl Target {
    /// The t2m humanoid from `urdf` (default: the built-in one), or the robot of a map file.
    pub fn load(urdf: Option<&Path>, robot_map: Option<&Path>) -> Result<Self> {
        Ok(match (robot_map, urdf) {
            (Some(m), None) => Target::Mapped(Box::new(JointMap::load(m)?)),
            (Some(_), Some(_)) => anyhow::bail!("give a URDF or a robot map, not both"),
            (None, Some(u)) => Target::Humanoid(Humanoid::load(u)?),
            (None, None) => Target::Humanoid(Humanoid::t2m()),
        })
    }

    /// The robot's kinematic tree.
    pub fn robot(&self) -> &Robot {
        match self {
            Target::Humanoid(h) => &h.robot,
            Target::Mapped(m) => &m.robot,
        }
    }

    /// Retargets joints `[T, 22, 3]` (HumanML3D) sampled at `fps`, output at `rate_hz`
    /// (default `fps`), every joint within its position and velocity limits.
    pub fn retarget(
        &self,
        joints: ArrayView3<f32>,
        fps: f64,
        rate_hz: Option<f64>,
    ) -> Result<Trajectory> {
        let rate = rate_hz.unwrap_or(fps);
        let same_rate = (rate - fps).abs() < 1e-9;
        // What the output is measured against: the joints themselves, or the map's targets.
        let (mut traj, reference) = match self {
            Target::Humanoid(h) => (retarget(h, joints, fps)?, ros_points(joints)),
            Target::Mapped(m) => {
                let (traj, targets) = m.retarget_with_targets(joints, fps)?;
                (traj, targets.positions)
            }
        };
        if !same_rate {
            traj = resample(&traj, rate)?;
        }
        let held = limit_velocity(self.robot(), &mut traj);
        if !same_rate || held > 0 {
            let times = resampled_times(joints.shape()[0], fps, rate)?;
            let p = resample_points(&reference, fps, &times);
            traj.fk_error = match self {
                Target::Humanoid(h) => humanoid_error(h, &mut traj, &p),
                Target::Mapped(m) => {
                    m.put_feet_on_ground(&mut traj);
                    m.evaluate(&mut traj, &p)
                }
            };
        }
        traj.limits = Some(limit_report(self.robot(), &traj, held));
        Ok(traj)
    }
}

/// Refills the humanoid's skeleton links by FK and measures them against `p`.
fn humanoid_error(h: &Humanoid, traj: &mut Trajectory, p: &[Vec<Vector3<f64>>]) -> FkError {
    let mut poses = vec![];
    let mut errs = vec![];
    for (f, target) in traj.frames.iter_mut().zip(p) {
        h.forward_kinematics(&f.root.isometry(), &f.positions, &mut poses);
        f.links = h.skeleton_positions(&poses);
        errs.push(
            f.links
                .iter()
                .zip(target)
                .map(|(l, t)| (Vector3::from(*l) - t).norm())
                .collect(),
        );
    }
    let names: Vec<String> = h
        .skeleton
        .joint_names
        .iter()
        .map(|s| s.to_string())
        .collect();
    FkError::from_errors(&names, &errs, values_at_limits(h, traj), h.num_dofs())
}
