//! The action `/generate_motion` (`reindiffuse_msgs/action/GenerateMotion`,
//! `msg/action/GenerateMotion.action`): goals validated and queued by the topic goals' rules,
//! feedback per denoising step, cancel between steps, one result per accepted goal.
//!
//! - [`Goals`]: the action's goal table and its ROS 2 semantics (`action_msgs` statuses, the
//!   cancel policy of `CancelGoal.srv`, results kept for late `get_result` requests), DDS-free;
//! - [`Endpoint`]: the ros2-client `ActionServer` (its five DDS endpoints) with a [`Goals`] table.
//!
//! ros2-client 0.12's `AsyncActionServer` is not used: its `send_result_response` waits for the
//! client's `get_result` request, and two goals waiting at once can swallow each other's request;
//! a queued goal cannot be cancelled through it either. The plain `ActionServer` reaches its three
//! services only through `&mut` accessors (one at a time), so the node polls them with the
//! non-blocking `receive_*` calls ([`POLL_PERIOD`]).
use super::msgs::{GenerateMotionFeedback, GenerateMotionGoal, GenerateMotionResult};
use crate::pipeline::Progress;
use anyhow::Result;
use ros2_client::action::{
    ActionServer, ActionServerQosPolicies, CancelGoalRequest, CancelGoalResponse, GoalId, GoalInfo,
    GoalStatusEnum, SendGoalRequest, SendGoalResponse,
};
use ros2_client::action_msgs::{CancelGoalResponseEnum, GoalStatus, GoalStatusArray};
use ros2_client::builtin_interfaces::Time as RosTime;
use ros2_client::qos::{Durability, History};
use ros2_client::service::RmwRequestId;
use ros2_client::{ActionTypeName, Name, Node, QosProfile, ServiceMapping};
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, AtomicU8, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// The action type, as `ros2 action info` shows it: `reindiffuse_msgs/action/GenerateMotion`.
pub const ACTION_TYPE: (&str, &str) = ("reindiffuse_msgs", "GenerateMotion");

/// How often the node reads the action's requests (goal, cancel, result): a request waits at
/// most this long.
pub const POLL_PERIOD: Duration = Duration::from_millis(5);

/// How long a finished goal's result stays available to `get_result` (rcl_action's default
/// `result_timeout`, 15 minutes).
pub const RESULT_TIMEOUT: Duration = Duration::from_secs(15 * 60);

/// At most this many finished goals are kept (the oldest go first), so a client that never asks
/// for its results cannot grow the node's memory (a result with its trajectories is ~150 KB).
pub const MAX_FINISHED: usize = 64;

/// The ros2-client server of the action's wire types.
pub type Server = ActionServer<GenerateMotionGoal, GenerateMotionResult, GenerateMotionFeedback>;

/// [`CancelToken`]'s job state: waiting in the queue.
const JOB_QUEUED: u8 = 0;
/// The worker took the job.
const JOB_TAKEN: u8 = 1;
/// The executor ended the job while it was queued (cancelled); the worker skips it.
const JOB_ENDED_IN_QUEUE: u8 = 2;

/// The cancel request of one goal, shared by the executor (which sets it) and the worker
/// (which checks it between denoising steps), and who owns the goal's end: a queued job is
/// claimed once, either by the worker ([`CancelToken::take`]) or, when cancelled before that, by
/// the executor ([`CancelToken::end_in_queue`]), so a goal gets exactly one result.
#[derive(Debug, Default)]
pub struct CancelToken {
    flag: AtomicBool,
    requested: Mutex<Option<Instant>>,
    job: AtomicU8,
}

impl CancelToken {
    /// Asks the goal to stop; the first call's time is kept (the cancel latency's start).
    pub fn cancel(&self) {
        let mut at = self.requested.lock().unwrap_or_else(|e| e.into_inner());
        at.get_or_insert_with(Instant::now);
        self.flag.store(true, Ordering::SeqCst);
    }

    /// The flag the worker's [`crate::pipeline::Control`] reads.
    pub fn flag(&self) -> &AtomicBool {
        &self.flag
    }

    /// When the cancel was first requested.
    pub fn requested_at(&self) -> Option<Instant> {
        *self.requested.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// The worker claims the job: `false` when the executor already ended it in the queue (the
    /// worker then drops it without a result).
    pub fn take(&self) -> bool {
        self.job
            .compare_exchange(JOB_QUEUED, JOB_TAKEN, Ordering::SeqCst, Ordering::SeqCst)
            .is_ok()
    }

    /// The executor claims a cancelled job the worker has not taken yet, to end it CANCELED at
    /// once instead of when the goals ahead of it are done: `false` when the worker has it.
    pub fn end_in_queue(&self) -> bool {
        self.job
            .compare_exchange(
                JOB_QUEUED,
                JOB_ENDED_IN_QUEUE,
                Ordering::SeqCst,
                Ordering::SeqCst,
            )
            .is_ok()
    }
}

/// An accepted action goal as the worker sees it: its id and cancel token.
#[derive(Debug, Clone)]
pub struct Ticket {
    /// The action goal's id.
    pub id: GoalId,
    /// Set when a cancel request for it is accepted.
    pub cancel: Arc<CancelToken>,
}

/// A goal id as the MotionResult's `goal_id`: the UUID's 32 hex digits.
pub fn goal_id_string(id: &GoalId) -> String {
    format!("{id:?}")
}

/// The feedback message of a progress report.
pub fn feedback(p: &Progress) -> GenerateMotionFeedback {
    GenerateMotionFeedback {
        stage: p.stage.as_str().to_string(),
        candidate: p.candidate,
        num_candidates: p.num_candidates,
        step: p.step,
        total_steps: p.total_steps,
    }
}

/// The action status of a finished goal: SUCCEEDED when a trajectory went out, CANCELED when
/// it was cancelled, else ABORTED.
pub fn end_status(published: bool, canceled: bool) -> GoalStatusEnum {
    if canceled {
        GoalStatusEnum::Canceled
    } else if published {
        GoalStatusEnum::Succeeded
    } else {
        GoalStatusEnum::Aborted
    }
}

fn is_terminal(s: GoalStatusEnum) -> bool {
    matches!(
        s,
        GoalStatusEnum::Succeeded | GoalStatusEnum::Canceled | GoalStatusEnum::Aborted
    )
}

struct Entry {
    status: GoalStatusEnum,
    accepted: RosTime,
    cancel: Arc<CancelToken>,
    /// Set when finished, with when (for [`RESULT_TIMEOUT`]).
    result: Option<(GenerateMotionResult, Instant)>,
    /// `get_result` requests that came before the result.
    waiting: Vec<RmwRequestId>,
}

/// The action's goals: accepted, executing, canceling, and finished ones whose results are still
/// kept. Transitions follow `action_msgs/GoalStatus`.
#[derive(Default)]
pub struct Goals {
    entries: BTreeMap<GoalId, Entry>,
}

impl Goals {
    /// Whether `id` is a goal of this table (a goal request reusing it is rejected).
    pub fn contains(&self, id: &GoalId) -> bool {
        self.entries.contains_key(id)
    }

    /// Records `id` as ACCEPTED at `stamp`, with the token its job carries.
    pub fn accept(&mut self, id: GoalId, stamp: RosTime, cancel: Arc<CancelToken>) {
        self.entries.insert(
            id,
            Entry {
                status: GoalStatusEnum::Accepted,
                accepted: stamp,
                cancel,
                result: None,
                waiting: Vec::new(),
            },
        );
    }

    /// The worker started `id`: ACCEPTED -> EXECUTING (a CANCELING goal stays so).
    pub fn executing(&mut self, id: &GoalId) -> bool {
        match self.entries.get_mut(id) {
            Some(e) if e.status == GoalStatusEnum::Accepted => {
                e.status = GoalStatusEnum::Executing;
                true
            }
            _ => false,
        }
    }

    /// Whether `id` is accepted and not finished (feedback goes out only then).
    pub fn is_active(&self, id: &GoalId) -> bool {
        self.entries.get(id).is_some_and(|e| !is_terminal(e.status))
    }

    /// A `CancelGoal` request, by its policy: id and stamp zero cancel every goal; a zero id
    /// with a stamp, the goals accepted at or before it; an id (with a zero stamp), that goal; an
    /// id and a stamp, both. Accepted and executing goals become CANCELING and their tokens are
    /// set (the worker skips a queued goal and stops a running one between steps).
    pub fn cancel(&mut self, info: &GoalInfo) -> CancelGoalResponse {
        let by_id = info.goal_id != GoalId::ZERO;
        let by_stamp = info.stamp != RosTime::ZERO;
        if by_id && !self.entries.contains_key(&info.goal_id) && !by_stamp {
            return CancelGoalResponse {
                return_code: CancelGoalResponseEnum::UnknownGoal,
                goals_canceling: vec![],
            };
        }
        let mut canceling = Vec::new();
        let mut terminal = false;
        for (id, e) in self.entries.iter_mut() {
            let selected = (!by_id && !by_stamp)
                || (by_id && *id == info.goal_id)
                || (by_stamp && e.accepted <= info.stamp);
            if !selected {
                continue;
            }
            match e.status {
                GoalStatusEnum::Accepted | GoalStatusEnum::Executing => {
                    e.status = GoalStatusEnum::Canceling;
                    e.cancel.cancel();
                    canceling.push(GoalInfo {
                        goal_id: *id,
                        stamp: e.accepted,
                    });
                }
                s if is_terminal(s) => terminal = true,
                _ => {}
            }
        }
        let return_code = if !canceling.is_empty() {
            CancelGoalResponseEnum::None
        } else if by_id && !by_stamp && terminal {
            CancelGoalResponseEnum::GoalTerminated
        } else {
            CancelGoalResponseEnum::Rejected
        };
        CancelGoalResponse {
            return_code,
            goals_canceling: canceling,
        }
    }

    /// A `get_result` request for `id`: the response now when the goal has finished (an unknown
    /// goal: status UNKNOWN and an empty result, as rcl_action answers), else `None` and the
    /// request waits for [`Goals::finish`].
    pub fn result_request(
        &mut self,
        id: &GoalId,
        req: RmwRequestId,
    ) -> Option<(GoalStatusEnum, GenerateMotionResult)> {
        match self.entries.get_mut(id) {
            None => Some((GoalStatusEnum::Unknown, GenerateMotionResult::default())),
            Some(e) => match &e.result {
                Some((r, _)) => Some((e.status, r.clone())),
                None => {
                    e.waiting.push(req);
                    None
                }
            },
        }
    }

    /// Finishes `id` with `status` and `result`; returns the `get_result` requests to answer
    /// now (empty for a goal not in the table).
    pub fn finish(
        &mut self,
        id: &GoalId,
        status: GoalStatusEnum,
        result: GenerateMotionResult,
        now: Instant,
    ) -> Vec<RmwRequestId> {
        let Some(e) = self.entries.get_mut(id) else {
            return vec![];
        };
        e.status = status;
        e.result = Some((result, now));
        std::mem::take(&mut e.waiting)
    }

    /// Forgets finished goals older than [`RESULT_TIMEOUT`] and all but the newest
    /// [`MAX_FINISHED`]; whether any went.
    pub fn expire(&mut self, now: Instant) -> bool {
        let before = self.entries.len();
        self.entries.retain(|_, e| {
            e.result
                .as_ref()
                .is_none_or(|(_, t)| now.duration_since(*t) < RESULT_TIMEOUT)
        });
        let mut finished: Vec<(Instant, GoalId)> = self
            .entries
            .iter()
            .filter_map(|(id, e)| e.result.as_ref().map(|(_, t)| (*t, *id)))
            .collect();
        if finished.len() > MAX_FINISHED {
            finished.sort();
            for (_, id) in &finished[..finished.len() - MAX_FINISHED] {
                self.entries.remove(id);
            }
        }
        self.entries.len() != before
    }

    /// The `status` topic's message: every goal in the table.
    pub fn status_array(&self) -> GoalStatusArray {
        GoalStatusArray {
            status_list: self
                .entries
                .iter()
                .map(|(id, e)| GoalStatus {
                    goal_info: GoalInfo {
                        goal_id: *id,
                        stamp: e.accepted,
                    },
                    status: e.status,
                })
                .collect(),
        }
    }

    /// The status of `id`, if known.
    pub fn status(&self, id: &GoalId) -> Option<GoalStatusEnum> {
        self.entries.get(id).map(|e| e.status)
    }

    /// The cancel token of `id`, if known.
    pub fn token(&self, id: &GoalId) -> Option<&Arc<CancelToken>> {
        self.entries.get(id).map(|e| &e.cancel)
    }
}

/// The cancel request's goal info. ros2-client 0.12 keeps `CancelGoalRequest`'s one field
/// private; it is read back through serde (the same fields, in the same order, as on the wire).
pub fn cancel_request_info(req: &CancelGoalRequest) -> Result<GoalInfo> {
    #[derive(serde::Deserialize)]
    struct Fields {
        goal_info: GoalInfo,
    }
    let v = serde_json::to_value(req)?;
    Ok(serde_json::from_value::<Fields>(v)?.goal_info)
}

/// The action's endpoints on the node and its goal table.
pub struct Endpoint {
    server: Server,
    /// The goals and their statuses.
    pub goals: Goals,
}

/// What one poll of the action's requests brought.
pub enum Request {
    /// A new goal: accept or reject it with [`Endpoint::accept`] / [`Endpoint::reject`].
    Goal(RmwRequestId, SendGoalRequest<GenerateMotionGoal>),
    /// A cancel request, already answered: the goals now canceling.
    Canceled(Vec<GoalId>),
}

impl Endpoint {
    /// Creates the action server `name` (resolved, absolute) with the QoS rclpy's action
    /// clients use: reliable volatile services and feedback (keep-last 10), a transient-local
    /// status (keep-last 1). The three services use `mapping` (the parameter `service_mapping`:
    /// rmw_fastrtps's Enhanced mapping, ROS 2's default, or rmw_cyclonedds's request header,
    /// [`super::mapping`]).
    pub fn create(node: &mut Node, name: &str, mapping: ServiceMapping) -> Result<Endpoint> {
        let n =
            Name::parse(name).map_err(|e| anyhow::anyhow!("bad action name {name:?}: {e:?}"))?;
        let volatile = QosProfile::publisher_default()
            .durability(Durability::Volatile)
            .history(History::KeepLast { depth: 10 });
        let status = QosProfile::publisher_default()
            .durability(Durability::TransientLocal)
            .history(History::KeepLast { depth: 1 });
        let qos = ActionServerQosPolicies {
            goal_service: volatile.clone(),
            result_service: volatile.clone(),
            cancel_service: volatile.clone(),
            feedback_publisher: volatile,
            status_publisher: status,
        };
        let server = node
            .create_action_server(
                mapping,
                &n,
                &ActionTypeName::new(ACTION_TYPE.0, ACTION_TYPE.1),
                qos,
            )
            .map_err(|e| anyhow::anyhow!("cannot create the action server {name}: {e:?}"))?;
        Ok(Endpoint {
            server,
            goals: Goals::default(),
        })
    }

    /// Reads every waiting request: answers `get_result` requests (now or when the goal
    /// finishes) and cancel requests here, and returns the new goals and the cancelled goal ids.
    /// `log` receives read and write errors.
    pub fn poll(&mut self, mut log: impl FnMut(String)) -> Vec<Request> {
        let mut out = Vec::new();
        loop {
            match self.server.receive_goal() {
                Ok(Some((req, goal))) => out.push(Request::Goal(req, goal)),
                Ok(None) => break,
                Err(e) => {
                    log(format!("undecodable action goal request: {e:?}"));
                    break;
                }
            }
        }
        loop {
            match self.server.receive_cancel_request() {
                Ok(Some((req, cancel))) => {
                    let resp = match cancel_request_info(&cancel) {
                        Ok(info) => self.goals.cancel(&info),
                        Err(e) => {
                            log(format!("unreadable cancel request: {e:#}"));
                            CancelGoalResponse {
                                return_code: CancelGoalResponseEnum::Rejected,
                                goals_canceling: vec![],
                            }
                        }
                    };
                    let ids: Vec<GoalId> = resp.goals_canceling.iter().map(|g| g.goal_id).collect();
                    if let Err(e) = self.server.send_cancel_response(req, resp) {
                        log(format!("cannot answer a cancel request: {e:?}"));
                    }
                    if !ids.is_empty() {
                        self.publish_status(&mut log);
                    }
                    out.push(Request::Canceled(ids));
                }
                Ok(None) => break,
                Err(e) => {
                    log(format!("undecodable cancel request: {e:?}"));
                    break;
                }
            }
        }
        loop {
            match self.server.receive_result_request() {
                Ok(Some((req, r))) => {
                    if let Some((status, result)) = self.goals.result_request(&r.goal_id, req) {
                        self.send_result(req, status, result, &mut log);
                    }
                }
                Ok(None) => break,
                Err(e) => {
                    log(format!("undecodable result request: {e:?}"));
                    break;
                }
            }
        }
        if self.goals.expire(Instant::now()) {
            self.publish_status(&mut log);
        }
        out
    }

    /// Accepts goal request `req` for `id` (already queued with `cancel`) at `now` (the node's
    /// clock).
    pub fn accept(
        &mut self,
        req: RmwRequestId,
        id: GoalId,
        cancel: Arc<CancelToken>,
        now: super::msgs::Time,
        log: &mut impl FnMut(String),
    ) {
        let stamp = RosTime::new(now.sec, now.nanosec);
        self.goals.accept(id, stamp, cancel);
        let resp = SendGoalResponse {
            accepted: true,
            stamp,
        };
        if let Err(e) = self.server.send_goal_response(req, resp) {
            log(format!("cannot answer a goal request: {e:?}"));
        }
        self.publish_status(log);
    }

    /// Rejects goal request `req` at `now` (the node's clock, as [`Endpoint::accept`]).
    pub fn reject(
        &mut self,
        req: RmwRequestId,
        now: super::msgs::Time,
        log: &mut impl FnMut(String),
    ) {
        let resp = SendGoalResponse {
            accepted: false,
            stamp: RosTime::new(now.sec, now.nanosec),
        };
        if let Err(e) = self.server.send_goal_response(req, resp) {
            log(format!("cannot answer a goal request: {e:?}"));
        }
    }

    /// The worker started `id`.
    pub fn executing(&mut self, id: &GoalId, log: &mut impl FnMut(String)) {
        if self.goals.executing(id) {
            self.publish_status(log);
        }
    }

    /// Publishes feedback for `id` while it runs.
    pub fn feedback(&mut self, id: &GoalId, fb: GenerateMotionFeedback) {
        // Feedback is best effort: a lost one is superseded by the next.
        if self.goals.is_active(id) {
            let _ = self.server.send_feedback(*id, fb);
        }
    }

    /// Finishes `id` and answers its waiting `get_result` requests.
    pub fn finish(
        &mut self,
        id: &GoalId,
        status: GoalStatusEnum,
        result: GenerateMotionResult,
        log: &mut impl FnMut(String),
    ) {
        for req in self
            .goals
            .finish(id, status, result.clone(), Instant::now())
        {
            self.send_result(req, status, result.clone(), log);
        }
        self.publish_status(log);
    }

    fn send_result(
        &self,
        req: RmwRequestId,
        status: GoalStatusEnum,
        result: GenerateMotionResult,
        log: &mut impl FnMut(String),
    ) {
        let resp = ros2_client::action::GetResultResponse { status, result };
        if let Err(e) = self.server.send_result(req, resp) {
            log(format!("cannot send an action result: {e:?}"));
        }
    }

    fn publish_status(&self, log: &mut impl FnMut(String)) {
        if let Err(e) = self.server.send_goal_statuses(self.goals.status_array()) {
            log(format!("cannot publish the action status: {e:?}"));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn id(n: u8) -> GoalId {
        let mut b = [0u8; 16];
        b[15] = n;
        serde_json::from_value(serde_json::json!({ "uuid": b })).unwrap()
    }

    fn req(n: i64) -> RmwRequestId {
        RmwRequestId {
            sequence_number: n,
            ..Default::default()
        }
    }

    fn t(s: i32) -> RosTime {
        RosTime::new(s, 0)
    }

    fn table() -> (Goals, Vec<Arc<CancelToken>>) {
        let mut g = Goals::default();
        let tokens: Vec<_> = (0..3).map(|_| Arc::new(CancelToken::default())).collect();
        for (k, tok) in tokens.iter().enumerate() {
            g.accept(id(k as u8 + 1), t(10 * (k as i32 + 1)), tok.clone());
        }
        (g, tokens)
    }

    #[test]
    fn cancel_by_id_sets_that_goals_token_only() {
        let (mut g, tokens) = table();
        assert!(g.executing(&id(1)));
        let r = g.cancel(&GoalInfo {
            goal_id: id(1),
            stamp: RosTime::ZERO,
        });
        assert_eq!(r.return_code, CancelGoalResponseEnum::None);
        assert_eq!(r.goals_canceling.len(), 1);
        assert_eq!(r.goals_canceling[0].stamp, t(10));
        assert_eq!(g.status(&id(1)), Some(GoalStatusEnum::Canceling));
        assert!(tokens[0].flag().load(Ordering::SeqCst));
        assert!(tokens[0].requested_at().is_some());
        assert!(!tokens[1].flag().load(Ordering::SeqCst));
        assert_eq!(g.status(&id(2)), Some(GoalStatusEnum::Accepted));
        // Cancelling it again: nothing left to cancel.
        let r = g.cancel(&GoalInfo {
            goal_id: id(1),
            stamp: RosTime::ZERO,
        });
        assert_eq!(r.return_code, CancelGoalResponseEnum::Rejected);
    }

    #[test]
    fn cancel_policy_by_stamp_all_unknown_and_terminated() {
        let (mut g, _) = table();
        let r = g.cancel(&GoalInfo {
            goal_id: id(9),
            stamp: RosTime::ZERO,
        });
        assert_eq!(r.return_code, CancelGoalResponseEnum::UnknownGoal);
        // Zero id, a stamp: the goals accepted at or before it.
        let r = g.cancel(&GoalInfo {
            goal_id: GoalId::ZERO,
            stamp: t(20),
        });
        let ids: Vec<_> = r.goals_canceling.iter().map(|i| i.goal_id).collect();
        assert_eq!(ids, [id(1), id(2)]);
        g.finish(
            &id(3),
            GoalStatusEnum::Succeeded,
            Default::default(),
            Instant::now(),
        );
        let r = g.cancel(&GoalInfo {
            goal_id: id(3),
            stamp: RosTime::ZERO,
        });
        assert_eq!(r.return_code, CancelGoalResponseEnum::GoalTerminated);
        let (mut g, tokens) = table();
        let r = g.cancel(&GoalInfo {
            goal_id: GoalId::ZERO,
            stamp: RosTime::ZERO,
        });
        assert_eq!(r.goals_canceling.len(), 3);
        assert!(tokens.iter().all(|t| t.flag().load(Ordering::SeqCst)));
    }

    #[test]
    fn results_wait_for_the_goal_and_stay_for_late_requests() {
        let (mut g, _) = table();
        assert!(g.result_request(&id(1), req(1)).is_none(), "not finished");
        assert!(g.result_request(&id(1), req(2)).is_none());
        let (s, r) = g.result_request(&id(7), req(3)).unwrap();
        assert_eq!(s, GoalStatusEnum::Unknown, "unknown goal");
        assert_eq!(r, GenerateMotionResult::default());
        let mut result = GenerateMotionResult::default();
        result.result.goal_id = "one".into();
        let now = Instant::now();
        let waiting = g.finish(&id(1), GoalStatusEnum::Aborted, result.clone(), now);
        assert_eq!(waiting, [req(1), req(2)]);
        let (s, r) = g.result_request(&id(1), req(4)).unwrap();
        assert_eq!((s, r), (GoalStatusEnum::Aborted, result));
        assert!(!g.expire(now + Duration::from_secs(1)));
        assert!(g.expire(now + RESULT_TIMEOUT));
        assert!(!g.contains(&id(1)));
        assert!(g.contains(&id(2)), "unfinished goals never expire");
    }

    #[test]
    fn at_most_max_finished_results_are_kept() {
        let mut g = Goals::default();
        let t0 = Instant::now();
        for k in 0..(MAX_FINISHED + 3) {
            let i = id(k as u8);
            g.accept(i, t(1), Arc::default());
            g.finish(
                &i,
                GoalStatusEnum::Succeeded,
                Default::default(),
                t0 + Duration::from_millis(k as u64),
            );
        }
        assert!(g.expire(t0));
        assert_eq!(g.status_array().status_list.len(), MAX_FINISHED);
        assert!(!g.contains(&id(2)) && g.contains(&id(3)), "the oldest went");
    }

    #[test]
    fn the_cancel_request_is_read_through_serde() {
        let info = GoalInfo {
            goal_id: id(5),
            stamp: t(3),
        };
        let v = serde_json::json!({ "goal_info": serde_json::to_value(&info).unwrap() });
        let req: CancelGoalRequest = serde_json::from_value(v).unwrap();
        let back = cancel_request_info(&req).unwrap();
        assert_eq!((back.goal_id, back.stamp), (info.goal_id, info.stamp));
    }

    #[test]
    fn a_queued_job_is_claimed_once_by_the_worker_or_the_executor() {
        let t = CancelToken::default();
        assert!(
            t.end_in_queue(),
            "cancelled while queued: the executor ends it"
        );
        assert!(!t.take(), "the worker then skips it");
        assert!(!t.end_in_queue(), "ended once");
        let t = CancelToken::default();
        assert!(t.take(), "the worker took it first");
        assert!(!t.end_in_queue(), "running: the worker ends it");
        assert!(!t.take());
    }

    #[test]
    fn end_status_is_succeeded_only_with_a_published_trajectory() {
        assert_eq!(end_status(true, false), GoalStatusEnum::Succeeded);
        assert_eq!(end_status(false, false), GoalStatusEnum::Aborted);
        assert_eq!(end_status(true, true), GoalStatusEnum::Canceled);
        assert_eq!(goal_id_string(&id(1)), "00000000000000000000000000000001");
    }
}
