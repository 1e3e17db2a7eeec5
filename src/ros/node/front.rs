//! The executor's side of `motion_node` between DDS events: admitting goals from the topics and
//! the action, ending a goal cancelled while it waits, publishing what the worker finished, the
//! diagnostics and the playback, and the shutdown. `serve`'s select loop hands each event to one
//! method of [`Front`]; none of them blocks.
use super::super::action::{self, Endpoint, Ticket};
use super::super::clock::Clock;
use super::super::msgs::{
    DiagnosticArray, GenerateMotionFeedback, GenerateMotionGoal, GenerateMotionResult, JointState,
    JointTrajectory, MotionGoal, MotionResult, MultiDofJointTrajectory, TfMessage,
};
use super::super::params::NodeParams;
use super::super::service::{empty_result, validate_goal};
use super::diagnostics::{self, diagnostic_array, Pipeline, QueueState, Stats};
use super::playback::Playback;
use super::worker::{Done, Job, JobQueue};
use super::{blend_outcome, Logger};
use ros2_client::action::{GoalId, GoalStatusEnum, SendGoalRequest};
use ros2_client::service::RmwRequestId;
use ros2_client::Publisher;
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

/// Longest echo of a goal's text in logs and results, characters.
const TEXT_ECHO_CHARS: usize = 1000;

/// An accepted action goal still in the job queue: what its CANCELED result names if it is
/// cancelled there.
struct QueuedActionGoal {
    goal_id: String,
    text: String,
    received: Instant,
}

/// The publishers the executor writes to.
pub(super) struct Outputs {
    /// `/motion_trajectory`.
    pub traj: Publisher<JointTrajectory>,
    /// `/motion_root_trajectory`.
    pub root_traj: Publisher<MultiDofJointTrajectory>,
    /// `/motion_result`.
    pub result: Publisher<MotionResult>,
    /// `/diagnostics`.
    pub diag: Publisher<DiagnosticArray>,
    /// `/joint_states` and `/tf` when `playback` is on.
    pub playback: Option<(Publisher<JointState>, Publisher<TfMessage>)>,
}

/// What the select loop reads and changes between events.
pub(super) struct Front<'a> {
    params: &'a NodeParams,
    logger: &'a Logger,
    clock: Clock,
    /// The generator's name, for results made here (REJECTED, BUSY, CANCELED in the queue).
    generator: String,
    out: Outputs,
    queue: Arc<JobQueue>,
    /// Set from the shutdown on (the worker reads it too): goals are no longer accepted.
    shutting_down: Arc<AtomicBool>,
    /// The counters of `/diagnostics`.
    pub stats: Stats,
    /// Goals seen, for the ids of goals that name none (`goal-N`).
    counter: u64,
    /// Accepted action goals the worker has not taken yet (a cancel ends them at once).
    in_queue: BTreeMap<GoalId, QueuedActionGoal>,
    /// The robot's last joint state (`blend_s` > 0), and whether "no state yet" was logged.
    last_state: Option<JointState>,
    warned_no_state: bool,
    playback: Playback,
}

impl<'a> Front<'a> {
    /// The executor's state for a node with these parameters, sending accepted goals to `queue`.
    #[allow(clippy::too_many_arguments)] // the node's parts, each named once at start-up
    pub fn new(
        params: &'a NodeParams,
        logger: &'a Logger,
        clock: Clock,
        generator: String,
        out: Outputs,
        queue: Arc<JobQueue>,
        shutting_down: Arc<AtomicBool>,
        joint_names: Vec<String>,
    ) -> Self {
        Front {
            params,
            logger,
            clock,
            generator,
            out,
            queue,
            shutting_down,
            stats: Stats::default(),
            counter: 0,
            in_queue: BTreeMap::new(),
            last_state: None,
            warned_no_state: false,
            playback: Playback::idle(joint_names),
        }
    }

    /// Whether goals are still accepted (not shutting down).
    pub fn accepting(&self) -> bool {
        !self.shutting_down.load(Ordering::SeqCst)
    }

    /// Whether `/joint_states` and `/tf` are replayed.
    pub fn plays_back(&self) -> bool {
        self.out.playback.is_some()
    }

    /// The robot's latest joint state (`topics.joint_states_in`).
    pub fn set_joint_state(&mut self, js: JointState) {
        self.last_state = Some(js);
    }

    /// Publishes a result the executor made itself (REJECTED, BUSY, FAILED), counted and logged.
    fn answer(&mut self, r: MotionResult) {
        self.stats.count_answer(r.status);
        self.logger.log(
            "WARN",
            format!(
                "goal {} {}: {}",
                r.goal_id,
                MotionResult::status_name(r.status),
                r.status_message
            ),
        );
        self.publish_result(r);
    }

    fn publish_result(&self, r: MotionResult) {
        if let Err(e) = self.out.result.publish(r) {
            self.logger
                .log("ERROR", format!("cannot publish a result: {e:?}"));
        }
    }

    /// Validates a goal (topic or action) and queues it: the goal's id, and `Err` with the
    /// status and reason of the answer when it was not queued (REJECTED, BUSY, FAILED).
    fn admit(
        &mut self,
        raw: &MotionGoal,
        action: Option<Ticket>,
    ) -> (String, Result<(), (u8, String)>) {
        self.counter += 1;
        let n = self.counter;
        let fallback_id = format!("goal-{n}");
        let id = if raw.goal_id.is_empty() {
            fallback_id.clone()
        } else {
            raw.goal_id.clone()
        };
        let goal = match validate_goal(raw, self.params, &fallback_id, n) {
            Ok(g) => g,
            Err(reason) => return (id, Err((MotionResult::STATUS_REJECTED, reason))),
        };
        if !self.accepting() {
            let down = (
                MotionResult::STATUS_FAILED,
                "node shutting down".to_string(),
            );
            return (id, Err(down));
        }
        let job = Job {
            goal,
            received: Instant::now(),
            action,
        };
        (id, self.queue.push(job))
    }

    /// A result with no trajectory for goal `id` (`text` echoed), stamped now.
    fn empty(&self, id: &str, text: &str, status: u8, msg: String) -> MotionResult {
        empty_result(
            self.clock.now(),
            id,
            text,
            status,
            msg,
            &self.generator,
            &self.params.world_frame,
        )
    }

    /// One incoming topic goal: REJECTED/BUSY at once, else queued.
    pub fn on_goal(&mut self, raw: MotionGoal) {
        self.stats.received += 1;
        let text_echo: String = raw.text.chars().take(TEXT_ECHO_CHARS).collect();
        match self.admit(&raw, None) {
            (id, Ok(())) => self
                .logger
                .log("INFO", format!("goal {id} queued: {text_echo:?}")),
            (id, Err((status, msg))) => {
                let r = self.empty(&id, &text_echo, status, msg);
                self.answer(r)
            }
        }
    }

    /// One action goal request: accepted when queued, else rejected (the reason logged).
    pub fn on_action_goal(
        &mut self,
        endpoint: &mut Endpoint,
        req: RmwRequestId,
        sg: SendGoalRequest<GenerateMotionGoal>,
    ) {
        self.stats.received += 1;
        let id = sg.goal_id;
        let logger = self.logger;
        let mut alog = |m: String| logger.log("WARN", m);
        if endpoint.goals.contains(&id) {
            alog(format!(
                "action goal {} rejected: its goal id is already in use",
                action::goal_id_string(&id)
            ));
            self.stats.count_answer(MotionResult::STATUS_REJECTED);
            endpoint.reject(req, self.clock.now(), &mut alog);
            return;
        }
        let ticket = Ticket {
            id,
            cancel: Arc::default(),
        };
        let raw = sg.goal.to_motion_goal(action::goal_id_string(&id));
        let text_echo: String = raw.text.chars().take(TEXT_ECHO_CHARS).collect();
        match self.admit(&raw, Some(ticket.clone())) {
            (gid, Ok(())) => {
                let queued_goal = QueuedActionGoal {
                    goal_id: gid.clone(),
                    text: text_echo.clone(),
                    received: Instant::now(),
                };
                self.in_queue.insert(id, queued_goal);
                endpoint.accept(req, id, ticket.cancel, self.clock.now(), &mut alog);
                endpoint.feedback(
                    &id,
                    GenerateMotionFeedback {
                        stage: "queued".into(),
                        ..Default::default()
                    },
                );
                logger.log("INFO", format!("action goal {gid} accepted: {text_echo:?}"));
            }
            (gid, Err((status, msg))) => {
                self.stats.count_answer(status);
                endpoint.reject(req, self.clock.now(), &mut alog);
                alog(format!(
                    "action goal {gid} rejected ({}): {msg}",
                    MotionResult::status_name(status)
                ));
            }
        }
    }

    /// Action goals now canceling. One still queued has had nothing sampled, so it ends now
    /// rather than when the goals ahead of it are done, and leaves the queue (its slot is free
    /// for the next goal at once); one the worker runs ends at its next step.
    pub fn on_cancel(&mut self, endpoint: &mut Endpoint, ids: Vec<GoalId>) {
        for id in ids {
            let gid = action::goal_id_string(&id);
            self.logger
                .log("INFO", format!("action goal {gid} canceling"));
            let claimed = endpoint.goals.token(&id).is_some_and(|t| t.end_in_queue());
            let Some(q) = self.in_queue.remove(&id).filter(|_| claimed) else {
                continue;
            };
            self.queue.remove(&id);
            let r = self.empty(
                &q.goal_id,
                &q.text,
                MotionResult::STATUS_CANCELED,
                "canceled before sampling, in the queue".into(),
            );
            self.stats
                .count_outcome(r.status, q.received.elapsed().as_secs_f64());
            self.logger.log(
                "INFO",
                format!(
                    "goal {} CANCELED in {:.3} s (0 points, 0 candidates): {}",
                    r.goal_id, self.stats.last_latency_s, r.status_message
                ),
            );
            let result = GenerateMotionResult {
                trajectory: JointTrajectory::default(),
                result: r.clone(),
            };
            let logger = self.logger;
            endpoint.finish(&id, GoalStatusEnum::Canceled, result, &mut |m| {
                logger.log("WARN", m)
            });
            self.publish_result(r);
        }
    }

    /// The worker took an action goal off the queue.
    pub fn on_started(&mut self, endpoint: &mut Endpoint, id: &GoalId) {
        self.in_queue.remove(id);
        let logger = self.logger;
        endpoint.executing(id, &mut |m| logger.log("WARN", m))
    }

    /// A goal the worker finished: blended into the robot's state (`blend_s`), counted,
    /// published (trajectories when they are to be, the result always), the action goal ended.
    pub fn on_done(&mut self, endpoint: &mut Endpoint, done: Done) {
        let Done {
            mut outcome,
            received,
            action: ticket,
            cancel_latency,
        } = done;
        let params = self.params;
        if params.blend_s > 0.0 && outcome.publish_trajectory {
            let note = blend_outcome(&mut outcome, self.last_state.as_ref(), params);
            if self.last_state.is_none() && !self.warned_no_state {
                self.warned_no_state = true;
                self.logger.log("WARN", &note);
            }
        }
        if let Some(latency) = cancel_latency {
            let m = &mut outcome.result.status_message;
            *m = format!(
                "{m}; worker free {:.1} ms after the cancel request",
                latency.as_secs_f64() * 1e3
            );
        }
        let r = outcome.result;
        self.stats
            .count_outcome(r.status, received.elapsed().as_secs_f64());
        self.stats.last_stages = outcome.stages;
        self.stats.last_coverage = diagnostics::coverage_summary(&r);
        if r.coverage_known && !r.covered && r.status != MotionResult::STATUS_FAILED {
            // Served anyway (`coverage.reject` false): the reason goes to the log.
            self.logger.log(
                "WARN",
                format!("goal {} served uncovered: {}", r.goal_id, r.coverage_reason),
            );
        }
        if outcome.publish_trajectory {
            if let Err(e) = self.out.traj.publish(r.trajectory.clone()) {
                self.logger
                    .log("ERROR", format!("cannot publish a trajectory: {e:?}"));
            }
            if let Err(e) = self.out.root_traj.publish(outcome.root_trajectory) {
                self.logger
                    .log("ERROR", format!("cannot publish a root trajectory: {e:?}"));
            }
            if self.out.playback.is_some() {
                self.playback = Playback::of_result(&r);
            }
        }
        self.logger.log(
            "INFO",
            format!(
                "goal {} {} in {:.3} s ({} points, {} candidates): {}; stages ms: {}",
                r.goal_id,
                MotionResult::status_name(r.status),
                self.stats.last_latency_s,
                r.trajectory.points.len(),
                r.candidates_tried,
                r.status_message,
                self.stats.last_stages.summary_ms()
            ),
        );
        if let Some(t) = ticket {
            let canceled = r.status == MotionResult::STATUS_CANCELED;
            let status = action::end_status(outcome.publish_trajectory, canceled);
            let result = GenerateMotionResult {
                trajectory: if outcome.publish_trajectory {
                    r.trajectory.clone()
                } else {
                    JointTrajectory::default()
                },
                result: r.clone(),
            };
            let logger = self.logger;
            endpoint.finish(&t.id, status, result, &mut |m| logger.log("WARN", m));
        }
        self.publish_result(r);
    }

    /// Publishes `/diagnostics` for `pipeline`, the queue and whether the worker is busy.
    pub fn publish_diagnostics(&self, pipeline: &Pipeline, in_progress: &AtomicBool) {
        let queue = QueueState {
            depth: self.queue.len(),
            size: self.params.queue_size,
            in_progress: in_progress.load(Ordering::SeqCst),
        };
        let msg = diagnostic_array(pipeline, queue, &self.stats, self.clock.now());
        let _ = self.out.diag.publish(msg);
    }

    /// Publishes the playback's current frame on `/joint_states` and `/tf` (`root_link` is the
    /// robot's root).
    pub fn play_frame(&self, root_link: &str) {
        let Some((pub_js, pub_tf)) = &self.out.playback else {
            return;
        };
        let i = self
            .playback
            .frame_at(self.playback.started.elapsed().as_secs_f64());
        let stamp = self.clock.now();
        let _ = pub_js.publish(self.playback.joint_state(i, stamp));
        let tf = self
            .playback
            .tf(i, stamp, &self.params.world_frame, root_link);
        let _ = pub_tf.publish(tf);
    }

    /// Stops accepting goals: the one in progress finishes, queued ones fail, then the worker
    /// ends and the loop with it.
    pub fn begin_shutdown(&mut self) {
        if !self.shutting_down.swap(true, Ordering::SeqCst) {
            self.queue.close();
        }
    }
}
