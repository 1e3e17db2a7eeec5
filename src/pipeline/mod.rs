//! The text-to-trajectory pipeline, without ROS: where motions come from ([`MotionSource`]), how
//! they become robot joint angles ([`Retargeter`]), how they are judged ([`MotionChecker`],
//! [`CheckReport`], [`Gate`]) and which candidate is kept ([`CandidateChoice`]). `motion_node`
//! (`crate::ros`) serves it over DDS and `reindiffuse demo` runs it on the command line; both
//! only talk to these types.
//!
//! Retargeting is `crate::robot::Target` onto the humanoid URDF or a joint-mapped robot
//! ([`TargetRetargeter`]); the check, always on the humanoid, is the rapier ground scene
//! (`crate::physics::GroundScene`) plus the four joint metrics of `crate::eval::physical`
//! ([`RapierChecker`]). Motions come from the MDM checkpoint ([`mdm::MdmSource`]) or, when no
//! model is configured, from the clearly labelled [`StandInGenerator`] (the procedural
//! generator's motions, no model), which says so in its `name()`: the node puts that in logs,
//! diagnostics and every result.
//!
//! - [`stand_in`] holds [`StandInGenerator`] (the generator's motions, by keyword).
//! - [`retarget`] holds [`TargetRetargeter`] (`robot::Target`, the humanoid or a joint-mapped
//!   robot at the output rate).
//! - [`check`] holds [`RapierChecker`].
//! - [`mdm`] holds [`mdm::MdmSource`], the MDM checkpoint as the motion source.
use crate::eval::physical::{PhysicalMetrics, CONTACT_HEIGHT_M};
use crate::motion::skeleton::Skeleton;
use crate::physics::ContactReport;
use crate::robot::dynamics::DynamicsSummary;
use anyhow::Result;
use ndarray::Array3;
use std::ops::ControlFlow;
use std::sync::atomic::{AtomicBool, Ordering};

pub mod check;
pub mod mdm;
pub mod retarget;
pub mod stand_in;

pub use check::RapierChecker;
pub use retarget::TargetRetargeter;
pub use stand_in::{StandInGenerator, STAND_IN_GENERATOR};

/// Frames per second of every motion the node publishes (HumanML3D's rate).
pub const FPS: f32 = crate::motion::skeleton::T2M_FPS;

/// Candidates sampled per goal by default (the node's `num_candidates`, the demo's
/// `--candidates`): one batch, the first that passes the gate is kept.
pub const DEFAULT_NUM_CANDIDATES: usize = 6;

/// One validated goal, with the node's defaults filled in.
#[derive(Debug, Clone, PartialEq)]
pub struct Goal {
    /// The goal's id (the action goal's UUID as hex for actions).
    pub goal_id: String,
    /// What the motion should show.
    pub text: String,
    /// Length of the motion, seconds.
    pub duration_s: f32,
    /// Seed of the sampling noise.
    pub seed: u64,
    /// Candidates to generate.
    pub num_candidates: u32,
    /// Classifier-free guidance scale (0: the model's own).
    pub guidance: f32,
}

/// A generated motion: joint positions on a dataset skeleton.
#[derive(Debug, Clone)]
pub struct Candidate {
    /// `[T, J, 3]` metres, y up, the HumanML3D convention (x left, z forward).
    pub joints_m: Array3<f32>,
    /// The skeleton of `joints_m`.
    pub skeleton: &'static Skeleton,
    /// Frames per second.
    pub fps: f32,
}

/// A motion on the robot: `crate::robot::retarget`'s trajectory (REP 103 root pose, URDF joint
/// values and FK link positions per frame) and, when the retargeter already checked its dynamics
/// (the balance filter runs the full check on the trajectory it keeps), that check, so that the
/// [`MotionChecker`] need not run it again.
#[derive(Debug, Clone)]
pub struct RobotMotion {
    /// What is published.
    pub trajectory: crate::robot::Trajectory,
    /// The dynamics check of `trajectory`, when the retargeter ran it.
    pub dynamics: Option<CheckedDynamics>,
}

/// A dynamics check the retargeter ran on the trajectory it returns, with the parameters it ran
/// with (a checker with other parameters checks again).
#[derive(Debug, Clone)]
pub struct CheckedDynamics {
    /// The check's parameters (friction, contact tolerance, thresholds).
    pub params: crate::robot::dynamics::DynamicsParams,
    /// Its summary and verdict.
    pub summary: DynamicsSummary,
}

impl From<crate::robot::Trajectory> for RobotMotion {
    /// A trajectory whose dynamics nobody has checked yet.
    fn from(trajectory: crate::robot::Trajectory) -> Self {
        RobotMotion {
            trajectory,
            dynamics: None,
        }
    }
}

/// The physics verdict on one candidate (see `reindiffuse_msgs/PhysicsReport`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CheckReport {
    /// `eval::physical` on the generated joints: skating ratio, and the float, penetrate and
    /// clip sums over frames (metres), as the paper (Table 1) defines them.
    pub skate_ratio: f32,
    /// Floating sum, metres.
    pub float_m: f32,
    /// Penetration sum, metres.
    pub penetrate_m: f32,
    /// Clipping sum, metres.
    pub clip_m: f32,
    /// Frames checked (the gate compares the sums per frame).
    pub frames: u32,
    /// Whether the rapier ground scene ran.
    pub rapier_checked: bool,
    /// Frames with a robot link in the ground.
    pub rapier_penetrating_frames: u32,
    /// Deepest link in the ground, metres.
    pub rapier_max_penetration_m: f32,
    /// Frames with links intersecting each other.
    pub rapier_self_collision_frames: u32,
    /// Higher is better; picks the best candidate.
    pub reward: f32,
    /// True when the robot dynamics check (`crate::robot::dynamics`, on a joint-mapped robot's
    /// own inertias, at the published rate) ran on the published trajectory.
    pub dynamics_checked: bool,
    /// The dynamics check's verdict (`DynamicsSummary::feasible`); false when not checked.
    pub dynamics_feasible: bool,
    /// Fraction of contact frames whose zero-moment point is more than the threshold
    /// (`dynamics.max_zmp_outside_m`) outside the support polygon.
    pub zmp_outside_fraction: f32,
    /// Fraction of frames whose residual force (what no contact explains) is over the threshold
    /// (`dynamics.max_residual_fraction` of m g).
    pub residual_over_fraction: f32,
    /// Largest joint torque over its URDF effort limit, any frame (1: at the limit).
    pub max_effort_ratio: f32,
    /// True when the published trajectory went through the balance filter
    /// (`crate::robot::balance`, parameter `balance_filter`).
    pub balance_filtered: bool,
}

impl CheckReport {
    /// The report of the joint metrics `m` and the rapier scene's `rapier` of one motion, with
    /// the reward of [`check::RapierChecker`] (higher is better, 0 for a clean motion):
    /// `-(skate_ratio + (float + penetrate + clip) / (frames * CONTACT_HEIGHT_M) + (rapier
    /// penetrating frames + self-intersection frames) / frames)`.
    pub fn from_checks(m: &PhysicalMetrics, rapier: &ContactReport) -> Self {
        let frames = rapier.frames.max(1);
        let n = frames as f64;
        let reward = -(m.skate_ratio
            + (m.float_m + m.penetrate_m + m.clip_m) / (n * CONTACT_HEIGHT_M)
            + (rapier.ground_penetration_frames + rapier.self_intersection_frames) as f64 / n);
        CheckReport {
            skate_ratio: m.skate_ratio as f32,
            float_m: m.float_m as f32,
            penetrate_m: m.penetrate_m as f32,
            clip_m: m.clip_m as f32,
            frames: frames as u32,
            rapier_checked: true,
            rapier_penetrating_frames: rapier.ground_penetration_frames as u32,
            rapier_max_penetration_m: rapier.ground_penetration_max_m,
            rapier_self_collision_frames: rapier.self_intersection_frames as u32,
            reward: reward as f32,
            ..Default::default()
        }
    }

    /// This report with the robot dynamics check's `summary` filled in; `balance_filtered` says
    /// whether the checked trajectory is the balance filter's.
    pub fn with_dynamics(mut self, summary: &DynamicsSummary, balance_filtered: bool) -> Self {
        self.dynamics_checked = true;
        self.dynamics_feasible = summary.feasible;
        self.zmp_outside_fraction = summary.zmp_outside_fraction as f32;
        self.residual_over_fraction = summary.residual_over_fraction as f32;
        self.max_effort_ratio = summary.max_effort_ratio as f32;
        self.balance_filtered = balance_filtered;
        self
    }
}

/// Thresholds of the physics gate, from the node parameters `gate.*`. The float, penetrate and
/// clip thresholds are per frame (the metric's sum over frames / frames), so one gate fits every
/// duration. The robot dynamics check's own thresholds (`dynamics.*`) decide its verdict in the
/// checker; the gate only says whether that verdict counts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gate {
    /// Largest skate ratio.
    pub max_skate_ratio: f32,
    /// Largest floating per frame, metres.
    pub max_float_m: f32,
    /// Largest penetration per frame, metres.
    pub max_penetrate_m: f32,
    /// Largest clipping per frame, metres.
    pub max_clip_m: f32,
    /// Deepest robot link in the rapier ground, metres.
    pub max_rapier_penetration_m: f32,
    /// Fail a candidate whose dynamics check ran and found it infeasible (parameter
    /// `gate.dynamics`; off: the check is reported, never gated).
    pub dynamics: bool,
}

impl Gate {
    /// The node's default gate (its `gate.*` parameters' defaults): at most a fifth of the
    /// contact frames skating, 5 cm floating, 5 cm penetrating and 2 cm clipping per frame, no
    /// robot link 5 cm in the rapier ground; the dynamics verdict reported, not gated.
    pub const DEFAULT: Gate = Gate {
        max_skate_ratio: 0.2,
        max_float_m: 0.05,
        max_penetrate_m: 0.05,
        max_clip_m: 0.02,
        max_rapier_penetration_m: 0.05,
        dynamics: false,
    };

    /// Whether a report passes every threshold.
    pub fn passes(&self, r: &CheckReport) -> bool {
        let n = r.frames.max(1) as f32;
        r.skate_ratio <= self.max_skate_ratio
            && r.float_m / n <= self.max_float_m
            && r.penetrate_m / n <= self.max_penetrate_m
            && r.clip_m / n <= self.max_clip_m
            && (!r.rapier_checked || r.rapier_max_penetration_m <= self.max_rapier_penetration_m)
            && (!self.dynamics || !r.dynamics_checked || r.dynamics_feasible)
    }
}

/// The choice among a goal's candidates, offered in the order they are checked: the first
/// that passes the gate, else the one with the highest reward (a pass beats any failure, so a
/// passing candidate is kept even when an earlier failing one scored higher).
#[derive(Debug)]
pub struct CandidateChoice<T> {
    best: Option<(T, f32, bool)>,
}

impl<T> Default for CandidateChoice<T> {
    fn default() -> Self {
        CandidateChoice { best: None }
    }
}

impl<T> CandidateChoice<T> {
    /// Offers one checked candidate with its reward and gate verdict; `true` once a candidate
    /// has passed (the rest need not be checked).
    pub fn offer(&mut self, item: T, reward: f32, passed: bool) -> bool {
        let keep = match &self.best {
            None => true,
            Some((_, _, true)) => false,
            Some((_, best_reward, false)) => passed || reward > *best_reward,
        };
        if keep {
            self.best = Some((item, reward, passed));
        }
        self.best.as_ref().is_some_and(|b| b.2)
    }

    /// The chosen candidate and whether it passed; `None` when nothing was offered.
    pub fn into_chosen(self) -> Option<(T, bool)> {
        self.best.map(|(item, _, passed)| (item, passed))
    }
}

/// What stage a goal's generation is in (the action feedback's `stage`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// Denoising (or, for the stand-in, its stepped delay): `step` of `total_steps`.
    Sampling,
    /// Retargeting and the physics check of candidate `candidate`.
    Checking,
}

impl Stage {
    /// The feedback text: `"sampling"`, `"checking"`.
    pub fn as_str(self) -> &'static str {
        match self {
            Stage::Sampling => "sampling",
            Stage::Checking => "checking",
        }
    }
}

/// Where one goal's generation stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Progress {
    /// What it is doing.
    pub stage: Stage,
    /// The candidate sampled or checked (0-based; a batch sampled at once reports 0).
    pub candidate: u32,
    /// Candidates in all.
    pub num_candidates: u32,
    /// Denoising steps done (while checking: the total).
    pub step: u32,
    /// Denoising steps per candidate.
    pub total_steps: u32,
}

/// Progress reports and cancellation of the goal being generated: a source calls
/// [`Control::report`] after each denoising step and stops when it says `Break`, so a cancelled
/// goal frees the worker within one step.
pub struct Control<'a> {
    cancel: Option<&'a AtomicBool>,
    on_progress: Option<&'a mut dyn FnMut(&Progress)>,
    last: Option<Progress>,
}

impl<'a> Control<'a> {
    /// No reports, never cancelled (the topic goals, the tests).
    pub fn none() -> Control<'static> {
        Control {
            cancel: None,
            on_progress: None,
            last: None,
        }
    }

    /// Reports to `on_progress`; cancelled once `cancel` is set.
    pub fn new(cancel: &'a AtomicBool, on_progress: &'a mut dyn FnMut(&Progress)) -> Control<'a> {
        Control {
            cancel: Some(cancel),
            on_progress: Some(on_progress),
            last: None,
        }
    }

    /// Whether the goal was cancelled.
    pub fn is_cancelled(&self) -> bool {
        self.cancel.is_some_and(|c| c.load(Ordering::SeqCst))
    }

    /// Reports `p`; `Break` when the goal was cancelled (stop generating).
    pub fn report(&mut self, p: Progress) -> ControlFlow<()> {
        self.last = Some(p);
        if let Some(f) = self.on_progress.as_mut() {
            f(&p);
        }
        if self.is_cancelled() {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    }

    /// The last progress reported.
    pub fn last(&self) -> Option<Progress> {
        self.last
    }
}

/// Where one goal's time went, seconds per stage of the node's path: what the node logs per
/// goal, shows in `/diagnostics` (`last_stage_*_s`) and `scripts/bench-ros.sh` sums up, so the
/// next bottleneck is visible.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StageTimes {
    /// Text embedding (the text encoder; next to nothing for a cached text).
    pub text_s: f64,
    /// The sampler's model calls for the goal's batch of candidates (a source without a
    /// breakdown: its whole generation).
    pub sampling_s: f64,
    /// De-normalisation and `recover_from_ric` of the batch.
    pub recover_s: f64,
    /// Retargeting of the candidates checked (through the balance filter where it is on).
    pub retarget_s: f64,
    /// The physics check of the candidates checked (joint metrics, rapier scene, dynamics).
    pub check_s: f64,
    /// Building the trajectories and the result message.
    pub message_s: f64,
}

impl StageTimes {
    /// The stages by name, in the order of the path.
    pub fn named(&self) -> [(&'static str, f64); 6] {
        [
            ("text", self.text_s),
            ("sampling", self.sampling_s),
            ("recover", self.recover_s),
            ("retarget", self.retarget_s),
            ("check", self.check_s),
            ("message", self.message_s),
        ]
    }

    /// `text 0.1, sampling 40.2, ...` in milliseconds, for the node's log line.
    pub fn summary_ms(&self) -> String {
        self.named()
            .iter()
            .map(|(n, s)| format!("{n} {:.1}", s * 1e3))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// Produces candidate motions for a goal. `attempt` counts regenerations (0 first) so a source
/// can vary its seed. Runs on the node's worker thread, never on the DDS executor.
pub trait MotionSource: Send {
    /// For logs, diagnostics and `MotionResult.generator`.
    fn name(&self) -> String;
    /// Where it runs (`"cpu"`, `"cuda:0"`, `"none"` for procedural stand-ins).
    fn device(&self) -> String;
    /// The coverage of a goal's text before sampling (`crate::eval::coverage`): its nearest
    /// training captions in the source's own text encoder space. `Ok(None)`: unknown (no caption
    /// index, e.g. a procedural source), and nothing is flagged.
    fn prompt_coverage(&mut self, _text: &str) -> Result<Option<crate::eval::coverage::Coverage>> {
        Ok(None)
    }
    /// One candidate for `goal`.
    fn generate(&mut self, goal: &Goal, attempt: u32) -> Result<Candidate>;
    /// The text, sampling and recovery times of the last [`MotionSource::generate_batch`]
    /// (`retarget_s`, `check_s`, `message_s` 0); `None` when the source has no breakdown.
    fn last_stage_times(&self) -> Option<StageTimes> {
        None
    }
    /// `count` candidates for one goal, reporting to `control` and stopping early (what it
    /// returns then is discarded) once it is cancelled. A source that can sample them side by
    /// side (one batch: about the cost of one on a GPU or a many-core CPU) overrides this; the
    /// default generates attempts `0..count` one after another, checking between candidates.
    fn generate_batch(
        &mut self,
        goal: &Goal,
        count: u32,
        control: &mut Control<'_>,
    ) -> Vec<Result<Candidate>> {
        let mut out = Vec::new();
        for attempt in 0..count {
            let c = self.generate(goal, attempt);
            let p = Progress {
                stage: Stage::Sampling,
                candidate: attempt,
                num_candidates: count,
                step: 1,
                total_steps: 1,
            };
            out.push(c);
            if control.report(p).is_break() {
                break;
            }
        }
        out
    }
}

/// Maps a skeleton motion to the robot's joints.
pub trait Retargeter: Send {
    /// For logs and diagnostics.
    fn name(&self) -> String;
    /// The URDF's movable joints, in output column order.
    fn joint_names(&self) -> &[String];
    /// The candidate on the robot.
    fn retarget(&self, candidate: &Candidate) -> Result<RobotMotion>;
}

/// Judges physical plausibility.
pub trait MotionChecker: Send {
    /// For logs and diagnostics.
    fn name(&self) -> String;
    /// The physics verdict on a candidate and its robot motion.
    fn check(&mut self, candidate: &Candidate, robot: &RobotMotion) -> Result<CheckReport>;
}

/// Helpers shared by the unit tests of the source modules.
#[cfg(test)]
pub(crate) mod test_support {
    use super::Goal;
    use crate::robot::Humanoid;
    use std::path::Path;
    use std::sync::Arc;

    pub(crate) fn goal(text: &str, d: f32) -> Goal {
        Goal {
            goal_id: "g".into(),
            text: text.into(),
            duration_s: d,
            seed: 1,
            num_candidates: 1,
            guidance: 2.5,
        }
    }

    /// The committed humanoid (`urdf/humanoid.urdf`).
    pub(crate) fn humanoid() -> Arc<Humanoid> {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(crate::robot::URDF_PATH);
        Arc::new(Humanoid::load(path).expect("urdf/humanoid.urdf"))
    }

    /// The committed G1 map (`urdf/g1.yaml`).
    pub(crate) fn g1() -> crate::robot::Target {
        let map = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("urdf/g1.yaml");
        crate::robot::Target::load(None, Some(&map)).expect("urdf/g1.yaml")
    }

    /// The dynamics model of a joint-mapped target such as [`g1`]'s.
    pub(crate) fn dynamics_model(
        target: &crate::robot::Target,
    ) -> crate::robot::dynamics::DynamicsModel {
        let crate::robot::Target::Mapped(map) = target else {
            panic!("the dynamics model needs a joint-mapped robot")
        };
        crate::robot::dynamics::DynamicsModel::from_map(map).expect("its dynamics model")
    }

    /// A corpus walk (`synth::generate_family`) at 20 fps.
    pub(crate) fn corpus_walk(seed: u64) -> super::Candidate {
        use rand::SeedableRng;
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        super::Candidate {
            joints_m: crate::synth::generate_family(crate::synth::families::Family::Walk, &mut rng)
                .joints,
            skeleton: &crate::motion::skeleton::T2M,
            fps: 20.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{CandidateChoice, CheckReport, Gate};

    /// `gate.dynamics` on fails a report whose dynamics check found the motion infeasible; off,
    /// the same report passes; a report without the check (the humanoid) passes either way.
    #[test]
    fn the_dynamics_verdict_gates_only_when_asked() {
        let off = Gate::DEFAULT;
        let on = Gate {
            dynamics: true,
            ..off
        };
        let clean = CheckReport {
            frames: 100,
            rapier_checked: true,
            ..CheckReport::default()
        };
        let infeasible = CheckReport {
            dynamics_checked: true,
            dynamics_feasible: false,
            zmp_outside_fraction: 0.4,
            ..clean.clone()
        };
        let feasible = CheckReport {
            dynamics_feasible: true,
            zmp_outside_fraction: 0.0,
            ..infeasible.clone()
        };
        assert!(off.passes(&infeasible) && !on.passes(&infeasible));
        assert!(on.passes(&feasible) && on.passes(&clean) && off.passes(&clean));
        // The dynamics gate adds to the others: a skating motion fails with either.
        let skating = CheckReport {
            skate_ratio: 0.5,
            ..feasible.clone()
        };
        assert!(!on.passes(&skating) && !off.passes(&skating));
    }

    #[test]
    fn a_pass_beats_any_failure_then_the_reward_decides() {
        let mut c = CandidateChoice::default();
        assert!(!c.offer("a", 0.5, false));
        assert!(
            !c.offer("b", 0.2, false),
            "a lower failing reward is not kept"
        );
        assert!(!c.offer("c", 0.7, false));
        assert!(c.offer("d", 0.1, true), "a pass ends the search");
        assert!(c.offer("e", 0.9, true), "the first pass stays chosen");
        assert_eq!(c.into_chosen(), Some(("d", true)));
        let mut failing = CandidateChoice::default();
        failing.offer(1, 0.3, false);
        failing.offer(2, 0.6, false);
        assert_eq!(failing.into_chosen(), Some((2, false)));
        assert_eq!(CandidateChoice::<u8>::default().into_chosen(), None);
    }
}
