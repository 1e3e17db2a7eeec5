//! What a motion is retargeted onto: the t2m humanoid (analytic, exact) or any URDF through a
//! joint map (IK), and the one pipeline both share: retarget, resample to the output rate, hold
//! the velocity limits, measure the limits.

use anyhow::Result;
use nalgebra::Vector3;
use ndarray::ArrayView3;
use std::path::Path;

use super::design::ros_points;
use super::humanoid::Humanoid;
use super::ik::Targets;
use super::joint_map::JointMap;
use super::model::Robot;
use super::retarget::{retarget, FkError, Trajectory};
use super::timing::{
    limit_report, limit_velocity, resample, resample_joints, resample_points, resampled_times,
    values_at_limits,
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
        // What the output is measured against (the joints themselves, or the map's targets),
        // and the rate the retarget ran at.
        let (traj, reference, solved_at) = match self {
            Target::Humanoid(h) if (rate - fps).abs() > 1e-9 => {
                // The analytic retarget is exact and cheap (~15 µs a frame): solved at the
                // output rate on the linearly interpolated joints, every output frame meets its
                // target. Interpolating its joint angles between the input frames instead left a
                // fast swing's wrist 5.4 cm off at 50 Hz (012314, docs/robot.md).
                let times = resampled_times(joints.shape()[0], fps, rate)?;
                let dense = resample_joints(joints, fps, &times);
                (
                    retarget(h, dense.view(), rate)?,
                    ros_points(dense.view()),
                    rate,
                )
            }
            Target::Humanoid(h) => (retarget(h, joints, fps)?, ros_points(joints), fps),
            Target::Mapped(m) => {
                let (traj, targets) = m.retarget_with_targets(joints, fps)?;
                (traj, targets.positions, fps)
            }
        };
        self.to_output_rate(traj, &reference, solved_at, rate)
    }

    /// A joint-mapped robot's IK on already-computed (e.g. balance-shifted) targets at `fps`,
    /// warm-started from `warm` where given (a trajectory this returned for nearby targets,
    /// [`JointMap::retarget_targets_warm`]), then the same output stage as [`Self::retarget`];
    /// measured against `targets`. Returns the output and the IK's own trajectory at `fps`, the
    /// next call's warm start.
    pub fn retarget_from_targets(
        &self,
        targets: &Targets,
        fps: f64,
        rate_hz: f64,
        warm: Option<&Trajectory>,
    ) -> Result<(Trajectory, Trajectory)> {
        let Target::Mapped(m) = self else {
            anyhow::bail!("IK targets need a joint-mapped robot");
        };
        let traj = m.retarget_targets_warm(targets, fps, warm)?;
        let out = self.to_output_rate(traj.clone(), &targets.positions, fps, rate_hz)?;
        Ok((out, traj))
    }

    /// Measures a joint-mapped robot's trajectory (at any rate) against `targets` at `fps`:
    /// refills its mapped links and its `fk_error`.
    pub fn measure_against(
        &self,
        traj: &mut Trajectory,
        targets: &Targets,
        fps: f64,
    ) -> Result<()> {
        let Target::Mapped(m) = self else {
            anyhow::bail!("IK targets need a joint-mapped robot");
        };
        let times: Vec<f64> = traj.frames.iter().map(|f| f.t_s).collect();
        let p = resample_points(&targets.positions, fps, &times);
        traj.fk_error = m.evaluate(traj, &p);
        Ok(())
    }

    /// Resamples `traj` (at `fps`) to `rate`, holds the velocity limits, and measures it against
    /// `reference` (points per input frame) where either changed it.
    fn to_output_rate(
        &self,
        mut traj: Trajectory,
        reference: &[Vec<Vector3<f64>>],
        fps: f64,
        rate: f64,
    ) -> Result<Trajectory> {
        let same_rate = (rate - fps).abs() < 1e-9;
        if !same_rate {
            traj = resample(&traj, rate)?;
        }
        let held = limit_velocity(self.robot(), &mut traj);
        if !same_rate || held > 0 {
            let times = resampled_times(reference.len(), fps, rate)?;
            let p = resample_points(reference, fps, &times);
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
