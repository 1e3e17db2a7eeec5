//! `reindiffuse goal "a person walks forward" [--wait]`: sends a `reindiffuse_msgs/MotionGoal` to a
//! running `motion_node` (for users without a ROS install) and, with `--wait`, prints its
//! `MotionResult`. Honours `ROS_DOMAIN_ID`, `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST` and
//! `ROS_LOCALHOST_ONLY=1` like the node.
use crate::ros::msgs::{MotionGoal, MotionResult, RosMsg};
use crate::ros::node::{make_context, topic};
use crate::ros::params;
use anyhow::{bail, Context as _, Result};
use futures::StreamExt;
use ros2_client::{qos::History, qos::WhenFull, NodeName, NodeOptions, QosProfile};
use rustdds::StatusEvented;
use std::time::{Duration, Instant};

/// Arguments of `reindiffuse goal`.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// What the motion should be.
    pub text: String,
    /// Wait for the node's MotionResult and print it.
    #[arg(long)]
    pub wait: bool,
    /// Motion length, seconds (0 < d <= 9.8).
    #[arg(long, default_value_t = 4.0)]
    pub duration_s: f32,
    /// Sampler seed (negative: the node picks one).
    #[arg(long, default_value_t = -1, allow_hyphen_values = true)]
    pub seed: i64,
    /// Candidates at most (0: the node's default).
    #[arg(long, default_value_t = 0)]
    pub num_candidates: u32,
    /// Guidance scale (0: the node's default).
    #[arg(long, default_value_t = 0.0)]
    pub guidance: f32,
    /// Goal id echoed in the result (default: `cli-<pid>-<ms>`).
    #[arg(long)]
    pub goal_id: Option<String>,
    /// Seconds to wait for the node to be discovered.
    #[arg(long, default_value_t = 15.0)]
    pub match_timeout_s: f64,
    /// Seconds to wait for the result with --wait.
    #[arg(long, default_value_t = 120.0)]
    pub timeout_s: f64,
    /// Print the whole result as JSON (with --wait).
    #[arg(long)]
    pub json: bool,
    /// The node's MotionGoal topic.
    #[arg(long, default_value = "/motion_goal_ex")]
    pub goal_topic: String,
    /// The node's MotionResult topic.
    #[arg(long, default_value = "/motion_result")]
    pub result_topic: String,
}

/// Runs `reindiffuse goal`.
pub fn run(args: Args) -> Result<()> {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?;
    let local = tokio::task::LocalSet::new();
    local.block_on(&rt, send(args))
}

fn qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::Wait(Duration::from_millis(500)))
        .history(History::KeepLast { depth: 10 })
}

// Over 120 lines: one exchange with the node (subscribe, publish, wait for the answer, print)
// whose DDS entities must live across all of it.
async fn send(args: Args) -> Result<()> {
    let domain = params::domain_from_env()?;
    let ctx = make_context(domain, params::localhost_only_from_env())?;
    let node_name = NodeName::new("/", &format!("reindiffuse_goal_{}", std::process::id()))
        .map_err(|e| anyhow::anyhow!("{e:?}"))?;
    let mut node = ctx
        .new_node(
            node_name.clone(),
            NodeOptions::new()
                .enable_rosout(false)
                .start_parameter_services(false),
        )
        .context("cannot create the ROS 2 node")?;
    let spinner = node.spinner()?;
    tokio::task::spawn_local(async move {
        let _ = spinner.spin().await;
    });
    let goal_id = args.goal_id.clone().unwrap_or_else(|| {
        let ms = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap_or_default()
            .as_millis();
        format!("cli-{}-{ms}", std::process::id())
    });
    let q = qos();
    // Subscribe to results before sending, so a fast answer is not missed.
    let t_result = topic::<MotionResult>(&ctx, &node_name, &args.result_topic, &q)?;
    let results = node.create_subscription::<MotionResult>(&t_result, Some(q.clone()))?;
    // A raw RustDDS writer: it can wait for the node's acknowledgement before we exit.
    let t_goal = topic::<MotionGoal>(&ctx, &node_name, &args.goal_topic, &q)?;
    let dds_pub = ctx.domain_participant().create_publisher(&(&q).into())?;
    let writer = dds_pub.create_datawriter_no_key_cdr::<MotionGoal>(&t_goal, None)?;

    let deadline = Instant::now() + Duration::from_secs_f64(args.match_timeout_s);
    let mut matched = 0;
    loop {
        while let Some(ev) = writer.try_recv_status() {
            if let rustdds::dds::statusevents::DataWriterStatus::PublicationMatched {
                current,
                ..
            } = ev
            {
                matched = current.count();
            }
        }
        if matched > 0 && (!args.wait || results.get_publisher_count(&node) > 0) {
            break;
        }
        if Instant::now() > deadline {
            bail!(
                "no motion_node found on {} / {} within {} s (domain {domain}; is it running, same ROS_DOMAIN_ID?)",
                args.goal_topic, args.result_topic, args.match_timeout_s
            );
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    let goal = MotionGoal {
        goal_id: goal_id.clone(),
        text: args.text.clone(),
        duration_s: args.duration_s,
        seed: args.seed,
        num_candidates: args.num_candidates,
        guidance: args.guidance,
    };
    writer
        .write(goal, None)
        .map_err(|e| anyhow::anyhow!("cannot send the goal: {e:?}"))?;
    let acked = tokio::time::timeout(
        Duration::from_secs(10),
        writer.async_wait_for_acknowledgments(),
    )
    .await;
    if !matches!(acked, Ok(Ok(true))) {
        bail!("motion_node did not acknowledge goal {goal_id} within 10 s");
    }
    eprintln!(
        "sent goal {goal_id} ({} {}) to {}",
        MotionGoal::PACKAGE,
        MotionGoal::NAME,
        args.goal_topic
    );
    if !args.wait {
        println!("{goal_id}");
        return Ok(());
    }
    let stream = results.async_stream();
    futures::pin_mut!(stream);
    let wait = async {
        while let Some(m) = stream.next().await {
            if let Ok((r, _)) = m {
                if r.goal_id == goal_id {
                    return Some(r);
                }
            }
        }
        None
    };
    let r = tokio::time::timeout(Duration::from_secs_f64(args.timeout_s), wait)
        .await
        .with_context(|| format!("no result for goal {goal_id} within {} s", args.timeout_s))?
        .context("result stream ended")?;
    if args.json {
        println!("{}", result_json(&r));
    } else {
        let p = &r.physics;
        println!(
            "goal {}: {} - {}",
            r.goal_id,
            MotionResult::status_name(r.status),
            r.status_message
        );
        println!("generator: {}", r.generator);
        println!(
            "trajectory: {} points x {} joints, {:.2} s",
            r.trajectory.points.len(),
            r.trajectory.joint_names.len(),
            r.trajectory
                .points
                .last()
                .map(|p| p.time_from_start.as_secs_f64())
                .unwrap_or(0.0)
        );
        println!(
            "physics ({}): skate {:.3}, float {:.4} m, penetrate {:.4} m, clip {:.4} m, passed {}, reward {:.3}",
            p.checker, p.skate_ratio, p.float_m, p.penetrate_m, p.clip_m, p.passed, p.reward
        );
        println!(
            "timings: queue {:.3} s, generate {:.3} s, retarget {:.3} s, check {:.3} s, total {:.3} s",
            r.timings.queue_s, r.timings.generate_s, r.timings.retarget_s, r.timings.check_s, r.timings.total_s
        );
    }
    match r.status {
        MotionResult::STATUS_OK => Ok(()),
        s => bail!(
            "goal {goal_id} ended {}: {}",
            MotionResult::status_name(s),
            r.status_message
        ),
    }
}

fn result_json(r: &MotionResult) -> String {
    serde_json::to_string(r).unwrap_or_default()
}
