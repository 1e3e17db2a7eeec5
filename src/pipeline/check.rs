//! [`RapierChecker`]: the node's [`MotionChecker`], the rapier ground scene plus the paper's joint
//! metrics, the robot dynamics check on a joint-mapped robot, and the reward that picks the best
//! candidate.
use super::{Candidate, CheckReport, MotionChecker, RobotMotion};
use crate::eval::physical::physical_metrics;
use crate::physics::{GroundParams, GroundScene};
use crate::robot::dynamics::{DynamicsModel, DynamicsParams};
use crate::robot::{retarget, Humanoid, Trajectory};
use anyhow::{Context, Result};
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
///
/// With [`Self::with_dynamics`] (a joint-mapped robot), the published trajectory itself, on
/// that robot at its published rate, also gets the dynamics check
/// (`crate::robot::dynamics::DynamicsModel::check`: residual wrench, zero-moment point in the
/// support polygon, joint torques against the effort limits), or the check that came with it
/// ([`RobotMotion::dynamics`]: the balance filter's, when its parameters are these); the report
/// carries its summary and verdict, which the gate uses when `gate.dynamics` is on. It does not
/// enter the reward: the reward ranks the human motion, the same for every robot.
pub struct RapierChecker {
    humanoid: Arc<Humanoid>,
    scene: GroundScene,
    dynamics: Option<RobotDynamics>,
}

/// The dynamics check of the published robot: its model (built once), its parameters, and
/// whether the trajectories it sees are the balance filter's.
struct RobotDynamics {
    model: DynamicsModel,
    params: DynamicsParams,
    balance_filtered: bool,
}

impl RapierChecker {
    /// A flat ground at height 0 (`GroundParams::default()`), no dynamics check.
    pub fn new(humanoid: Arc<Humanoid>) -> Self {
        RapierChecker {
            humanoid,
            scene: GroundScene::new(GroundParams::default()),
            dynamics: None,
        }
    }

    /// Also runs the dynamics check of `model` (the published robot's, `DynamicsModel::from_map`)
    /// with `params` on every trajectory of that robot; `balance_filtered` says whether those
    /// trajectories come from the balance filter (reported as it is).
    pub fn with_dynamics(
        mut self,
        model: DynamicsModel,
        params: DynamicsParams,
        balance_filtered: bool,
    ) -> Self {
        self.dynamics = Some(RobotDynamics {
            model,
            params,
            balance_filtered,
        });
        self
    }
}

impl RapierChecker {
    /// Whether `robot` is `c` on this checker's humanoid at `c`'s frames.
    fn is_humanoid_motion(&self, c: &Candidate, robot: &Trajectory) -> bool {
        robot.joint_names == self.humanoid.joint_names
            && robot.frames.len() == c.joints_m.shape()[0]
            && (robot.fps - c.fps as f64).abs() < 1e-9
    }
}

impl MotionChecker for RapierChecker {
    fn name(&self) -> String {
        let base = "rapier ground scene + eval::physical joint metrics";
        match &self.dynamics {
            Some(d) => format!("{base} + robot::dynamics on {}", d.model.robot.name),
            None => base.to_string(),
        }
    }

    fn check(&mut self, c: &Candidate, motion: &RobotMotion) -> Result<CheckReport> {
        let m = physical_metrics(c.joints_m.view(), c.skeleton);
        let robot = &motion.trajectory;
        // The dynamics of what is published: the trajectory as it is, on its own robot; the
        // retargeter's check of it when it ran one with these parameters (the balance filter
        // does), else checked here.
        let dynamics = match &self.dynamics {
            Some(d) if robot.joint_names == d.model.robot.joint_names => {
                let summary = match &motion.dynamics {
                    Some(done) if done.params == d.params => done.summary.clone(),
                    _ => {
                        d.model
                            .check(robot, &d.params)
                            .with_context(|| format!("dynamics check on {}", d.model.robot.name))?
                            .summary
                    }
                };
                Some((summary, d.balance_filtered))
            }
            _ => None,
        };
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
        let report = CheckReport::from_checks(&m, &rapier);
        Ok(match dynamics {
            Some((summary, filtered)) => report.with_dynamics(&summary, filtered),
            None => report,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::{goal, humanoid};
    use super::super::{Gate, MotionSource, Retargeter, StandInGenerator, TargetRetargeter};
    use super::*;
    use crate::motion::skeleton::T2M;
    use crate::robot::Target;

    #[test]
    fn real_retarget_and_rapier_check_of_the_stand_in_walk() {
        let h = humanoid();
        let rt = TargetRetargeter::new(Target::Humanoid((*h).clone()), None, "the t2m humanoid");
        let mut ck = RapierChecker::new(h.clone());
        let a = StandInGenerator::default()
            .generate(&goal("a person walks forward", 4.0), 0)
            .unwrap();
        let m = rt.retarget(&a).unwrap();
        assert_eq!(m.trajectory.frames.len(), 80);
        assert_eq!(m.trajectory.joint_names, h.joint_names);
        assert_eq!(rt.joint_names(), h.joint_names.as_slice());
        assert!(m
            .trajectory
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
            dynamics: false,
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
        let at_20 = TargetRetargeter::new(Target::Humanoid((*h).clone()), None, "the t2m humanoid")
            .retarget(&a)
            .unwrap();
        let at_50 = TargetRetargeter::new(Target::Humanoid((*h).clone()), Some(50.0), "urdf")
            .retarget(&a)
            .unwrap();
        assert_eq!(at_50.trajectory.frames.len(), 98);
        let r20 = ck.check(&a, &at_20).unwrap();
        let r50 = ck.check(&a, &at_50).unwrap();
        assert_eq!(r50.frames, 40);
        assert_eq!(r20, r50);
    }

    /// A checker with the G1's dynamics fills the dynamics fields from the check of the
    /// published trajectory itself (the same summary as a fresh `DynamicsModel::check`); the
    /// humanoid's trajectory, and a checker without dynamics, leave them empty.
    #[test]
    fn the_dynamics_fields_are_filled_for_the_g1_not_for_the_humanoid() {
        use super::super::test_support::{corpus_walk, dynamics_model, g1};
        use super::super::TargetRetargeter;
        use crate::robot::Target;
        let h = humanoid();
        let dynamics = crate::robot::dynamics::DynamicsParams::default();
        let c = corpus_walk(4);
        let g1 = g1();
        let model = dynamics_model(&g1);
        let mut ck = RapierChecker::new(h.clone()).with_dynamics(model.clone(), dynamics, false);
        assert!(ck.name().contains("robot::dynamics on"), "{}", ck.name());
        let traj = TargetRetargeter::new(g1.clone(), Some(50.0), "g1")
            .retarget(&c)
            .unwrap();
        let r = ck.check(&c, &traj).unwrap();
        assert!(
            traj.dynamics.is_none(),
            "the plain retarget checks no dynamics"
        );
        let s = model.check(&traj.trajectory, &dynamics).unwrap().summary;
        assert!(r.dynamics_checked && !r.balance_filtered, "{r:?}");
        assert_eq!(
            (
                r.dynamics_feasible,
                r.zmp_outside_fraction,
                r.residual_over_fraction,
                r.max_effort_ratio
            ),
            (
                s.feasible,
                s.zmp_outside_fraction as f32,
                s.residual_over_fraction as f32,
                s.max_effort_ratio as f32
            )
        );
        // The walk loads the joints: some torque, a real ratio to the effort limits.
        assert!(r.max_effort_ratio > 0.0, "{r:?}");
        // The rest of the report is the humanoid's, as without dynamics.
        let plain = RapierChecker::new(h.clone()).check(&c, &traj).unwrap();
        assert_eq!(
            CheckReport {
                dynamics_checked: false,
                dynamics_feasible: false,
                zmp_outside_fraction: 0.0,
                residual_over_fraction: 0.0,
                max_effort_ratio: 0.0,
                ..r.clone()
            },
            plain
        );
        assert!(!plain.dynamics_checked);
        // The humanoid's own trajectory is not the G1's: not checked, fields empty.
        let on_humanoid =
            TargetRetargeter::new(Target::Humanoid((*h).clone()), None, "the t2m humanoid")
                .retarget(&c)
                .unwrap();
        let rh = ck.check(&c, &on_humanoid).unwrap();
        assert!(!rh.dynamics_checked && !rh.dynamics_feasible, "{rh:?}");
        assert_eq!((rh.zmp_outside_fraction, rh.max_effort_ratio), (0.0, 0.0));
    }

    /// Behind the balance filter the published trajectory arrives with the filter's dynamics
    /// check, and the checker reports that one instead of checking again: the same summary as a
    /// fresh check of the trajectory; a carried check with other parameters is not used.
    #[test]
    fn the_balance_filters_dynamics_check_is_used_not_repeated() {
        use super::super::test_support::{corpus_walk, dynamics_model, g1};
        use super::super::TargetRetargeter;
        let h = humanoid();
        let dp = crate::robot::dynamics::DynamicsParams::default();
        let c = corpus_walk(4);
        let g1 = g1();
        let model = dynamics_model(&g1);
        let rt = TargetRetargeter::with_balance(
            g1.clone(),
            Some(50.0),
            "g1",
            Some(crate::robot::balance::BalanceParams::default()),
        )
        .unwrap();
        let mut motion = rt.retarget(&c).unwrap();
        let carried = motion.dynamics.clone().expect("the filter's check");
        assert_eq!(carried.params, dp);
        let fresh = model.check(&motion.trajectory, &dp).unwrap().summary;
        assert_eq!(
            (
                carried.summary.feasible,
                carried.summary.zmp_outside_fraction
            ),
            (fresh.feasible, fresh.zmp_outside_fraction)
        );
        assert_eq!(carried.summary.max_effort_ratio, fresh.max_effort_ratio);
        let mut ck = RapierChecker::new(h.clone()).with_dynamics(model.clone(), dp, true);
        let r = ck.check(&c, &motion).unwrap();
        assert!(r.dynamics_checked && r.balance_filtered, "{r:?}");
        assert_eq!(r.zmp_outside_fraction, fresh.zmp_outside_fraction as f32);
        // The checker reads what travels with the motion (marked here so it shows) ...
        let marked = 0.5 + fresh.zmp_outside_fraction / 2.0;
        motion
            .dynamics
            .as_mut()
            .unwrap()
            .summary
            .zmp_outside_fraction = marked;
        let r = ck.check(&c, &motion).unwrap();
        assert_eq!(r.zmp_outside_fraction, marked as f32);
        // ... unless it was checked with other parameters: then it checks again.
        motion.dynamics.as_mut().unwrap().params.friction_mu = 0.3;
        let r = ck.check(&c, &motion).unwrap();
        assert_eq!(r.zmp_outside_fraction, fresh.zmp_outside_fraction as f32);
    }
}
