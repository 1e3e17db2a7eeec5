//! What a motion is retargeted onto: the t2m humanoid (analytic, exact) or any URDF through a
//! joint map (IK), and the one pipeline both share: retarget, resample to the output rate, hold
//! the velocity limits, measure the limits.

use anyhow::Result;
use nalgebra::Vector3;
use ndarray::ArrayView3;
use std::path::Path;

use super::design::hml_to_ros;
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
        let mut traj = match self {
            Target::Humanoid(h) => retarget(h, joints, fps)?,
            Target::Mapped(m) => m.retarget(joints, fps)?,
        };
        if !same_rate {
            traj = resample(&traj, rate)?;
        }
        let held = limit_velocity(self.robot(), &mut traj);
        if !same_rate || held > 0 {
            let times = resampled_times(joints.shape()[0], fps, rate)?;
            match self {
                Target::Humanoid(h) => {
                    let p = resample_points(&ros_points(joints), fps, &times);
                    traj.fk_error = humanoid_error(h, &mut traj, &p);
                }
                Target::Mapped(m) => {
                    let p = resample_points(&m.targets(joints)?.positions, fps, &times);
                    m.put_feet_on_ground(&mut traj);
                    traj.fk_error = m.evaluate(&mut traj, &p);
                }
            }
        }
        traj.limits = Some(limit_report(self.robot(), &traj, held));
        Ok(traj)
    }
}

/// HumanML3D joints (y up) as REP 103 points per frame.
fn ros_points(joints: ArrayView3<f32>) -> Vec<Vec<Vector3<f64>>> {
    joints
        .outer_iter()
        .map(|f| {
            f.outer_iter()
                .map(|j| {
                    let r = hml_to_ros([j[0], j[1], j[2]]);
                    Vector3::new(r[0] as f64, r[1] as f64, r[2] as f64)
                })
                .collect()
        })
        .collect()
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
