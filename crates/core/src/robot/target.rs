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
        match self {
            Target::Humanoid(h) if (rate - fps).abs() > 1e-9 => {
                // The analytic retarget is exact and cheap (~15 µs a frame): solved at the
                // output rate on the joints resampled bone by bone, every output frame meets its
                // target. Interpolating its joint angles between the input frames instead left a
                // fast swing's wrist 5.4 cm off at 50 Hz (012314, docs/robot.md).
                let times = resampled_times(joints.shape()[0], fps, rate)?;
                let dense = resample_joints(joints, fps, &times, h.skeleton.parents);
                let traj = retarget(h, dense.view(), rate)?;
                let points = ros_points(dense.view());
                self.to_output_rate(traj, Reference::Points(&points), rate, rate)
            }
            Target::Humanoid(h) => {
                let points = ros_points(joints);
                self.to_output_rate(
                    retarget(h, joints, fps)?,
                    Reference::Points(&points),
                    fps,
                    rate,
                )
            }
            Target::Mapped(m) => {
                let (traj, targets) = m.retarget_with_targets(joints, fps)?;
                self.to_output_rate(traj, Reference::Targets(&targets), fps, rate)
            }
        }
    }

    /// A joint-mapped robot's IK on already-computed (e.g. balance-shifted) targets at `fps`,
    /// warm-started from `warm` where given (a trajectory this returned for nearby targets,
    /// [`JointMap::retarget_targets_warm`]), then the same output stage as [`Self::retarget`]
    /// ([`Self::output_from_ik`]; `refine`: its planted frames re-solved); measured against
    /// `targets`. Returns the output and the IK's own trajectory at `fps`, the next call's warm
    /// start.
    pub fn retarget_from_targets(
        &self,
        targets: &Targets,
        fps: f64,
        rate_hz: f64,
        warm: Option<&Trajectory>,
        refine: bool,
    ) -> Result<(Trajectory, Trajectory)> {
        let Target::Mapped(m) = self else {
            anyhow::bail!("IK targets need a joint-mapped robot");
        };
        let traj = m.retarget_targets_warm(targets, fps, warm)?;
        let out = self.output_from_ik(traj.clone(), targets, fps, rate_hz, refine)?;
        Ok((out, traj))
    }

    /// The output stage of a joint-mapped robot's IK trajectory `ik` at `fps` (from
    /// [`Self::retarget_from_targets`]): resampled to `rate_hz`, with `refine` its frames between
    /// two input frames that plant a foot re-solved ([`JointMap::refine_planted`]; what
    /// [`Self::retarget`] always does), the velocity limits held, measured against `targets`.
    /// A balance filter's intermediate passes leave `refine` off (only their balance is
    /// looked at) and refine the pass they keep.
    pub fn output_from_ik(
        &self,
        ik: Trajectory,
        targets: &Targets,
        fps: f64,
        rate_hz: f64,
        refine: bool,
    ) -> Result<Trajectory> {
        let reference = if refine {
            Reference::Targets(targets)
        } else {
            Reference::Points(&targets.positions)
        };
        self.to_output_rate(ik, reference, fps, rate_hz)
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

    /// Resamples `traj` (at `fps`) to `rate` (a map's planted frames re-solved,
    /// [`JointMap::refine_planted`]), holds the velocity limits, and measures it against
    /// `reference` where either changed it.
    fn to_output_rate(
        &self,
        mut traj: Trajectory,
        reference: Reference,
        fps: f64,
        rate: f64,
    ) -> Result<Trajectory> {
        let same_rate = (rate - fps).abs() < 1e-9;
        if !same_rate {
            traj = resample(&traj, rate)?;
            if let (Target::Mapped(m), Reference::Targets(t)) = (self, &reference) {
                m.refine_planted(&mut traj, t, fps);
            }
        }
        let held = limit_velocity(self.robot(), &mut traj);
        if !same_rate || held > 0 {
            let points = match reference {
                Reference::Points(p) => p,
                Reference::Targets(t) => &t.positions,
            };
            let times = resampled_times(points.len(), fps, rate)?;
            let p = resample_points(points, fps, &times);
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

/// What an output is measured against, per input frame: the humanoid's joints, or a map's IK
/// targets (whose planted feet the output stage also keeps).
enum Reference<'a> {
    Points(&'a [Vec<Vector3<f64>>]),
    Targets(&'a Targets),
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
