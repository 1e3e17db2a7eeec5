//! `/diagnostics`: the node's counters ([`Stats`]) and the pure builder of its
//! `diagnostic_msgs/DiagnosticArray` ([`diagnostic_array`]).
use crate::ros::msgs::{DiagnosticArray, DiagnosticStatus, Header, KeyValue, MotionResult, Time};

/// Goals and results counted since start-up.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Stats {
    /// Goals received (topics and action).
    pub received: usize,
    /// Results OK.
    pub ok: usize,
    /// Results GATE_FAILED.
    pub gate_failed: usize,
    /// Goals REJECTED.
    pub rejected: usize,
    /// Goals answered BUSY (queue full).
    pub busy: usize,
    /// Results FAILED.
    pub failed: usize,
    /// Action goals cancelled.
    pub canceled: usize,
    /// Receipt to result of the last goal, seconds.
    pub last_latency_s: f64,
    /// Where the last answered goal's time went.
    pub last_stages: crate::pipeline::StageTimes,
    /// The last worker result's prompt coverage ([`coverage_summary`]); empty before any.
    pub last_coverage: String,
}

/// A result's prompt coverage in words, for the diagnostics and the log: `unknown` (no caption
/// index), `covered (nearest cosine C)` or `not covered (nearest cosine C): REASON`.
pub fn coverage_summary(r: &MotionResult) -> String {
    match (r.coverage_known, r.covered) {
        (false, _) => "unknown".into(),
        (true, true) => format!("covered (nearest cosine {:.2})", r.coverage_nearest_cosine),
        (true, false) => format!(
            "not covered (nearest cosine {:.2}): {}",
            r.coverage_nearest_cosine, r.coverage_reason
        ),
    }
}

impl Stats {
    /// Counts an answer given at once, on the executor: REJECTED and BUSY are counted, other
    /// statuses (a FAILED while shutting down) are not.
    pub fn count_answer(&mut self, status: u8) {
        match status {
            MotionResult::STATUS_REJECTED => self.rejected += 1,
            MotionResult::STATUS_BUSY => self.busy += 1,
            _ => {}
        }
    }

    /// Counts a result that came back from the worker: OK, GATE_FAILED, CANCELED, anything else
    /// FAILED.
    pub fn count_outcome(&mut self, status: u8, latency_s: f64) {
        self.last_latency_s = latency_s;
        match status {
            MotionResult::STATUS_OK => self.ok += 1,
            MotionResult::STATUS_GATE_FAILED => self.gate_failed += 1,
            MotionResult::STATUS_CANCELED => self.canceled += 1,
            _ => self.failed += 1,
        }
    }
}

/// What the node runs, fixed for its lifetime.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Pipeline {
    /// The node's name.
    pub node: String,
    /// The motion source's name.
    pub generator: String,
    /// Where it runs.
    pub device: String,
    /// The retargeter's name.
    pub retargeter: String,
    /// The checker's name.
    pub checker: String,
}

impl Pipeline {
    /// The names of `service`'s stages, for node `node`.
    pub fn of(node: &str, service: &crate::ros::service::MotionService) -> Pipeline {
        Pipeline {
            node: node.to_string(),
            generator: service.source.name(),
            device: service.source.device(),
            retargeter: service.retargeter.name(),
            checker: service.checker.name(),
        }
    }
}

/// The goal queue at one instant.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct QueueState {
    /// Goals waiting for the worker.
    pub depth: usize,
    /// The parameter `queue_size`.
    pub size: i64,
    /// Whether the worker is processing a goal.
    pub in_progress: bool,
}

/// The `/diagnostics` message: one status, WARN while the stand-in generator runs (no model),
/// with the pipeline's names, the queue and the counters as key/value pairs.
pub fn diagnostic_array(
    pipeline: &Pipeline,
    queue: QueueState,
    stats: &Stats,
    stamp: Time,
) -> DiagnosticArray {
    let level = if pipeline.generator.contains("stand-in") {
        DiagnosticStatus::WARN
    } else {
        DiagnosticStatus::OK
    };
    let kv = |k: &str, v: String| KeyValue {
        key: k.into(),
        value: v,
    };
    DiagnosticArray {
        header: Header {
            stamp,
            frame_id: String::new(),
        },
        status: vec![DiagnosticStatus {
            level,
            name: format!("{}: motion generation", pipeline.node),
            message: pipeline.generator.clone(),
            hardware_id: pipeline.device.clone(),
            values: vec![
                kv("device", pipeline.device.clone()),
                kv("model", pipeline.generator.clone()),
                kv("retargeter", pipeline.retargeter.clone()),
                kv("checker", pipeline.checker.clone()),
                kv("queue_depth", queue.depth.to_string()),
                kv("queue_size", queue.size.to_string()),
                kv("in_progress", queue.in_progress.to_string()),
                kv("goals_received", stats.received.to_string()),
                kv("results_ok", stats.ok.to_string()),
                kv("results_gate_failed", stats.gate_failed.to_string()),
                kv("results_rejected", stats.rejected.to_string()),
                kv("results_busy", stats.busy.to_string()),
                kv("results_failed", stats.failed.to_string()),
                kv("results_canceled", stats.canceled.to_string()),
                kv("last_latency_s", format!("{:.4}", stats.last_latency_s)),
                kv("last_coverage", stats.last_coverage.clone()),
            ]
            .into_iter()
            .chain(stats.last_stages.named().iter().map(|(name, s)| KeyValue {
                key: format!("last_stage_{name}_s"),
                value: format!("{s:.4}"),
            }))
            .collect(),
        }],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::STAND_IN_GENERATOR;

    fn value<'a>(a: &'a DiagnosticArray, key: &str) -> &'a str {
        let kv = a.status[0].values.iter().find(|kv| kv.key == key);
        &kv.unwrap_or_else(|| panic!("no key {key}")).value
    }

    #[test]
    fn diagnostic_array_carries_the_counters_and_queue() {
        let mut stats = Stats {
            received: 9,
            ..Default::default()
        };
        stats.count_answer(MotionResult::STATUS_REJECTED);
        stats.count_answer(MotionResult::STATUS_BUSY);
        stats.count_answer(MotionResult::STATUS_BUSY);
        stats.count_answer(MotionResult::STATUS_FAILED); // not counted on this path
        stats.count_outcome(MotionResult::STATUS_OK, 0.5);
        stats.count_outcome(MotionResult::STATUS_GATE_FAILED, 0.25);
        stats.count_outcome(MotionResult::STATUS_FAILED, 1.23456);
        stats.last_stages = crate::pipeline::StageTimes {
            sampling_s: 0.04,
            check_s: 0.0025,
            ..Default::default()
        };
        let uncovered = MotionResult {
            coverage_known: true,
            coverage_nearest_cosine: 0.41,
            coverage_reason: "out of reach".into(),
            ..Default::default()
        };
        stats.last_coverage = coverage_summary(&uncovered);
        let pipeline = Pipeline {
            node: "motion_node".into(),
            generator: STAND_IN_GENERATOR.into(),
            device: "none (procedural)".into(),
            retargeter: "rt".into(),
            checker: "ck".into(),
        };
        let queue = QueueState {
            depth: 2,
            size: 4,
            in_progress: true,
        };
        let stamp = Time { sec: 7, nanosec: 8 };
        let a = diagnostic_array(&pipeline, queue, &stats, stamp);
        assert_eq!(a.header.stamp, stamp);
        assert_eq!(a.status.len(), 1);
        let s = &a.status[0];
        assert_eq!(s.level, DiagnosticStatus::WARN, "stand-in is a warning");
        assert_eq!(s.name, "motion_node: motion generation");
        assert_eq!(s.message, STAND_IN_GENERATOR);
        assert_eq!(s.hardware_id, "none (procedural)");
        for (k, v) in [
            ("device", "none (procedural)"),
            ("model", STAND_IN_GENERATOR),
            ("retargeter", "rt"),
            ("checker", "ck"),
            ("queue_depth", "2"),
            ("queue_size", "4"),
            ("in_progress", "true"),
            ("goals_received", "9"),
            ("results_ok", "1"),
            ("results_gate_failed", "1"),
            ("results_rejected", "1"),
            ("results_busy", "2"),
            ("results_failed", "1"),
            ("last_latency_s", "1.2346"),
            ("last_stage_sampling_s", "0.0400"),
            ("last_stage_check_s", "0.0025"),
            (
                "last_coverage",
                "not covered (nearest cosine 0.41): out of reach",
            ),
        ] {
            assert_eq!(value(&a, k), v, "{k}");
        }
        assert_eq!(s.values.len(), 22);

        let model = Pipeline {
            generator: "mdm checkpoint".into(),
            ..pipeline
        };
        let b = diagnostic_array(&model, queue, &stats, stamp);
        assert_eq!(b.status[0].level, DiagnosticStatus::OK);
        assert_eq!(coverage_summary(&MotionResult::default()), "unknown");
    }
}
