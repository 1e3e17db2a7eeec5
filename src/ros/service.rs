//! What the node does with one goal, without any DDS: validation ([`validate_goal`]) and the
//! generate -> retarget -> check -> pick loop ([`MotionService::process`]) that turns a goal into
//! a `MotionResult` and its `JointTrajectory`.
use super::msgs::{
    self, Duration, Header, JointTrajectory, JointTrajectoryPoint, MotionGoal, MotionResult,
    MultiDofJointTrajectory, MultiDofJointTrajectoryPoint, Pose, Time, Transform, Twist, Vector3,
};
use super::params::{NodeParams, MAX_DURATION_S, MAX_TEXT_CHARS};
use crate::eval::coverage::Coverage;
use crate::pipeline::{
    Candidate, CandidateChoice, CheckReport, Control, Gate, Goal, MotionChecker, MotionSource,
    Progress, Retargeter, RobotMotion, Stage, StageTimes,
};
use crate::robot::Trajectory;
use std::time::Instant;

/// Checks a goal and fills in the node's defaults; `Err` is the REJECTED reason.
pub fn validate_goal(
    raw: &MotionGoal,
    params: &NodeParams,
    fallback_id: &str,
    fallback_seed: u64,
) -> Result<Goal, String> {
    let text = raw.text.trim();
    if text.is_empty() {
        return Err("text is empty".into());
    }
    let chars = raw.text.chars().count();
    if chars > MAX_TEXT_CHARS {
        return Err(format!(
            "text has {chars} characters, more than {MAX_TEXT_CHARS}"
        ));
    }
    if let Some(c) = raw.text.chars().find(|c| c.is_control()) {
        return Err(format!(
            "text contains the control character U+{:04X}",
            c as u32
        ));
    }
    let d = raw.duration_s;
    if !d.is_finite() || d <= 0.0 || d > MAX_DURATION_S {
        return Err(format!("duration_s = {d} is not in (0, {MAX_DURATION_S}]"));
    }
    if !raw.guidance.is_finite() || raw.guidance < 0.0 {
        return Err(format!(
            "guidance = {} must be >= 0 (0: the node's default)",
            raw.guidance
        ));
    }
    if raw.num_candidates > 64 {
        return Err(format!(
            "num_candidates = {} is more than 64",
            raw.num_candidates
        ));
    }
    if raw.goal_id.chars().count() > 256 || raw.goal_id.chars().any(|c| c.is_control()) {
        return Err("goal_id is longer than 256 characters or contains control characters".into());
    }
    Ok(Goal {
        goal_id: if raw.goal_id.is_empty() {
            fallback_id.to_string()
        } else {
            raw.goal_id.clone()
        },
        text: text.to_string(),
        duration_s: d,
        seed: if raw.seed < 0 {
            fallback_seed
        } else {
            raw.seed as u64
        },
        num_candidates: if raw.num_candidates == 0 {
            params.num_candidates as u32
        } else {
            raw.num_candidates
        },
        guidance: if raw.guidance == 0.0 {
            params.guidance as f32
        } else {
            raw.guidance
        },
    })
}

/// A plain-text goal as a `MotionGoal` with the node's default duration.
pub fn goal_from_text(text: &str, params: &NodeParams) -> MotionGoal {
    MotionGoal {
        goal_id: String::new(),
        text: text.to_string(),
        duration_s: params.default_duration_s as f32,
        seed: -1,
        num_candidates: 0,
        guidance: 0.0,
    }
}

/// A result that carries no motion (REJECTED, BUSY, FAILED, CANCELED), stamped `stamp`.
pub fn empty_result(
    stamp: Time,
    goal_id: &str,
    text: &str,
    status: u8,
    message: String,
    generator: &str,
    frame: &str,
) -> MotionResult {
    MotionResult {
        header: Header {
            stamp,
            frame_id: frame.to_string(),
        },
        goal_id: goal_id.to_string(),
        text: text.to_string(),
        status,
        status_message: message,
        generator: generator.to_string(),
        ..Default::default()
    }
}

/// How the published trajectories are stamped and filled: the parameters
/// `trajectory_lead_s`, `trajectory_accelerations` and `odom_frame`, and the robot's root link
/// (the joint of the root trajectory).
#[derive(Debug, Clone, PartialEq)]
pub struct TrajectoryOptions {
    /// 0: `header.stamp` 0, "start on receipt" for a joint_trajectory_controller; > 0: the time
    /// of publishing plus this many seconds.
    pub lead_s: f64,
    /// Fill `accelerations` (central differences of the velocities).
    pub accelerations: bool,
    /// `header.frame_id` of the root trajectory (REP 105's `odom`).
    pub odom_frame: String,
    /// The one joint name of the root trajectory: the robot's root link.
    pub root_link: String,
}

impl Default for TrajectoryOptions {
    fn default() -> Self {
        TrajectoryOptions {
            lead_s: 0.0,
            accelerations: false,
            odom_frame: "odom".into(),
            root_link: "base_link".into(),
        }
    }
}

impl TrajectoryOptions {
    /// The trajectories' `header.stamp` for a motion published at `now`: 0 without a lead,
    /// else `now + lead_s`.
    pub fn stamp(&self, now: Time) -> Time {
        if self.lead_s > 0.0 {
            now.plus_secs_f64(self.lead_s)
        } else {
            Time::default()
        }
    }
}

/// The generator, retargeter and checker, the gate between them, and how trajectories are
/// written.
pub struct MotionService {
    /// Generates the candidates.
    pub source: Box<dyn MotionSource>,
    /// Maps them onto the robot.
    pub retargeter: Box<dyn Retargeter>,
    /// Judges them.
    pub checker: Box<dyn MotionChecker>,
    /// Which candidates pass.
    pub gate: Gate,
    /// Frame of the root poses and the trajectories' headers.
    pub world_frame: String,
    /// How trajectories are stamped and filled.
    pub trajectory: TrajectoryOptions,
    /// Stamps results and trajectories (the wall clock, or `/clock` with `use_sim_time`).
    pub clock: crate::ros::clock::Clock,
    /// Fail a goal whose text the training captions do not cover, before sampling it
    /// (parameter `coverage.reject`); false: serve it, the result saying why it is uncovered.
    pub coverage_reject: bool,
}

/// Writes `coverage` into the result's `coverage_*` fields (unknown when `None`).
pub fn set_coverage(r: &mut MotionResult, coverage: Option<&Coverage>) {
    (
        r.coverage_known,
        r.covered,
        r.coverage_nearest_cosine,
        r.coverage_reason,
    ) = match coverage {
        Some(c) => (true, c.covered, c.nearest_cosine, c.reason.clone()),
        None => (false, false, 0.0, String::new()),
    };
}

/// One processed goal: the result (always), the root (floating-base) trajectory, and whether
/// both trajectories should also go out on `/motion_trajectory` and `/motion_root_trajectory`.
pub struct Outcome {
    /// The goal's result.
    pub result: MotionResult,
    /// Where the goal's time went (not in the message: the node's log and diagnostics).
    pub stages: crate::pipeline::StageTimes,
    /// The root link's trajectory.
    pub root_trajectory: MultiDofJointTrajectory,
    /// Whether the trajectories go out (passed, or `gate.publish_failed`).
    pub publish_trajectory: bool,
}

impl MotionService {
    /// An outcome without a motion (`status` CANCELED or FAILED, `message` why), after `tried`
    /// candidates.
    fn no_motion(
        &self,
        goal: &Goal,
        status: u8,
        message: String,
        generator: &str,
        tried: u32,
        timings: msgs::Timings,
    ) -> Outcome {
        let mut r = empty_result(
            self.clock.now(),
            &goal.goal_id,
            &goal.text,
            status,
            message,
            generator,
            &self.world_frame,
        );
        r.candidates_tried = tried;
        r.timings = timings;
        Outcome {
            result: r,
            stages: Default::default(),
            root_trajectory: MultiDofJointTrajectory::default(),
            publish_trajectory: false,
        }
    }

    /// Generates up to `goal.num_candidates` candidates, stopping at the first that passes the
    /// gate, and returns it, else the best by reward ([`CandidateChoice`]). `received` is when
    /// the goal arrived (for timings).
    pub fn process(&mut self, goal: &Goal, received: Instant, publish_failed: bool) -> Outcome {
        self.process_with(goal, received, publish_failed, &mut Control::none())
    }

    /// [`MotionService::process`] reporting to `control` (each denoising step, each candidate
    /// checked) and stopping when it is cancelled: between denoising steps while sampling,
    /// between candidates while checking. A cancelled goal is a CANCELED result with no
    /// trajectory.
    // Over 120 lines: one goal's stages (sample, retarget and check each candidate, choose,
    // build the result) with cancellation between them, sharing the goal's timings and
    // progress reporter.
    pub fn process_with(
        &mut self,
        goal: &Goal,
        received: Instant,
        publish_failed: bool,
        control: &mut Control<'_>,
    ) -> Outcome {
        let started = Instant::now();
        let generator = self.source.name();
        let mut timings = msgs::Timings {
            queue_s: (started - received).as_secs_f64(),
            ..Default::default()
        };
        let mut choice = CandidateChoice::<(Candidate, RobotMotion, CheckReport)>::default();
        let mut tried = 0u32;
        let mut last_err = None;
        // All candidates in one batch (`MotionSource::generate_batch`), then checked in order
        // until one passes the gate.
        let t0 = Instant::now();
        let count = goal.num_candidates.max(1);
        // The text's coverage before sampling: with `coverage.reject` an uncovered goal ends
        // here, nothing sampled. Its embedding is the model's, cached for the sampling.
        let coverage = if control.is_cancelled() {
            None
        } else {
            self.source.prompt_coverage(&goal.text).unwrap_or_else(|e| {
                last_err = Some(format!("prompt coverage unknown: {e:#}"));
                None
            })
        };
        let coverage_s = t0.elapsed().as_secs_f64();
        if let Some(c) = coverage
            .as_ref()
            .filter(|c| self.coverage_reject && !c.covered)
        {
            let mut out = self.no_motion(
                goal,
                MotionResult::STATUS_FAILED,
                format!("not served (coverage.reject): {}", c.reason),
                &generator,
                0,
                timings,
            );
            set_coverage(&mut out.result, Some(c));
            return out;
        }
        // A goal cancelled while it was queued is not sampled at all.
        let candidates = if control.is_cancelled() {
            Vec::new()
        } else {
            self.source.generate_batch(goal, count, control)
        };
        timings.generate_s += t0.elapsed().as_secs_f64();
        let mut stages = self.source.last_stage_times().unwrap_or(StageTimes {
            sampling_s: timings.generate_s,
            ..Default::default()
        });
        stages.text_s += coverage_s;
        let total_steps = control.last().map_or(0, |p| p.total_steps);
        for (k, cand) in candidates.into_iter().enumerate() {
            let checking = Progress {
                stage: Stage::Checking,
                candidate: k as u32,
                num_candidates: count,
                step: total_steps,
                total_steps,
            };
            if control.is_cancelled() || control.report(checking).is_break() {
                break;
            }
            tried += 1;
            let cand = match cand {
                Ok(c) => c,
                Err(e) => {
                    last_err = Some(format!("generation failed: {e:#}"));
                    continue;
                }
            };
            let t1 = Instant::now();
            let robot = self.retargeter.retarget(&cand);
            timings.retarget_s += t1.elapsed().as_secs_f64();
            let robot = match robot {
                Ok(r) => r,
                Err(e) => {
                    last_err = Some(format!("retargeting failed: {e:#}"));
                    continue;
                }
            };
            let t2 = Instant::now();
            let report = self.checker.check(&cand, &robot);
            timings.check_s += t2.elapsed().as_secs_f64();
            let report = match report {
                Ok(r) => r,
                Err(e) => {
                    last_err = Some(format!("physics check failed: {e:#}"));
                    continue;
                }
            };
            let (reward, passed) = (report.reward, self.gate.passes(&report));
            if choice.offer((cand, robot, report), reward, passed) {
                break;
            }
        }
        timings.total_s = received.elapsed().as_secs_f64();
        (stages.retarget_s, stages.check_s) = (timings.retarget_s, timings.check_s);
        if control.is_cancelled() {
            let at = match control.last() {
                Some(p) if p.stage == Stage::Sampling => format!(
                    "while sampling candidate {} of {} at step {}/{}",
                    p.candidate, p.num_candidates, p.step, p.total_steps
                ),
                Some(p) => format!(
                    "while checking candidate {} of {}",
                    p.candidate, p.num_candidates
                ),
                None => "before sampling".to_string(),
            };
            let mut out = self.no_motion(
                goal,
                MotionResult::STATUS_CANCELED,
                format!("canceled {at}"),
                &generator,
                tried,
                timings,
            );
            set_coverage(&mut out.result, coverage.as_ref());
            return out;
        }
        let Some(((cand, motion, report), passed)) = choice.into_chosen() else {
            let mut out = self.no_motion(
                goal,
                MotionResult::STATUS_FAILED,
                last_err.unwrap_or_else(|| "no candidate".into()),
                &generator,
                tried,
                timings,
            );
            set_coverage(&mut out.result, coverage.as_ref());
            return out;
        };
        // After sampling, as `generate` does: does the chosen motion show the family the
        // prompt's nearest captions name (the kinematic classifier, `eval::kinematic`)?
        let coverage = coverage.map(|c| {
            match crate::eval::kinematic::classify_joints(cand.joints_m.view(), cand.skeleton) {
                Ok(class) => c.with_motions(&[class]),
                Err(_) => c,
            }
        });
        let t_msg = Instant::now();
        let robot = &motion.trajectory;
        let stamp = self.clock.now();
        let opts = &self.trajectory;
        let traj_stamp = opts.stamp(stamp);
        let trajectory = to_trajectory(robot, traj_stamp, &self.world_frame, opts.accelerations);
        let root_trajectory = to_root_trajectory(
            robot,
            traj_stamp,
            &opts.odom_frame,
            &opts.root_link,
            opts.accelerations,
        );
        let root_poses = robot
            .frames
            .iter()
            .map(|f| {
                let (t, q) = (f.root.position, f.root.orientation);
                Pose {
                    position: msgs::Point {
                        x: t[0],
                        y: t[1],
                        z: t[2],
                    },
                    orientation: msgs::Quaternion {
                        x: q[0],
                        y: q[1],
                        z: q[2],
                        w: q[3],
                    },
                }
            })
            .collect();
        let (status, message) = if passed {
            (
                MotionResult::STATUS_OK,
                format!(
                    "ok: {} frames at {} fps, {generator}",
                    robot.frames.len(),
                    robot.fps
                ),
            )
        } else {
            (
                MotionResult::STATUS_GATE_FAILED,
                format!(
                    "no candidate of {tried} passed the physics gate; best reward {:.3} attached",
                    report.reward
                ),
            )
        };
        timings.total_s = received.elapsed().as_secs_f64();
        stages.message_s = t_msg.elapsed().as_secs_f64();
        let mut result = MotionResult {
            header: Header {
                stamp,
                frame_id: self.world_frame.clone(),
            },
            goal_id: goal.goal_id.clone(),
            text: goal.text.clone(),
            status,
            status_message: message,
            generator,
            candidates_tried: tried,
            trajectory,
            root_poses,
            physics: super::msgs::PhysicsReport::from_check(&report, passed, self.checker.name()),
            timings,
            ..Default::default()
        };
        set_coverage(&mut result, coverage.as_ref());
        Outcome {
            result,
            stages,
            root_trajectory,
            publish_trajectory: passed || publish_failed,
        }
    }
}

/// Per-point derivatives of `values` at `times` (strictly increasing): central differences,
/// one-sided at the ends, zero for a single point. Serves the published trajectories and the
/// blended ones (`super::blend`).
pub(crate) fn differences(values: &[Vec<f64>], times: &[f64]) -> Vec<Vec<f64>> {
    let n = values.len();
    (0..n)
        .map(|i| {
            let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
            if a == b {
                return vec![0.0; values[i].len()];
            }
            let span = times[b] - times[a];
            values[b]
                .iter()
                .zip(&values[a])
                .map(|(vb, va)| (vb - va) / span)
                .collect()
        })
        .collect()
}

/// Times of `n` frames at `fps`, seconds.
fn frame_times(n: usize, fps: f64) -> Vec<f64> {
    (0..n).map(|i| i as f64 / fps).collect()
}

/// Joint positions to a `JointTrajectory`: one point per frame at `i / robot.fps` (the output
/// rate), velocities by central differences (one-sided at the ends), and with `accelerations`
/// the central differences of those velocities (else no accelerations).
pub fn to_trajectory(
    robot: &Trajectory,
    stamp: Time,
    frame: &str,
    accelerations: bool,
) -> JointTrajectory {
    let dt = 1.0 / robot.fps;
    let positions: Vec<Vec<f64>> = robot.frames.iter().map(|f| f.positions.clone()).collect();
    let times = frame_times(positions.len(), robot.fps);
    let velocities = differences(&positions, &times);
    let mut accel = if accelerations {
        differences(&velocities, &times)
    } else {
        vec![]
    };
    accel.resize(positions.len(), vec![]);
    let points = positions
        .into_iter()
        .zip(velocities)
        .zip(accel)
        .enumerate()
        .map(
            |(i, ((positions, velocities), accelerations))| JointTrajectoryPoint {
                positions,
                velocities,
                accelerations,
                effort: vec![],
                time_from_start: Duration::from_secs_f64(i as f64 * dt),
            },
        )
        .collect();
    JointTrajectory {
        header: Header {
            stamp,
            frame_id: frame.to_string(),
        },
        joint_names: robot.joint_names.clone(),
        points,
    }
}

/// The root (floating-base) poses as a `MultiDOFJointTrajectory` of one joint, `root_link`, in
/// `frame`: per frame (at the joint trajectory's times) the root's transform, its twist by
/// central differences (linear: of the position; angular: the rotation vector of
/// `q(i+1) * q(i-1)^-1`, both in `frame`) and, with `accelerations`, the differences of the
/// twists.
pub fn to_root_trajectory(
    robot: &Trajectory,
    stamp: Time,
    frame: &str,
    root_link: &str,
    accelerations: bool,
) -> MultiDofJointTrajectory {
    use nalgebra::{Quaternion, UnitQuaternion};
    let n = robot.frames.len();
    let dt = 1.0 / robot.fps;
    let rot = |i: usize| {
        let [x, y, z, w] = robot.frames[i].root.orientation;
        UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z))
    };
    let twists: Vec<Vec<f64>> = (0..n)
        .map(|i| {
            let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
            if a == b {
                return vec![0.0; 6];
            }
            let span = (b - a) as f64 * dt;
            let (pa, pb) = (robot.frames[a].root.position, robot.frames[b].root.position);
            let w = (rot(b) * rot(a).inverse()).scaled_axis() / span;
            vec![
                (pb[0] - pa[0]) / span,
                (pb[1] - pa[1]) / span,
                (pb[2] - pa[2]) / span,
                w.x,
                w.y,
                w.z,
            ]
        })
        .collect();
    let twist = |v: &[f64]| Twist {
        linear: Vector3 {
            x: v[0],
            y: v[1],
            z: v[2],
        },
        angular: Vector3 {
            x: v[3],
            y: v[4],
            z: v[5],
        },
    };
    let accel = if accelerations {
        differences(&twists, &frame_times(n, robot.fps))
    } else {
        vec![]
    };
    let points = robot
        .frames
        .iter()
        .enumerate()
        .map(|(i, f)| {
            let (t, q) = (f.root.position, f.root.orientation);
            MultiDofJointTrajectoryPoint {
                transforms: vec![Transform {
                    translation: Vector3 {
                        x: t[0],
                        y: t[1],
                        z: t[2],
                    },
                    rotation: msgs::Quaternion {
                        x: q[0],
                        y: q[1],
                        z: q[2],
                        w: q[3],
                    },
                }],
                velocities: vec![twist(&twists[i])],
                accelerations: accel.get(i).map(|a| vec![twist(a)]).unwrap_or_default(),
                time_from_start: Duration::from_secs_f64(i as f64 * dt),
            }
        })
        .collect();
    MultiDofJointTrajectory {
        header: Header {
            stamp,
            frame_id: frame.to_string(),
        },
        joint_names: vec![root_link.to_string()],
        points,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::*;
    use crate::robot::Target;

    fn params() -> NodeParams {
        NodeParams::default()
    }

    fn raw(text: &str, d: f32) -> MotionGoal {
        MotionGoal {
            text: text.into(),
            duration_s: d,
            seed: 3,
            ..Default::default()
        }
    }

    #[test]
    fn rejects_bad_goals_with_reasons() {
        let p = params();
        let v = |g: MotionGoal| validate_goal(&g, &p, "goal-1", 0);
        assert!(v(raw("", 4.0)).unwrap_err().contains("empty"));
        assert!(v(raw(" \t ", 4.0)).unwrap_err().contains("empty"));
        assert!(v(raw(&"a".repeat(1001), 4.0))
            .unwrap_err()
            .contains("1001 characters"));
        assert!(
            v(raw(&"é".repeat(1000), 4.0)).is_ok(),
            "1000 characters (not bytes) are fine"
        );
        assert!(v(raw("walk\u{7}", 4.0)).unwrap_err().contains("U+0007"));
        assert!(v(raw("walk\nforward", 4.0))
            .unwrap_err()
            .contains("control"));
        for d in [0.0, -1.0, 9.81, f32::NAN, f32::INFINITY] {
            assert!(v(raw("walk", d)).unwrap_err().contains("duration_s"), "{d}");
        }
        assert!(v(raw("walk", 9.8)).is_ok());
        let mut g = raw("walk", 2.0);
        g.guidance = f32::NAN;
        assert!(v(g).unwrap_err().contains("guidance"));
        let ok = v(raw("  a person walks  ", 2.0)).unwrap();
        assert_eq!(
            (ok.goal_id.as_str(), ok.text.as_str(), ok.num_candidates),
            ("goal-1", "a person walks", params().num_candidates as u32)
        );
    }

    fn service(num_ok: bool) -> MotionService {
        let h = std::sync::Arc::new(
            crate::robot::Humanoid::load(
                std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(crate::robot::URDF_PATH),
            )
            .unwrap(),
        );
        let lim = if num_ok { 1.0 } else { -1.0 };
        MotionService {
            source: Box::new(StandInGenerator::default()),
            retargeter: Box::new(TargetRetargeter::new(
                Target::Humanoid((*h).clone()),
                None,
                "the t2m humanoid",
            )),
            checker: Box::new(RapierChecker::new(h)),
            gate: Gate {
                max_skate_ratio: lim,
                max_float_m: 1.0,
                max_penetrate_m: 1.0,
                max_clip_m: 1.0,
                max_rapier_penetration_m: 1.0,
                dynamics: false,
            },
            world_frame: "world".into(),
            trajectory: TrajectoryOptions::default(),
            clock: Default::default(),
            coverage_reject: false,
        }
    }

    #[test]
    fn process_builds_a_20fps_trajectory() {
        let goal = validate_goal(&raw("walk", 4.0), &params(), "g", 0).unwrap();
        let out = service(true).process(&goal, Instant::now(), false);
        let r = &out.result;
        assert_eq!(r.status, MotionResult::STATUS_OK, "{}", r.status_message);
        assert!(out.publish_trajectory);
        assert_eq!(r.candidates_tried, 1);
        assert_eq!(r.trajectory.points.len(), 80);
        assert_eq!(r.root_poses.len(), 80);
        let h = crate::robot::Humanoid::t2m();
        assert_eq!(r.trajectory.joint_names, h.joint_names);
        assert!(r.physics.rapier_checked && r.physics.checker.contains("rapier"));
        let t: Vec<f64> = r
            .trajectory
            .points
            .iter()
            .map(|p| p.time_from_start.as_secs_f64())
            .collect();
        assert!((t[1] - 0.05).abs() < 1e-9 && (t[79] - 3.95).abs() < 1e-9);
        assert!(r.generator.contains("stand-in"));
        // Velocity is the derivative of position.
        let p = &r.trajectory.points;
        let fd = (p[11].positions[0] - p[9].positions[0]) / 0.1;
        assert!((p[10].velocities[0] - fd).abs() < 1e-9);
    }

    #[test]
    fn gate_failure_regenerates_and_attaches_the_best() {
        let goal = validate_goal(&raw("walk", 2.0), &params(), "g", 0).unwrap();
        let out = service(false).process(&goal, Instant::now(), false);
        assert_eq!(out.result.status, MotionResult::STATUS_GATE_FAILED);
        assert_eq!(
            out.result.candidates_tried,
            params().num_candidates as u32,
            "every candidate tried"
        );
        assert!(!out.publish_trajectory);
        assert_eq!(out.result.trajectory.points.len(), 40);
        assert!(!out.result.physics.passed);
    }

    /// Replays the given reports, one per candidate checked.
    struct ScriptedChecker(std::collections::VecDeque<CheckReport>);

    impl MotionChecker for ScriptedChecker {
        fn name(&self) -> String {
            "scripted".into()
        }
        fn check(&mut self, _: &Candidate, _: &RobotMotion) -> anyhow::Result<CheckReport> {
            anyhow::Context::context(self.0.pop_front(), "no report left")
        }
    }

    #[test]
    fn a_passing_candidate_beats_an_earlier_failing_one_with_a_higher_reward() {
        let report = |skate_ratio: f32, reward: f32| CheckReport {
            frames: 40,
            skate_ratio,
            reward,
            ..Default::default()
        };
        let mut svc = service(true);
        // The gate allows skate 1.0: the first fails with the higher reward, the second passes.
        svc.checker = Box::new(ScriptedChecker(
            [report(2.0, 0.9), report(0.5, 0.4), report(0.0, 1.0)].into(),
        ));
        let goal = validate_goal(&raw("walk", 2.0), &params(), "g", 0).unwrap();
        let out = svc.process(&goal, Instant::now(), false);
        let r = &out.result;
        assert_eq!(r.status, MotionResult::STATUS_OK, "{}", r.status_message);
        assert_eq!(r.candidates_tried, 2, "stops at the first that passes");
        assert!(out.publish_trajectory && r.physics.passed);
        assert_eq!(r.physics.reward, 0.4);
    }

    #[test]
    fn trajectories_are_stamped_zero_by_default_and_the_result_now() {
        let goal = validate_goal(&raw("walk", 1.0), &params(), "g", 0).unwrap();
        let before = Time::now();
        let out = service(true).process(&goal, Instant::now(), false);
        let r = &out.result;
        assert!(
            r.trajectory.header.stamp.is_zero(),
            "{:?}",
            r.trajectory.header
        );
        assert!(out.root_trajectory.header.stamp.is_zero());
        assert!(
            r.header.stamp.sec >= before.sec,
            "the result keeps the time it was made"
        );
        // No accelerations unless asked for; velocities always.
        assert!(r
            .trajectory
            .points
            .iter()
            .all(|p| p.accelerations.is_empty() && p.velocities.len() == p.positions.len()));
        assert!(out
            .root_trajectory
            .points
            .iter()
            .all(|p| p.accelerations.is_empty() && p.velocities.len() == 1));
    }

    #[test]
    fn a_lead_stamps_now_plus_the_lead() {
        let opts = TrajectoryOptions {
            lead_s: 0.25,
            ..Default::default()
        };
        let now = Time {
            sec: 100,
            nanosec: 900_000_000,
        };
        assert_eq!(
            opts.stamp(now),
            Time {
                sec: 101,
                nanosec: 150_000_000
            }
        );
        assert!(TrajectoryOptions::default().stamp(now).is_zero());
        let goal = validate_goal(&raw("walk", 1.0), &params(), "g", 0).unwrap();
        let mut svc = service(true);
        svc.trajectory = opts;
        let before = Time::now().plus_secs_f64(0.25);
        let out = svc.process(&goal, Instant::now(), false);
        let after = Time::now().plus_secs_f64(0.25);
        let s = |t: Time| t.sec as f64 + t.nanosec as f64 * 1e-9;
        let st = s(out.result.trajectory.header.stamp);
        assert!(s(before) <= st && st <= s(after), "{st} not in lead window");
        assert_eq!(
            out.root_trajectory.header.stamp,
            out.result.trajectory.header.stamp
        );
        assert!(
            s(out.result.header.stamp) < st,
            "the result itself is stamped now"
        );
    }

    #[test]
    fn accelerations_are_central_differences_of_the_velocities() {
        let goal = validate_goal(&raw("walk", 2.0), &params(), "g", 0).unwrap();
        let mut svc = service(true);
        svc.trajectory.accelerations = true;
        let out = svc.process(&goal, Instant::now(), false);
        let p = &out.result.trajectory.points;
        assert_eq!(p.len(), 40);
        assert!(p.iter().all(|p| p.accelerations.len() == p.positions.len()));
        for j in [0, 5, p[0].positions.len() - 1] {
            let fd = (p[11].velocities[j] - p[9].velocities[j]) / 0.1;
            assert!((p[10].accelerations[j] - fd).abs() < 1e-9);
            let end = (p[39].velocities[j] - p[38].velocities[j]) / 0.05;
            assert!(
                (p[39].accelerations[j] - end).abs() < 1e-9,
                "one-sided at the end"
            );
        }
        let root = &out.root_trajectory.points;
        let fd = (root[11].velocities[0].linear.x - root[9].velocities[0].linear.x) / 0.1;
        assert!((root[10].accelerations[0].linear.x - fd).abs() < 1e-9);
    }

    #[test]
    fn the_root_trajectory_follows_the_root_poses() {
        let goal = validate_goal(&raw("walk", 4.0), &params(), "g", 0).unwrap();
        let mut svc = service(true);
        svc.trajectory.root_link = "pelvis".into();
        let out = svc.process(&goal, Instant::now(), false);
        let (r, root) = (&out.result, &out.root_trajectory);
        assert_eq!(root.header.frame_id, "odom");
        assert_eq!(root.joint_names, ["pelvis"]);
        assert_eq!(root.points.len(), r.trajectory.points.len());
        for ((p, jp), pose) in root
            .points
            .iter()
            .zip(&r.trajectory.points)
            .zip(&r.root_poses)
        {
            assert_eq!(p.time_from_start, jp.time_from_start);
            assert_eq!(p.transforms.len(), 1);
            let t = &p.transforms[0];
            assert_eq!(
                (t.translation.x, t.translation.y, t.translation.z),
                (pose.position.x, pose.position.y, pose.position.z)
            );
            assert_eq!(t.rotation, pose.orientation);
        }
        // Linear velocity is the derivative of the position; a walk moves.
        let pt = &root.points;
        let fd = (pt[11].transforms[0].translation.x - pt[9].transforms[0].translation.x) / 0.1;
        assert!((pt[10].velocities[0].linear.x - fd).abs() < 1e-9);
        let speed = pt[40].velocities[0].linear;
        assert!(speed.x.hypot(speed.z).max(speed.y.abs()) > 0.1, "{speed:?}");
        assert!(pt
            .iter()
            .flat_map(|p| [
                p.velocities[0].angular.x,
                p.velocities[0].angular.y,
                p.velocities[0].angular.z
            ])
            .all(f64::is_finite));
    }

    #[test]
    fn angular_velocity_of_a_steady_yaw() {
        use crate::robot::{RootPose, TrajFrame, Trajectory};
        // Yaw about z at 1 rad/s, 20 fps.
        let frames = (0..10)
            .map(|i| {
                let a = i as f64 * 0.05;
                TrajFrame {
                    t_s: a,
                    root: RootPose {
                        position: [a, 0.0, 0.0],
                        orientation: [0.0, 0.0, (a / 2.0).sin(), (a / 2.0).cos()],
                    },
                    positions: vec![],
                    links: vec![],
                }
            })
            .collect();
        let robot = Trajectory {
            joint_names: vec![],
            link_names: vec![],
            fps: 20.0,
            frames,
            fk_error: Default::default(),
            limits: None,
        };
        let root = to_root_trajectory(&robot, Time::default(), "odom", "base_link", false);
        for p in &root.points {
            let v = p.velocities[0];
            assert!(
                (v.angular.z - 1.0).abs() < 1e-9 && v.angular.x.abs() < 1e-12,
                "{v:?}"
            );
            assert!((v.linear.x - 1.0).abs() < 1e-9);
        }
    }

    /// The stand-in walk with a three-caption index: "walk" prompts embed on the walk caption,
    /// "jump" prompts on the jump caption, anything else orthogonal to every caption.
    struct IndexedStandIn {
        walk: StandInGenerator,
        index: crate::eval::coverage::CaptionIndex,
        batches: std::sync::Arc<std::sync::atomic::AtomicUsize>,
    }

    impl IndexedStandIn {
        fn new() -> (Self, std::sync::Arc<std::sync::atomic::AtomicUsize>) {
            let e = ndarray::array![[1.0f32, 0.0, 0.0], [0.0, 1.0, 0.0]];
            let kin = std::collections::BTreeMap::from([
                ("walk".to_string(), vec!["walk".to_string()]),
                ("jump_in_place".to_string(), vec!["jump".to_string()]),
            ]);
            let index = crate::eval::coverage::CaptionIndex::build(
                "minilm",
                "test",
                vec![
                    ("a person walks forward".into(), "walk".into()),
                    ("a person jumps in place".into(), "jump_in_place".into()),
                ],
                e.view(),
                kin,
            )
            .unwrap();
            let batches = std::sync::Arc::default();
            let s = IndexedStandIn {
                walk: StandInGenerator::default(),
                index,
                batches: std::sync::Arc::clone(&batches),
            };
            (s, batches)
        }
    }

    impl MotionSource for IndexedStandIn {
        fn name(&self) -> String {
            self.walk.name()
        }
        fn device(&self) -> String {
            self.walk.device()
        }
        fn prompt_coverage(&mut self, text: &str) -> anyhow::Result<Option<Coverage>> {
            let q = if text.contains("walk") {
                [1.0, 0.0, 0.0]
            } else if text.contains("jump") {
                [0.0, 1.0, 0.0]
            } else {
                [0.0, 0.0, 1.0]
            };
            self.index.text_coverage(&q).map(Some)
        }
        fn generate(&mut self, goal: &Goal, attempt: u32) -> anyhow::Result<Candidate> {
            self.walk.generate(goal, attempt)
        }
        fn generate_batch(
            &mut self,
            goal: &Goal,
            count: u32,
            control: &mut Control<'_>,
        ) -> Vec<anyhow::Result<Candidate>> {
            self.batches
                .fetch_add(1, std::sync::atomic::Ordering::SeqCst);
            self.walk.generate_batch(goal, count, control)
        }
    }

    fn indexed_service(
        reject: bool,
    ) -> (
        MotionService,
        std::sync::Arc<std::sync::atomic::AtomicUsize>,
    ) {
        let (source, batches) = IndexedStandIn::new();
        let mut s = service(true);
        s.source = Box::new(source);
        s.coverage_reject = reject;
        (s, batches)
    }

    #[test]
    fn an_uncovered_goal_is_served_with_the_reason_by_default() {
        let (mut s, batches) = indexed_service(false);
        let goal =
            validate_goal(&raw("a person does a cartwheel", 2.0), &params(), "g", 0).unwrap();
        let r = s.process(&goal, Instant::now(), false).result;
        assert_eq!(r.status, MotionResult::STATUS_OK, "{}", r.status_message);
        assert_eq!(r.trajectory.points.len(), 40);
        assert_eq!(batches.load(std::sync::atomic::Ordering::SeqCst), 1);
        assert!(r.coverage_known && !r.covered, "{r:?}");
        assert!(r.coverage_nearest_cosine.abs() < 0.01);
        assert!(
            r.coverage_reason.starts_with("out of reach"),
            "{}",
            r.coverage_reason
        );
    }

    #[test]
    fn coverage_reject_fails_an_uncovered_goal_unsampled_and_serves_a_covered_one() {
        let (mut s, batches) = indexed_service(true);
        let goal =
            validate_goal(&raw("a person does a cartwheel", 2.0), &params(), "g", 0).unwrap();
        let r = s.process(&goal, Instant::now(), false).result;
        assert_eq!(r.status, MotionResult::STATUS_FAILED);
        assert_eq!((r.candidates_tried, r.trajectory.points.len()), (0, 0));
        assert_eq!(
            batches.load(std::sync::atomic::Ordering::SeqCst),
            0,
            "nothing sampled"
        );
        assert!(
            r.status_message.contains("coverage.reject"),
            "{}",
            r.status_message
        );
        assert!(r.status_message.contains(&r.coverage_reason) && !r.covered);
        // The same service serves an in-family goal next; the stand-in walk shows a walk.
        let goal = validate_goal(&raw("a person walks forward", 2.0), &params(), "g2", 0).unwrap();
        let r = s.process(&goal, Instant::now(), false).result;
        assert_eq!(r.status, MotionResult::STATUS_OK, "{}", r.status_message);
        assert!(r.coverage_known && r.covered, "{}", r.coverage_reason);
        assert!((r.coverage_nearest_cosine - 1.0).abs() < 0.01);
        assert!(r.coverage_reason.is_empty());
    }

    #[test]
    fn a_near_prompt_whose_motion_shows_another_family_is_flagged_after_sampling() {
        // Reads as a jump (cosine 1), passes the text check, so it is sampled even with
        // `coverage.reject`; the stand-in's walk is not a jump.
        let (mut s, batches) = indexed_service(true);
        let goal = validate_goal(&raw("a person jumps in place", 2.0), &params(), "g", 0).unwrap();
        let r = s.process(&goal, Instant::now(), false).result;
        assert_eq!(batches.load(std::sync::atomic::Ordering::SeqCst), 1);
        assert_eq!(r.status, MotionResult::STATUS_OK, "{}", r.status_message);
        assert!(r.coverage_known && !r.covered);
        assert!(
            r.coverage_reason.starts_with("not shown"),
            "{}",
            r.coverage_reason
        );
    }

    #[test]
    fn a_source_without_an_index_leaves_coverage_unknown() {
        let goal =
            validate_goal(&raw("a person does a cartwheel", 2.0), &params(), "g", 0).unwrap();
        let mut s = service(true);
        s.coverage_reject = true;
        let r = s.process(&goal, Instant::now(), false).result;
        assert_eq!(
            r.status,
            MotionResult::STATUS_OK,
            "nothing flagged: {}",
            r.status_message
        );
        assert!(!r.coverage_known && !r.covered && r.coverage_reason.is_empty());
    }
}
