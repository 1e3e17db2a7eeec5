//! The worker thread: owns the [`MotionService`], drains the bounded job queue one goal at a
//! time and sends each [`Outcome`] back to the executor. Goals still queued at shutdown, and a
//! pipeline that panics, become FAILED results; the worker never takes the node down. An action
//! goal's progress goes back as [`Event::Progress`], and its cancel token is checked between
//! denoising steps; a goal cancelled while queued is ended by the executor at once
//! ([`crate::ros::action::CancelToken::end_in_queue`]) and skipped here.
use crate::ros::action::Ticket;
use crate::ros::msgs::MotionResult;
use crate::ros::service::{empty_result, MotionService, Outcome};
use crate::ros::source::{Control, Goal, Progress};
use ros2_client::action::GoalId;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{mpsc, Arc};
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

/// State the executor and the worker share.
#[derive(Debug, Clone, Default)]
pub struct Shared {
    /// Jobs sent and not yet taken by the worker.
    pub queued: Arc<AtomicUsize>,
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
    jobs: mpsc::Receiver<Job>,
    out: tokio::sync::mpsc::UnboundedSender<Event>,
    shared: Shared,
    config: WorkerConfig,
) -> std::io::Result<JoinHandle<()>> {
    std::thread::Builder::new()
        .name("motion-worker".into())
        .spawn(move || {
            let generator = service.source.name();
            for job in jobs {
                // A job the executor already ended (cancelled in the queue) has its result and
                // was uncounted then: it is dropped here.
                if job.action.as_ref().is_some_and(|t| !t.cancel.take()) {
                    continue;
                }
                shared.queued.fetch_sub(1, Ordering::SeqCst);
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

/// Queues an accepted goal (counted in `queued` while it waits). A full queue is a BUSY answer, a
/// stopped worker a FAILED one: `Err` carries the status and message of that answer.
pub fn enqueue(
    tx: &mpsc::SyncSender<Job>,
    queued: &AtomicUsize,
    job: Job,
    queue_size: i64,
) -> Result<(), (u8, String)> {
    queued.fetch_add(1, Ordering::SeqCst);
    match tx.try_send(job) {
        Ok(()) => Ok(()),
        Err(e) => {
            queued.fetch_sub(1, Ordering::SeqCst);
            Err(match e {
                mpsc::TrySendError::Full(_) => (
                    MotionResult::STATUS_BUSY,
                    format!("queue full ({queue_size} goals waiting); resend later"),
                ),
                mpsc::TrySendError::Disconnected(_) => (
                    MotionResult::STATUS_FAILED,
                    "generator worker stopped".to_string(),
                ),
            })
        }
    }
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
    use crate::ros::source::test_support::{goal, humanoid};
    use crate::ros::source::{Candidate, MotionSource, RapierChecker, UrdfRetargeter};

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

    #[test]
    fn a_full_queue_is_busy_and_a_stopped_worker_failed() {
        let job = || Job {
            goal: goal("walk", 1.0),
            received: Instant::now(),
            action: None,
        };
        let (tx, rx) = mpsc::sync_channel::<Job>(1);
        let queued = AtomicUsize::new(0);
        assert_eq!(enqueue(&tx, &queued, job(), 1), Ok(()));
        let (status, msg) = enqueue(&tx, &queued, job(), 1).unwrap_err();
        assert_eq!(status, MotionResult::STATUS_BUSY);
        assert_eq!(msg, "queue full (1 goals waiting); resend later");
        assert_eq!(
            queued.load(Ordering::SeqCst),
            1,
            "the refused job is not counted"
        );
        drop(rx);
        let (status, msg) = enqueue(&tx, &queued, job(), 1).unwrap_err();
        assert_eq!(status, MotionResult::STATUS_FAILED);
        assert_eq!(msg, "generator worker stopped");
        assert_eq!(queued.load(Ordering::SeqCst), 1);
    }

    #[test]
    fn a_panicking_pipeline_and_a_shutdown_give_failed_results() {
        let h = humanoid();
        let mut service = MotionService {
            source: Box::new(Panics),
            retargeter: Box::new(UrdfRetargeter::new(h.clone())),
            checker: Box::new(RapierChecker::new(h)),
            gate: crate::ros::params::NodeParams::default().gate(),
            world_frame: "world".into(),
            trajectory: Default::default(),
            clock: Default::default(),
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
