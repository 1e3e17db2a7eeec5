//! The node's [`Retargeter`]: [`TargetRetargeter`] (`crate::robot::Target`: the humanoid or a
//! joint-mapped robot, at the output rate, through the balance filter on a joint-mapped robot
//! when asked).
use super::{Candidate, CheckedDynamics, Retargeter, RobotMotion};
use crate::robot::balance::{BalanceFilter, BalanceParams};
use crate::robot::Target;
use anyhow::{bail, Context, Result};

/// `crate::robot::Target::retarget`: onto the t2m humanoid or, through a joint map, any URDF
/// (parameter `robot_map`), resampled to `rate_hz` (parameter `output_rate_hz`; `None`: the
/// motion's own rate), joint position and velocity limits held. On a joint-mapped robot with
/// the balance filter (parameter `balance_filter`), the retarget is `BalanceFilter::retarget`
/// at that rate: the pelvis path shifted so that the robot's zero-moment point stays in its
/// support polygon (`crate::robot::balance`); the node publishes that trajectory.
pub struct TargetRetargeter {
    how: How,
    rate_hz: Option<f64>,
    /// What the target is, for [`Retargeter::name`].
    label: String,
}

/// The plain retarget, or the balance filter with its parameters.
enum How {
    Plain(Target),
    Balanced(Box<BalanceFilter>, BalanceParams),
}

impl TargetRetargeter {
    /// For `target` at `rate_hz`, the plain retarget; `label` says where the robot came from
    /// (a file name).
    pub fn new(target: Target, rate_hz: Option<f64>, label: impl Into<String>) -> Self {
        TargetRetargeter {
            how: How::Plain(target),
            rate_hz,
            label: label.into(),
        }
    }

    /// For `target` at `rate_hz`, through the balance filter with `balance` when that is set
    /// and `target` is a joint-mapped robot (the filter needs the robot's inertias and feet),
    /// else the plain retarget ([`Self::new`]). Fails when the robot's dynamics model does not
    /// build (no link with mass, a foot without collision geometry).
    pub fn with_balance(
        target: Target,
        rate_hz: Option<f64>,
        label: impl Into<String>,
        balance: Option<BalanceParams>,
    ) -> Result<Self> {
        let label = label.into();
        let how = match (balance, &target) {
            (Some(params), Target::Mapped(_)) => {
                let filter = BalanceFilter::new(target)
                    .with_context(|| format!("balance filter of {label} (balance_filter)"))?;
                How::Balanced(Box::new(filter), params)
            }
            _ => How::Plain(target),
        };
        Ok(TargetRetargeter {
            how,
            rate_hz,
            label,
        })
    }

    /// The robot retargeted onto.
    pub fn target(&self) -> &Target {
        match &self.how {
            How::Plain(t) => t,
            How::Balanced(f, _) => f.target(),
        }
    }

    /// Whether the trajectories go through the balance filter.
    pub fn balance_filtered(&self) -> bool {
        matches!(self.how, How::Balanced(..))
    }
}

impl Retargeter for TargetRetargeter {
    fn name(&self) -> String {
        let how = match (&self.how, self.target()) {
            (_, Target::Humanoid(_)) => "robot::Target onto the humanoid",
            (How::Plain(_), Target::Mapped(_)) => "robot::Target through the joint map",
            (How::Balanced(..), Target::Mapped(_)) => "robot::balance filter through the joint map",
        };
        let rate = match self.rate_hz {
            Some(r) => format!("{r} Hz"),
            None => "the motion's rate".into(),
        };
        let robot = self.target().robot();
        format!(
            "{how} {} ({}, {} joints) at {rate}",
            self.label,
            robot.name,
            robot.joint_names.len()
        )
    }
    fn joint_names(&self) -> &[String] {
        &self.target().robot().joint_names
    }
    fn retarget(&self, c: &Candidate) -> Result<RobotMotion> {
        let expected = match self.target() {
            Target::Humanoid(h) => h.skeleton.name,
            Target::Mapped(m) => m.skeleton.name,
        };
        if c.skeleton.name != expected {
            bail!(
                "candidate is on the {} skeleton, the robot on {expected}",
                c.skeleton.name
            );
        }
        match &self.how {
            How::Plain(t) => t
                .retarget(c.joints_m.view(), c.fps as f64, self.rate_hz)
                .map(RobotMotion::from),
            How::Balanced(f, params) => {
                // The filter works at one rate: the output rate, else the motion's own.
                let rate_hz = self.rate_hz.unwrap_or(c.fps as f64);
                let (trajectory, report) =
                    f.retarget(c.joints_m.view(), c.fps as f64, rate_hz, params)?;
                // The filter's full check of the kept trajectory travels with it: the checker
                // uses it instead of checking the same trajectory again (~19 ms per G1 goal).
                let dynamics = report.dynamics.map(|d| CheckedDynamics {
                    params: params.dynamics,
                    summary: d.summary,
                });
                Ok(RobotMotion {
                    trajectory,
                    dynamics,
                })
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::{corpus_walk, dynamics_model, g1, goal, humanoid};
    use super::super::{MotionSource, StandInGenerator};
    use super::*;

    #[test]
    fn target_retargeter_resamples_the_humanoid_to_the_output_rate() {
        let h = humanoid();
        let rt = TargetRetargeter::new(Target::Humanoid((*h).clone()), Some(50.0), "urdf");
        let c = StandInGenerator::default()
            .generate(&goal("a person walks forward", 2.0), 0)
            .unwrap();
        let m = rt.retarget(&c).unwrap().trajectory;
        assert_eq!(m.fps, 50.0);
        assert_eq!(m.joint_names, h.joint_names);
        assert_eq!(rt.joint_names(), h.joint_names.as_slice());
        // 40 frames at 20 fps span 1.95 s: 98 frames at 50 Hz.
        assert_eq!(m.frames.len(), 98);
        assert!(m.limits.is_some());
        assert!(rt.name().contains("at 50 Hz"), "{}", rt.name());
        let same = TargetRetargeter::new(Target::Humanoid((*h).clone()), None, "urdf");
        assert_eq!(same.retarget(&c).unwrap().trajectory.frames.len(), 40);
    }

    /// On the G1 with `balance_filter` on (the node's default parameters), the published walk
    /// is the balance filter's: not the plain retarget, and with more of its contact frames'
    /// ZMP within 2 cm of the support; off, it is the plain retarget frame for frame.
    #[test]
    fn the_g1_walk_is_published_balance_filtered_unless_turned_off() {
        use crate::robot::balance::BalanceSummary;
        // The node's default (`balance_filter: true`, `balance_passes: 6`).
        let balance = Some(crate::robot::balance::BalanceParams::default());
        let c = corpus_walk(3);
        let plain = TargetRetargeter::new(g1(), Some(50.0), "g1")
            .retarget(&c)
            .unwrap()
            .trajectory;
        let on = TargetRetargeter::with_balance(g1(), Some(50.0), "g1", balance.clone()).unwrap();
        let off = TargetRetargeter::with_balance(g1(), Some(50.0), "g1", None).unwrap();
        assert!(on.balance_filtered() && !off.balance_filtered());
        assert!(on.name().contains("balance filter"), "{}", on.name());
        let filtered = on.retarget(&c).unwrap().trajectory;
        let unfiltered = off.retarget(&c).unwrap().trajectory;
        assert_eq!(filtered.fps, 50.0);
        assert_eq!(filtered.frames.len(), plain.frames.len());
        assert_eq!(filtered.joint_names, plain.joint_names);
        for (a, b) in unfiltered.frames.iter().zip(&plain.frames) {
            assert_eq!((&a.positions, &a.root), (&b.positions, &b.root));
        }
        let moved_m = filtered
            .frames
            .iter()
            .zip(&plain.frames)
            .map(|(a, b)| {
                let (p, q) = (a.root.position, b.root.position);
                (p[0] - q[0]).hypot(p[1] - q[1])
            })
            .fold(0.0f64, f64::max);
        assert!(moved_m > 0.005, "the pelvis moved at most {moved_m} m");
        let model = dynamics_model(on.target());
        let dp = crate::robot::dynamics::DynamicsParams::default();
        let balanced = |t: &crate::robot::Trajectory| {
            BalanceSummary::of(&model.check(t, &dp).unwrap(), t).zmp_balanced_fraction
        };
        let (before, after) = (balanced(&plain), balanced(&filtered));
        eprintln!("corpus walk, G1 at 50 Hz: ZMP within 2 cm on {before:.3} -> {after:.3}");
        assert!(after > before, "zmp balanced {before} -> {after}");
        // The humanoid has no balance filter: the plain retarget whatever the parameter.
        let h = TargetRetargeter::with_balance(
            Target::Humanoid((*humanoid()).clone()),
            Some(50.0),
            "urdf",
            balance,
        )
        .unwrap();
        assert!(!h.balance_filtered());
    }
}
