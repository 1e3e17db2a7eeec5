//! The worker thread: owns the [`MotionService`], drains the bounded [`JobQueue`] one goal at a
//! time and sends each [`Outcome`] back to the executor. Goals still queued at shutdown, and a
//! pipeline that panics, become FAILED results; the worker never takes the node down. An action
//! goal's progress goes back as [`Event::Progress`], and its cancel token is checked between
//! denoising steps; a goal cancelled while queued is ended by the executor at once
//! ([`crate::ros::action::CancelToken::end_in_queue`]) and taken out of the queue
//! ([`JobQueue::remove`]), so its slot of `queue_size` is free for the next goal at once.
use crate::pipeline::{Control, Goal, Progress};
use crate::ros::action::Ticket;
use crate::ros::msgs::MotionResult;
use crate::ros::service::{empty_result, MotionService, Outcome};
use ros2_client::action::GoalId;
use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// One accepted goal waiting in the queue.
pub struct Job {
    /// The goal.
    pub goal: Goal,
    /// When it arrived (for the latency).
    pub received: Instant,
    /// The action goal's id and cancel token; `None` for a topic goal.
    pub action: Option<Ticket>,
}

/// What the worker sends back to the executor.
pub enum Event {
    /// The worker took action goal `GoalId` (it is EXECUTING now).
    Started(GoalId),
    /// Action goal `GoalId` progressed (its feedback).
    Progress(GoalId, Progress),
    /// A goal is done (boxed: the progress events, many per goal, stay small).
    Done(Box<Done>),
}

/// A finished job.
pub struct Done {
    /// What processing gave.
    pub outcome: Outcome,
    /// When the goal arrived.
    pub received: Instant,
    /// The action goal's ticket; `None` for a topic goal.
    pub action: Option<Ticket>,
    /// For an action goal cancelled while it ran: from the cancel request to the worker being
    /// free.
    pub cancel_latency: Option<Duration>,
}

/// The bounded queue of accepted goals between the executor and the worker. Unlike a channel,
/// a job can leave it before the worker takes it ([`JobQueue::remove`]): a goal cancelled while
/// it waits gives its slot back at once instead of holding it until the worker would have
/// dequeued it.
#[derive(Debug)]
pub struct JobQueue {
    state: Mutex<Pending>,
    /// Signalled on every push and on close.
    ready: Condvar,
    /// The parameter `queue_size`: at most this many jobs wait.
    capacity: usize,
}

#[derive(Debug, Default)]
struct Pending {
    jobs: VecDeque<Job>,
    /// The executor sends no more jobs (shutdown): the worker drains the rest and ends.
    closed: bool,
    /// The worker thread ended: a push is a FAILED answer.
    worker_gone: bool,
}

impl std::fmt::Debug for Job {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Job")
            .field("goal_id", &self.goal.goal_id)
            .field("action", &self.action.as_ref().map(|t| t.id))
            .finish()
    }
}

impl JobQueue {
    /// An empty queue holding at most `capacity` jobs (at least one).
    pub fn new(capacity: usize) -> Arc<JobQueue> {
        Arc::new(JobQueue {
            state: Mutex::default(),
            ready: Condvar::new(),
            capacity: capacity.max(1),
        })
    }

    fn lock(&self) -> MutexGuard<'_, Pending> {
        // A panic while holding the lock leaves the deque consistent (every operation is one
        // push or pop): the poison is ignored.
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Queues an accepted goal. A full queue is a BUSY answer, a stopped worker (or a closed
    /// queue) a FAILED one: `Err` carries the status and message of that answer.
    pub fn push(&self, job: Job) -> Result<(), (u8, String)> {
        let mut s = self.lock();
        if s.worker_gone || s.closed {
            return Err((
                MotionResult::STATUS_FAILED,
                "generator worker stopped".to_string(),
            ));
        }
        if s.jobs.len() >= self.capacity {
            return Err((
                MotionResult::STATUS_BUSY,
                format!("queue full ({} goals waiting); resend later", self.capacity),
            ));
        }
        s.jobs.push_back(job);
        self.ready.notify_one();
        Ok(())
    }

    /// Takes action goal `id` out of the queue if it still waits there (its slot is free now).
    pub fn remove(&self, id: &GoalId) -> Option<Job> {
        let mut s = self.lock();
        let k = s
            .jobs
            .iter()
            .position(|j| j.action.as_ref().is_some_and(|t| t.id == *id))?;
        s.jobs.remove(k)
    }

    /// The next job, waiting for one; `None` once the queue is closed and drained.
    pub fn pop(&self) -> Option<Job> {
        let mut s = self.lock();
        loop {
            if let Some(j) = s.jobs.pop_front() {
                return Some(j);
            }
            if s.closed {
                return None;
            }
            s = self.ready.wait(s).unwrap_or_else(|e| e.into_inner());
        }
    }

    /// No more jobs come: [`JobQueue::pop`] returns the waiting ones, then `None`.
    pub fn close(&self) {
        self.lock().closed = true;
        self.ready.notify_all();
    }

    /// How many jobs wait.
    pub fn len(&self) -> usize {
        self.lock().jobs.len()
    }

    /// Whether no job waits.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Marks the queue's worker gone when the worker thread ends (normally or by a panic), so
/// later pushes are FAILED answers rather than jobs nobody runs.
struct WorkerGone(Arc<JobQueue>);

impl Drop for WorkerGone {
    fn drop(&mut self) {
        self.0.lock().worker_gone = true;
    }
}

/// State the executor and the worker share.
#[derive(Debug, Clone, Default)]
pub struct Shared {
    /// Whether the worker is processing a goal.
    pub in_progress: Arc<AtomicBool>,
    /// Set on SIGINT/SIGTERM/stop: jobs still queued are failed, not run.
    pub shutting_down: Arc<AtomicBool>,
}

/// How the worker answers.
#[derive(Debug, Clone)]
pub struct WorkerConfig {
    /// Parameter `gate.publish_failed`.
    pub publish_failed: bool,
    /// Parameter `world_frame`.
    pub world_frame: String,
    /// Stamps the FAILED results.
    pub clock: crate::ros::clock::Clock,
}

/// Starts the `motion-worker` thread. It ends when `jobs` is closed and drained, or when the
/// executor stops listening on `out`.
pub fn spawn(
    mut service: MotionService,
    jobs: Arc<JobQueue>,
    out: tokio::sync::mpsc::UnboundedSender<Event>,
    shared: Shared,
    config: WorkerConfig,
) -> std::io::Result<JoinHandle<()>> {
    std::thread::Builder::new()
        .name("motion-worker".into())
        .spawn(move || {
            let _gone = WorkerGone(jobs.clone());
            let generator = service.source.name();
            while let Some(job) = jobs.pop() {
                // A job the executor ended (cancelled in the queue) just as it was taken here
                // has its result already: it is dropped.
                if job.action.as_ref().is_some_and(|t| !t.cancel.take()) {
                    continue;
                }
                if let Some(t) = &job.action {
                    let _ = out.send(Event::Started(t.id));
                }
                // A goal cancelled in the queue never held the worker: no latency for it.
                let queued_cancel = job
                    .action
                    .as_ref()
                    .is_some_and(|t| t.cancel.requested_at().is_some());
                let outcome = run_job(&mut service, &job, &shared, &config, &generator, &out);
                let cancel_latency = job
                    .action
                    .as_ref()
                    .filter(|_| outcome.result.status == MotionResult::STATUS_CANCELED)
                    .filter(|_| !queued_cancel)
                    .and_then(|t| t.cancel.requested_at())
                    .map(|t| t.elapsed());
                let done = Done {
                    outcome,
                    received: job.received,
                    action: job.action,
                    cancel_latency,
                };
                if out.send(Event::Done(Box::new(done))).is_err() {
                    break;
                }
            }
        })
}

/// The outcome of one job: FAILED without running when shutting down, else the pipeline's,
/// with a panic caught as a FAILED result. An action goal reports its progress on `events` and
/// stops when its token is set.
pub fn run_job(
    service: &mut MotionService,
    job: &Job,
    shared: &Shared,
    config: &WorkerConfig,
    generator: &str,
    events: &tokio::sync::mpsc::UnboundedSender<Event>,
) -> Outcome {
    if shared.shutting_down.load(Ordering::SeqCst) {
        return failed(
            job,
            "node shutting down before this goal ran",
            generator,
            config,
        );
    }
    shared.in_progress.store(true, Ordering::SeqCst);
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| match &job.action {
        None => service.process(&job.goal, job.received, config.publish_failed),
        Some(t) => {
            let mut report = |p: &Progress| {
                let _ = events.send(Event::Progress(t.id, *p));
            };
            let mut control = Control::new(t.cancel.flag(), &mut report);
            service.process_with(&job.goal, job.received, config.publish_failed, &mut control)
        }
    }));
    shared.in_progress.store(false, Ordering::SeqCst);
    r.unwrap_or_else(|_| {
        failed(
            job,
            "internal error: the motion pipeline panicked",
            generator,
            config,
        )
    })
}

/// A FAILED result for `job`, without a trajectory.
fn failed(job: &Job, message: &str, generator: &str, config: &WorkerConfig) -> Outcome {
    Outcome {
        result: empty_result(
            config.clock.now(),
            &job.goal.goal_id,
            &job.goal.text,
            MotionResult::STATUS_FAILED,
            message.into(),
            generator,
            &config.world_frame,
        ),
        stages: Default::default(),
        root_trajectory: Default::default(),
        publish_trajectory: false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::test_support::{goal, humanoid};
    use crate::pipeline::{Candidate, MotionSource, RapierChecker, TargetRetargeter};
    use crate::robot::Target;

    struct Panics;
    impl MotionSource for Panics {
        fn name(&self) -> String {
            "panics".into()
        }
        fn device(&self) -> String {
            "none".into()
        }
        fn generate(&mut self, _: &Goal, _: u32) -> anyhow::Result<Candidate> {
            panic!("test source panics")
        }
    }

    fn action_job(n: u8) -> Job {
        let mut b = [0u8; 16];
        b[15] = n;
        Job {
            goal: goal("walk", 1.0),
            received: Instant::now(),
            action: Some(Ticket {
                id: serde_json::from_value(serde_json::json!({ "uuid": b })).unwrap(),
                cancel: Arc::default(),
            }),
        }
    }

    fn id_of(j: &Job) -> GoalId {
        j.action.as_ref().unwrap().id
    }

    #[test]
    fn a_full_queue_is_busy_and_a_stopped_worker_failed() {
        let q = JobQueue::new(1);
        assert_eq!(q.push(action_job(1)), Ok(()));
        let (status, msg) = q.push(action_job(2)).unwrap_err();
        assert_eq!(status, MotionResult::STATUS_BUSY);
        assert_eq!(msg, "queue full (1 goals waiting); resend later");
        assert_eq!(q.len(), 1, "the refused job is not queued");
        drop(WorkerGone(q.clone()));
        let (status, msg) = q.push(action_job(3)).unwrap_err();
        assert_eq!(status, MotionResult::STATUS_FAILED);
        assert_eq!(msg, "generator worker stopped");
        assert_eq!(q.len(), 1);
    }

    /// The slot of a job taken out of the queue (a cancelled goal) is free at once; the jobs
    /// around it keep their order; a closed queue is drained, then ends.
    #[test]
    fn a_removed_job_frees_its_slot_and_the_others_keep_their_order() {
        let q = JobQueue::new(2);
        let (a, b, c) = (action_job(1), action_job(2), action_job(3));
        let (ida, idb, idc) = (id_of(&a), id_of(&b), id_of(&c));
        q.push(a).unwrap();
        q.push(b).unwrap();
        assert_eq!(
            q.push(action_job(4)).unwrap_err().0,
            MotionResult::STATUS_BUSY
        );
        assert_eq!(q.remove(&ida).map(|j| id_of(&j)), Some(ida));
        assert!(q.remove(&ida).is_none(), "removed once");
        assert_eq!(q.push(c), Ok(()), "the removed job's slot");
        q.close();
        assert_eq!(
            q.push(action_job(5)).unwrap_err().0,
            MotionResult::STATUS_FAILED
        );
        assert_eq!(q.pop().map(|j| id_of(&j)), Some(idb));
        assert_eq!(q.pop().map(|j| id_of(&j)), Some(idc));
        assert!(q.pop().is_none() && q.is_empty());
    }

    /// The worker blocks on an empty queue and wakes for a job pushed from another thread.
    #[test]
    fn pop_waits_for_a_push_from_another_thread() {
        let q = JobQueue::new(1);
        let q2 = q.clone();
        let t = std::thread::spawn(move || q2.pop().map(|j| id_of(&j)));
        std::thread::sleep(Duration::from_millis(20));
        let j = action_job(7);
        let id = id_of(&j);
        q.push(j).unwrap();
        assert_eq!(t.join().unwrap(), Some(id));
        let q2 = q.clone();
        let t = std::thread::spawn(move || q2.pop().is_none());
        q.close();
        assert!(t.join().unwrap(), "close wakes a waiting pop");
    }

    #[test]
    fn a_panicking_pipeline_and_a_shutdown_give_failed_results() {
        let h = humanoid();
        let mut service = MotionService {
            source: Box::new(Panics),
            retargeter: Box::new(TargetRetargeter::new(
                Target::Humanoid((*h).clone()),
                None,
                "the t2m humanoid",
            )),
            checker: Box::new(RapierChecker::new(h)),
            gate: crate::ros::params::NodeParams::default().gate(),
            world_frame: "world".into(),
            trajectory: Default::default(),
            clock: Default::default(),
            coverage_reject: false,
        };
        let job = Job {
            goal: goal("walk", 1.0),
            received: Instant::now(),
            action: None,
        };
        let shared = Shared::default();
        let (events, _rx) = tokio::sync::mpsc::unbounded_channel();
        let config = WorkerConfig {
            publish_failed: false,
            world_frame: "world".into(),
            clock: Default::default(),
        };
        let o = run_job(&mut service, &job, &shared, &config, "panics", &events);
        assert_eq!(o.result.status, MotionResult::STATUS_FAILED);
        assert!(
            o.result.status_message.contains("panicked"),
            "{:?}",
            o.result
        );
        assert!(!o.publish_trajectory);
        assert!(
            !shared.in_progress.load(Ordering::SeqCst),
            "cleared after a panic"
        );

        shared.shutting_down.store(true, Ordering::SeqCst);
        let o = run_job(&mut service, &job, &shared, &config, "panics", &events);
        assert_eq!(o.result.status, MotionResult::STATUS_FAILED);
        assert!(o.result.status_message.contains("shutting down"));
        assert_eq!(o.result.goal_id, "g");
    }
}
