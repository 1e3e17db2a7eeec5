//! The DDS side of `motion_node`: one ros2-client node on a tokio current-thread executor that
//! reads goals, answers REJECTED/BUSY at once, hands accepted goals to a worker thread through a
//! bounded queue, and publishes what comes back. Generation never runs on the executor thread.
//!
//! - this module: the DDS helpers, [`build_service`], [`run`] and `serve` (the entities and the
//!   select loop);
//! - `front` holds the select loop's handlers (`front::Front`: goals admitted, cancels in the
//!   queue, results published, diagnostics, playback, shutdown);
//! - [`worker`] holds the worker thread draining the job queue (a panic becomes a FAILED result);
//! - [`diagnostics`] holds the counters and the pure `/diagnostics` message builder;
//! - [`playback`] holds the `/joint_states` and `/tf` playback and its pure frame and message
//!   choice.
use super::action::{self, Endpoint, Request};
use super::clock::Clock;
use super::msgs::{
    DiagnosticArray, JointState, JointTrajectory, MotionGoal, MotionResult,
    MultiDofJointTrajectory, RosMsg, StringMsg, TfMessage, Time,
};
use super::params::{NodeParams, Reliability};
use super::service::{goal_from_text, MotionService, Outcome};
use crate::pipeline::{MotionSource, RapierChecker, StandInGenerator, TargetRetargeter, FPS};
use crate::robot::{Humanoid, Target};
use anyhow::{Context as _, Result};
use diagnostics::Pipeline;
use front::Front;
use futures::StreamExt;
use ros2_client::{
    qos::{Durability, History, WhenFull},
    Context, MessageTypeName, Name, Node, NodeName, NodeOptions, Publisher, QosProfile,
    Subscription,
};
use std::net::Ipv4Addr;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use worker::{Event, JobQueue, Shared, WorkerConfig};

pub mod diagnostics;
mod front;
pub mod playback;
pub mod worker;

/// Prints one ROS-style log line to stderr.
pub fn log(level: &str, node: &str, msg: impl std::fmt::Display) {
    let t = Time::now();
    eprintln!("[{level}] [{}.{:09}] [{node}]: {msg}", t.sec, t.nanosec);
}

/// The node's log: each line to stderr ([`log`]) and to `/rosout` (`rcl_interfaces/Log`,
/// under the logger name rcl gives the node: the namespace and name joined by dots, e.g.
/// `robot1.motion_node`).
pub struct Logger {
    node: String,
    logger_name: String,
    rosout: ros2_client::rosout::NodeLoggingHandle,
}

impl Logger {
    /// The logger of `node` (its `/rosout` writer is the node's).
    pub fn new(node: &Node, name: &str, namespace: &str) -> Logger {
        let ns = namespace.trim_matches('/').replace('/', ".");
        Logger {
            node: name.to_string(),
            logger_name: if ns.is_empty() {
                name.to_string()
            } else {
                format!("{ns}.{name}")
            },
            rosout: node.logging_handle(),
        }
    }

    /// Logs `msg` at `level` (`DEBUG`, `INFO`, `WARN`, `ERROR`, `FATAL`).
    pub fn log(&self, level: &str, msg: impl std::fmt::Display) {
        use ros2_client::log::LogLevel;
        use ros2_client::rosout::RosoutRaw;
        let msg = msg.to_string();
        log(level, &self.node, &msg);
        let l = match level {
            "DEBUG" => LogLevel::Debug,
            "WARN" => LogLevel::Warn,
            "ERROR" => LogLevel::Error,
            "FATAL" => LogLevel::Fatal,
            _ => LogLevel::Info,
        };
        let stamp = ros2_client::builtin_interfaces::Time::now();
        self.rosout.rosout_raw(
            stamp,
            l,
            &self.logger_name,
            &msg,
            file!(),
            "motion_node",
            line!(),
        );
    }
}

/// The QoS of goals, results and trajectories: reliable (or best-effort), keep-last depth.
pub fn topic_qos(params: &NodeParams) -> QosProfile {
    let q = QosProfile::publisher_default().history(History::KeepLast {
        depth: params.qos.depth as usize,
    });
    match params.qos.reliability {
        Reliability::Reliable => q.reliability_reliable(WhenFull::Wait(Duration::from_millis(200))),
        Reliability::BestEffort => q.reliability_best_effort(),
    }
}

/// A DDS context on `domain`, restricted to loopback when `localhost_only`.
pub fn make_context(domain: u16, localhost_only: bool) -> Result<Context> {
    let mut b = rustdds::DomainParticipantBuilder::new(domain);
    if localhost_only {
        b = b.with_only_networks([Ipv4Addr::LOCALHOST]);
    }
    let dp = b
        .build()
        .with_context(|| format!("cannot create a DDS participant on domain {domain}"))?;
    Context::from_domain_participant(dp).context("cannot create the ROS 2 context")
}

/// Creates a topic of message type `M` for `node`. Its DDS QoS also caps the samples a writer
/// keeps (ResourceLimits max_samples = the history depth): RustDDS 0.15 otherwise keeps up to 8192
/// samples of a reliable writer that has no matched reader, which grows memory by every result.
pub fn topic<M: RosMsg>(
    ctx: &Context,
    node_name: &NodeName,
    name: &str,
    qos: &QosProfile,
) -> Result<rustdds::Topic> {
    let n = Name::parse(name).map_err(|e| anyhow::anyhow!("bad topic name {name:?}: {e:?}"))?;
    let mut policies: rustdds::QosPolicies = qos.into();
    if let History::KeepLast { depth } = qos.history {
        let d = depth.max(1) as i32;
        let limits = rustdds::policy::ResourceLimits {
            max_samples: d,
            max_instances: 1,
            max_samples_per_instance: d,
        };
        policies = policies.modify_by(
            &rustdds::QosPolicyBuilder::new()
                .resource_limits(limits)
                .build(),
        );
    }
    ctx.domain_participant()
        .create_topic(
            n.to_dds_name("rt", node_name, ""),
            MessageTypeName::new(M::PACKAGE, M::NAME).dds_msg_type(),
            &policies,
            rustdds::TopicKind::NoKey,
        )
        .with_context(|| format!("cannot create topic {name}"))
}

/// Builds the motion pipeline the node runs: `robot::Target` retargeting (onto the humanoid of
/// `urdf_path`, or the robot of `robot_map`, at `output_rate_hz`) and the rapier check on the
/// humanoid, fed by the MDM checkpoint at `model_path` or, when that is empty, the labelled
/// stand-in generator.
pub fn build_service(params: &NodeParams) -> Result<MotionService> {
    let robots = load_robot(params)?;
    service_for(params, robots)
}

/// The context of a URDF that does not load as the humanoid.
fn not_the_humanoid(params: &NodeParams) -> String {
    format!(
        "the parameter urdf_path = {:?} must name the humanoid URDF (urdf/humanoid.urdf: a link per t2m joint)",
        params.urdf_path
    )
}

/// [`build_service`] on already loaded robots.
fn service_for(params: &NodeParams, robots: Robots) -> Result<MotionService> {
    let Robots {
        description,
        humanoid,
        target,
        target_label,
    } = robots;
    let source: Box<dyn MotionSource> = if params.model_path.is_empty() {
        Box::new(StandInGenerator {
            delay: Duration::from_secs_f64(params.stand_in.delay_s),
            // 0 (the model's steps) has no model here: MDM's 50.
            steps: if params.steps > 0 {
                params.steps as u32
            } else {
                crate::model::DEFAULT_SAMPLE_STEPS as u32
            },
        })
    } else {
        let device: crate::device::DeviceSpec = params
            .device
            .parse()
            .map_err(|e| anyhow::anyhow!("parameter device: {e}"))?;
        crate::device::set_cpu_threads(params.cpu_threads as usize);
        let t0 = Instant::now();
        let sampler = if params.sampler.is_empty() {
            None
        } else {
            Some(params.sampler.parse().context("parameter sampler")?)
        };
        let mdm = crate::pipeline::mdm::MdmSource::load(
            Path::new(&params.model_path),
            device,
            (params.steps > 0).then_some(params.steps as usize),
            sampler,
        )?;
        log(
            "INFO",
            &params.node_name,
            format!(
                "loaded {} on {} in {:.2} s",
                mdm.name(),
                mdm.device(),
                t0.elapsed().as_secs_f64()
            ),
        );
        Box::new(mdm)
    };
    let retargeter = TargetRetargeter::with_balance(
        target,
        params.output_rate(),
        target_label,
        params.balance_params(),
    )?;
    // A joint-mapped robot gets the dynamics check on what is published (the humanoid's URDF
    // is a skeleton's: no inertias, no sole geometry to check).
    let checker = match retargeter.target() {
        Target::Mapped(map) => RapierChecker::new(humanoid).with_dynamics(
            crate::robot::dynamics::DynamicsModel::from_map(map)
                .context("dynamics check of the robot_map robot")?,
            params.dynamics_params(),
            retargeter.balance_filtered(),
        ),
        Target::Humanoid(_) => RapierChecker::new(humanoid),
    };
    Ok(MotionService {
        source,
        retargeter: Box::new(retargeter),
        checker: Box::new(checker),
        gate: params.gate(),
        world_frame: params.world_frame.clone(),
        trajectory: params.trajectory_options(&description.root_link),
        clock: if params.use_sim_time {
            Clock::sim()
        } else {
            Clock::wall()
        },
        coverage_reject: params.coverage.reject,
    })
}

/// What the node publishes about the robot: the URDF text (latched on `/robot_description`) and,
/// from the robot parsed from that text (the [`Humanoid`] of `urdf_path`, or the URDF of the
/// `robot_map`), the robot name and the root link (the child frame of `/tf`).
#[derive(Debug, Clone)]
struct RobotDescription {
    urdf_xml: String,
    name: String,
    root_link: String,
}

/// The robots of the node: the humanoid (the physics gate's, and the target without a map) and
/// what motions are retargeted onto, with the description published for it.
#[derive(Debug)]
struct Robots {
    description: RobotDescription,
    humanoid: Arc<Humanoid>,
    target: Target,
    /// Where the target came from (the URDF or map file), for the retargeter's name.
    target_label: String,
}

/// Reads the URDF at `params.urdf_path` once and parses it as the humanoid, and loads the joint
/// map of `params.robot_map` when set; errors name the file.
fn load_robot(params: &NodeParams) -> Result<Robots> {
    let (humanoid_description, humanoid) = load_humanoid(params)?;
    let Some(map_path) = params.robot_map_path() else {
        return Ok(Robots {
            description: humanoid_description,
            target: Target::Humanoid((*humanoid).clone()),
            humanoid,
            target_label: params.urdf_path.clone(),
        });
    };
    let target = Target::load(None, Some(map_path)).with_context(|| {
        format!(
            "cannot load the robot map {} (parameter robot_map; a joint-map file such as urdf/g1.yaml)",
            map_path.display()
        )
    })?;
    let Target::Mapped(map) = &target else {
        unreachable!("Target::load with a map gives Target::Mapped")
    };
    let urdf_xml = std::fs::read_to_string(&map.urdf_path).with_context(|| {
        format!(
            "cannot read the URDF {} of the robot map {}",
            map.urdf_path.display(),
            map_path.display()
        )
    })?;
    let root_link = map
        .robot
        .links
        .first()
        .with_context(|| format!("URDF {} has no links", map.urdf_path.display()))?
        .name
        .clone();
    let description = RobotDescription {
        urdf_xml,
        name: map.robot.name.clone(),
        root_link,
    };
    Ok(Robots {
        description,
        humanoid,
        target_label: map_path.display().to_string(),
        target,
    })
}

/// The humanoid of `params.urdf_path` and its description.
fn load_humanoid(params: &NodeParams) -> Result<(RobotDescription, Arc<Humanoid>)> {
    let path = Path::new(&params.urdf_path);
    let urdf_xml = std::fs::read_to_string(path).with_context(|| {
        format!(
            "cannot read the robot URDF {} (set the parameter urdf_path to an existing URDF)",
            path.display()
        )
    })?;
    let humanoid = Humanoid::from_urdf_str(&urdf_xml)
        .with_context(|| format!("loading URDF {}", path.display()))
        .with_context(|| not_the_humanoid(params))?;
    let root_link = humanoid
        .links
        .first()
        .with_context(|| format!("URDF {} has no links", path.display()))?
        .name
        .clone();
    let robot = RobotDescription {
        urdf_xml,
        name: humanoid.name.clone(),
        root_link,
    };
    Ok((robot, Arc::new(humanoid)))
}

/// Runs the node until SIGINT/SIGTERM (or `stop` is set). Start-up errors (URDF, model, DDS)
/// come back as `Err` before any goal is read.
pub fn run(params: NodeParams, stop: Option<Arc<AtomicBool>>) -> Result<()> {
    let robots = load_robot(&params)?;
    let robot = robots.description.clone();
    let service = service_for(&params, robots)?;
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .context("cannot start the tokio runtime")?;
    let local = tokio::task::LocalSet::new();
    local.block_on(&rt, serve(params, robot, service, stop))
}

/// The node's topics: what it subscribes to and publishes (docs/ros.md's interface table).
struct Entities {
    sub_goal: Subscription<StringMsg>,
    sub_goal_ex: Subscription<MotionGoal>,
    /// What the select loop publishes on.
    out: front::Outputs,
    pub_desc: Publisher<StringMsg>,
    /// The robot's joint states (`topics.joint_states_in`) when `blend_s` > 0.
    sub_joint_states: Option<Subscription<JointState>>,
    /// The simulator's clock (`topics.clock`) with `use_sim_time`.
    sub_clock: Option<Subscription<super::msgs::Clock>>,
}

impl Entities {
    /// Creates every subscription and publisher of the node with its QoS: the goal and result
    /// topics with the `qos_*` parameters, `/robot_description` latched (transient local, depth
    /// 1), the diagnostics and playback streams keep-last 10.
    fn create(
        ctx: &Context,
        node: &mut Node,
        node_name: &NodeName,
        params: &NodeParams,
    ) -> Result<Entities> {
        let qos = topic_qos(params);
        let latched = QosProfile::publisher_default()
            .reliability_reliable(WhenFull::DEFAULT)
            .durability(Durability::TransientLocal)
            .history(History::KeepLast { depth: 1 });
        let stream_qos = QosProfile::publisher_default().history(History::KeepLast { depth: 10 });

        let t_goal = topic::<StringMsg>(ctx, node_name, &params.topics.goal, &qos)?;
        let t_goal_ex = topic::<MotionGoal>(ctx, node_name, &params.topics.goal_ex, &qos)?;
        let t_traj = topic::<JointTrajectory>(ctx, node_name, &params.topics.trajectory, &qos)?;
        let t_root_traj =
            topic::<MultiDofJointTrajectory>(ctx, node_name, &params.topics.root_trajectory, &qos)?;
        let t_result = topic::<MotionResult>(ctx, node_name, &params.topics.result, &qos)?;
        let t_diag =
            topic::<DiagnosticArray>(ctx, node_name, &params.topics.diagnostics, &stream_qos)?;
        let t_desc =
            topic::<StringMsg>(ctx, node_name, &params.topics.robot_description, &latched)?;
        let sub_goal = node.create_subscription::<StringMsg>(&t_goal, Some(qos.clone()))?;
        let sub_goal_ex = node.create_subscription::<MotionGoal>(&t_goal_ex, Some(qos.clone()))?;
        let pub_traj: Publisher<JointTrajectory> =
            node.create_publisher(&t_traj, Some(qos.clone()))?;
        let pub_root_traj: Publisher<MultiDofJointTrajectory> =
            node.create_publisher(&t_root_traj, Some(qos.clone()))?;
        let pub_result: Publisher<MotionResult> =
            node.create_publisher(&t_result, Some(qos.clone()))?;
        let pub_diag: Publisher<DiagnosticArray> =
            node.create_publisher(&t_diag, Some(stream_qos.clone()))?;
        let pub_desc: Publisher<StringMsg> =
            node.create_publisher(&t_desc, Some(latched.clone()))?;
        let playback_pubs = if params.playback {
            let t_js =
                topic::<JointState>(ctx, node_name, &params.topics.joint_states, &stream_qos)?;
            let t_tf = topic::<TfMessage>(ctx, node_name, &params.topics.tf, &stream_qos)?;
            Some((
                node.create_publisher::<JointState>(&t_js, Some(stream_qos.clone()))?,
                node.create_publisher::<TfMessage>(&t_tf, Some(stream_qos.clone()))?,
            ))
        } else {
            None
        };
        // Best effort (matches reliable and best-effort publishers), the last state only.
        let sub_joint_states = if params.blend_s > 0.0 {
            let state_qos = QosProfile::publisher_default()
                .history(History::KeepLast { depth: 1 })
                .reliability_best_effort();
            let t =
                topic::<JointState>(ctx, node_name, &params.topics.joint_states_in, &state_qos)?;
            Some(node.create_subscription::<JointState>(&t, Some(state_qos))?)
        } else {
            None
        };
        // Best effort and the last message, as rclcpp's `ClockQoS` (matches both kinds of writer).
        let sub_clock = if params.use_sim_time {
            let clock_qos = QosProfile::publisher_default()
                .history(History::KeepLast { depth: 1 })
                .reliability_best_effort();
            let t = topic::<super::msgs::Clock>(ctx, node_name, &params.topics.clock, &clock_qos)?;
            Some(node.create_subscription::<super::msgs::Clock>(&t, Some(clock_qos))?)
        } else {
            None
        };
        Ok(Entities {
            sub_clock,
            sub_goal,
            sub_goal_ex,
            out: front::Outputs {
                traj: pub_traj,
                root_traj: pub_root_traj,
                result: pub_result,
                diag: pub_diag,
                playback: playback_pubs,
            },
            pub_desc,
            sub_joint_states,
        })
    }
}

/// The DDS context (on `domain`, loopback only with `localhost`) and the node, its parameters
/// declared read-only for `ros2 param list/get` (ros2-client's parameter services): the pipeline
/// is built from them once at start-up.
fn create_node(
    params: &NodeParams,
    domain: u16,
    localhost: bool,
) -> Result<(Context, NodeName, Node)> {
    let ctx = make_context(domain, localhost)?;
    let node_name = NodeName::new(&params.namespace, &params.node_name)
        .map_err(|e| anyhow::anyhow!("bad node name: {e:?}"))?;
    let values = params.values();
    let options = values.iter().fold(
        NodeOptions::new()
            .enable_rosout(true)
            .start_parameter_services(true)
            .parameter_service_mapping(params.service_mapping),
        |o, (n, v)| o.declare_parameter(n, v.clone()),
    );
    // ros2-client also validates the declared values at creation: only those pass.
    let options = options.parameter_validator(Box::new(move |name, value| {
        if values.iter().any(|(n, v)| *n == name && v == value) {
            return Ok(());
        }
        Err(format!(
            "{name} is read at start-up: restart motion_node with -p {name}:=VALUE"
        ))
    }));
    let node = ctx
        .new_node(node_name.clone(), options)
        .context("cannot create the ROS 2 node")?;
    Ok((ctx, node_name, node))
}

/// Logs the node's start: its domain (loopback only with `localhost`), generator, retargeter,
/// checker, robot and queue.
fn log_ready(
    logger: &Logger,
    params: &NodeParams,
    domain: u16,
    localhost: bool,
    pipeline: &Pipeline,
    robot: &RobotDescription,
    joints: usize,
) {
    logger.log(
        "INFO",
        format!(
            "ready on domain {domain}{}: generator: {}; {}; {}; robot {} ({joints} joints); queue \
             {}; services for {} clients",
            if localhost { " (localhost only)" } else { "" },
            pipeline.generator,
            pipeline.retargeter,
            pipeline.checker,
            robot.name,
            params.queue_size,
            super::mapping::name(params.service_mapping)
        ),
    );
}

/// The select loop's timers and signals.
struct Timers {
    /// `/diagnostics`, every `diagnostics_period_s`.
    diag: tokio::time::Interval,
    /// The playback's frames, at the output rate (late ticks skipped).
    play: tokio::time::Interval,
    /// The check of `serve`'s stop flag (tests and embedders), every 100 ms.
    stop: tokio::time::Interval,
    /// The action server's poll ([`action::POLL_PERIOD`]).
    action: tokio::time::Interval,
    sigterm: tokio::signal::unix::Signal,
    sigint: tokio::signal::unix::Signal,
}

impl Timers {
    fn new(params: &NodeParams) -> Result<Timers> {
        use tokio::signal::unix::{signal, SignalKind};
        use tokio::time::{interval, MissedTickBehavior};
        let play_rate = params.output_rate().unwrap_or(FPS as f64);
        let mut play = interval(Duration::from_secs_f64(1.0 / play_rate));
        play.set_missed_tick_behavior(MissedTickBehavior::Skip);
        let mut action = interval(action::POLL_PERIOD);
        action.set_missed_tick_behavior(MissedTickBehavior::Delay);
        Ok(Timers {
            diag: interval(Duration::from_secs_f64(params.diagnostics_period_s)),
            play,
            stop: interval(Duration::from_millis(100)),
            action,
            sigterm: signal(SignalKind::terminate())?,
            sigint: signal(SignalKind::interrupt())?,
        })
    }
}

/// Runs the node until its worker ends (after SIGINT, SIGTERM or `stop`).
// Over 120 lines: the start-up in its order (node, entities, action server, worker, front) and
// the select loop, one arm per event source; each arm's work is one `Front` method (front.rs).
async fn serve(
    params: NodeParams,
    robot: RobotDescription,
    service: MotionService,
    stop: Option<Arc<AtomicBool>>,
) -> Result<()> {
    let name = params.node_name.clone();
    let domain = params.effective_domain_id()?;
    let localhost = params.effective_localhost_only();
    let (ctx, node_name, mut node) = create_node(&params, domain, localhost)?;
    let logger = Logger::new(&node, &params.node_name, &params.namespace);
    let spinner = node.spinner().context("cannot create the node spinner")?;
    tokio::task::spawn_local(async move {
        if let Err(e) = spinner.spin().await {
            log("ERROR", "motion_node", format!("spinner stopped: {e:?}"));
        }
    });

    let Entities {
        sub_goal,
        sub_goal_ex,
        out,
        pub_desc,
        sub_joint_states,
        sub_clock,
    } = Entities::create(&ctx, &mut node, &node_name, &params)?;
    let mut endpoint = Endpoint::create(
        &mut node,
        &params.actions.generate_motion,
        params.service_mapping,
    )?;
    pub_desc
        .publish(StringMsg {
            data: robot.urdf_xml.clone(),
        })
        .map_err(|e| anyhow::anyhow!("cannot publish the robot description: {e:?}"))?;

    let pipeline = Pipeline::of(&name, &service);
    let generator = pipeline.generator.clone();
    let service_joint_names = service.retargeter.joint_names().to_vec();
    let clock = service.clock.clone();
    log_ready(
        &logger,
        &params,
        domain,
        localhost,
        &pipeline,
        &robot,
        service_joint_names.len(),
    );

    // Worker thread: owns the pipeline, drains the bounded queue.
    let queue = JobQueue::new(params.queue_size as usize);
    let (out_tx, mut out_rx) = tokio::sync::mpsc::unbounded_channel::<Event>();
    let config = WorkerConfig {
        publish_failed: params.gate.publish_failed,
        world_frame: params.world_frame.clone(),
        clock: clock.clone(),
    };
    let shared = Shared::default();
    let worker = worker::spawn(service, queue.clone(), out_tx, shared.clone(), config)?;
    let Shared {
        in_progress,
        shutting_down,
    } = shared;

    let mut front = Front::new(
        &params,
        &logger,
        clock.clone(),
        generator,
        out,
        queue,
        shutting_down,
        service_joint_names,
    );
    let goal_stream = sub_goal.async_stream();
    let goal_ex_stream = sub_goal_ex.async_stream();
    let js_stream = match &sub_joint_states {
        Some(s) => s.async_stream().left_stream(),
        None => futures::stream::pending().right_stream(),
    };
    let clock_stream = match &sub_clock {
        Some(s) => s.async_stream().left_stream(),
        None => futures::stream::pending().right_stream(),
    };
    futures::pin_mut!(goal_stream, goal_ex_stream, js_stream, clock_stream);
    let mut t = Timers::new(&params)?;
    let stop_asked = || stop.as_ref().is_some_and(|s| s.load(Ordering::SeqCst));

    // The select loop: each event goes to one `Front` method (front.rs).
    loop {
        tokio::select! {
            Some(m) = goal_stream.next(), if front.accepting() => match m {
                Ok((s, _)) => front.on_goal(goal_from_text(&s.data, &params)),
                Err(e) => logger.log("WARN", format!("undecodable /motion_goal sample: {e:?}")),
            },
            Some(m) = goal_ex_stream.next(), if front.accepting() => match m {
                Ok((g, _)) => front.on_goal(g),
                Err(e) => logger.log("WARN", format!("undecodable MotionGoal sample: {e:?}")),
            },
            Some(m) = clock_stream.next() => match m {
                Ok((c, _)) => clock.set(c.clock),
                Err(e) => logger.log("WARN", format!("undecodable Clock sample: {e:?}")),
            },
            Some(m) = js_stream.next() => match m {
                Ok((js, _)) => front.set_joint_state(js),
                Err(e) => logger.log("WARN", format!("undecodable JointState sample: {e:?}")),
            },
            _ = t.action.tick() => {
                for r in endpoint.poll(|m| logger.log("WARN", m)) {
                    match r {
                        Request::Goal(req, sg) => front.on_action_goal(&mut endpoint, req, sg),
                        Request::Canceled(ids) => front.on_cancel(&mut endpoint, ids),
                    }
                }
            },
            ev = out_rx.recv() => match ev {
                None => break,
                Some(Event::Started(id)) => front.on_started(&mut endpoint, &id),
                Some(Event::Progress(id, p)) => endpoint.feedback(&id, action::feedback(&p)),
                Some(Event::Done(done)) => front.on_done(&mut endpoint, *done),
            },
            _ = t.diag.tick() => front.publish_diagnostics(&pipeline, &in_progress),
            _ = t.play.tick(), if front.plays_back() => front.play_frame(&robot.root_link),
            _ = t.sigint.recv(), if front.accepting() => {
                logger.log("INFO", "SIGINT: finishing the goal in progress, failing queued ones, then exiting");
                front.begin_shutdown();
            },
            _ = t.sigterm.recv(), if front.accepting() => {
                logger.log("INFO", "SIGTERM: finishing the goal in progress, failing queued ones, then exiting");
                front.begin_shutdown();
            },
            _ = t.stop.tick(), if front.accepting() && stop_asked() => front.begin_shutdown(),
        }
    }
    let _ = worker.join();
    let stats = &front.stats;
    logger.log(
        "INFO",
        format!(
            "shut down: {} goals, {} ok, {} gate-failed, {} rejected, {} busy, {} failed",
            stats.received, stats.ok, stats.gate_failed, stats.rejected, stats.busy, stats.failed
        ),
    );
    // Stopping the node here (on this thread) lets RustDDS announce that we leave.
    node.stop_spinner();
    Ok(())
}

/// Applies `blend_s` to a trajectory about to be published: the blend from `state`
/// ([`super::blend::blend_from_state`]) on the result's trajectory and root poses and on the
/// root trajectory, or, without a state yet, none. The returned note (also appended to the
/// result's `status_message`) says which.
fn blend_outcome(outcome: &mut Outcome, state: Option<&JointState>, params: &NodeParams) -> String {
    let topic = &params.topics.joint_states_in;
    let note = match state {
        None => format!("no blend: no JointState received yet on {topic}"),
        Some(state) => {
            let r = &mut outcome.result;
            let blended = super::blend::blend_from_state(
                &mut r.trajectory,
                &mut outcome.root_trajectory,
                &mut r.root_poses,
                state,
                params.blend_s,
            );
            if blended {
                format!("blended from {topic} over {} s", params.blend_s)
            } else {
                "no blend: empty trajectory".to_string()
            }
        }
    };
    let m = &mut outcome.result.status_message;
    *m = format!("{m}; {note}");
    note
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Replaces the test of the removed `source::RobotModel`: the robot name, root link and
    /// movable joints come from the one `Humanoid` parse, and agree with `urdf_rs` on the file.
    #[test]
    fn robot_description_comes_from_the_humanoid() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(crate::robot::URDF_PATH);
        let params = NodeParams {
            urdf_path: path.display().to_string(),
            ..NodeParams::default()
        };
        let Robots {
            description: robot,
            humanoid,
            ..
        } = load_robot(&params).unwrap();
        assert_eq!(robot.urdf_xml, std::fs::read_to_string(&path).unwrap());
        let urdf = urdf_rs::read_from_string(&robot.urdf_xml).unwrap();
        assert_eq!(robot.name, urdf.name);
        let children: Vec<&str> = urdf.joints.iter().map(|j| j.child.link.as_str()).collect();
        let roots: Vec<&str> = urdf
            .links
            .iter()
            .map(|l| l.name.as_str())
            .filter(|l| !children.contains(l))
            .collect();
        assert_eq!(roots, [robot.root_link.as_str()]);
        let movable: Vec<String> = urdf
            .joints
            .iter()
            .filter(|j| !matches!(j.joint_type, urdf_rs::JointType::Fixed))
            .map(|j| j.name.clone())
            .collect();
        assert!(!movable.is_empty());
        assert_eq!(humanoid.joint_names, movable);
    }

    #[test]
    fn a_missing_urdf_is_an_error_naming_the_file() {
        let params = NodeParams {
            urdf_path: "/nonexistent/humanoid.urdf".into(),
            ..NodeParams::default()
        };
        let e = format!("{:#}", load_robot(&params).unwrap_err());
        assert!(
            e.contains("cannot read the robot URDF /nonexistent/humanoid.urdf"),
            "{e}"
        );
    }

    fn g1_params() -> NodeParams {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR"));
        NodeParams {
            urdf_path: dir.join(crate::robot::URDF_PATH).display().to_string(),
            robot_map: dir.join("urdf/g1.yaml").display().to_string(),
            output_rate_hz: 50.0,
            model_path: String::new(),
            ..NodeParams::default()
        }
    }

    /// With `robot_map`, the description, joints and root link are the map's robot's, the
    /// trajectories are at `output_rate_hz`, and the gate still checks the humanoid.
    #[test]
    fn a_robot_map_retargets_onto_its_robot_at_the_output_rate() {
        let params = g1_params();
        let robots = load_robot(&params).unwrap();
        let d = &robots.description;
        assert!(d.urdf_xml.contains("g1_29dof_rev_1_0"));
        assert_eq!(d.name, "g1_29dof_rev_1_0");
        assert_eq!(d.root_link, "pelvis");
        let Target::Mapped(map) = &robots.target else {
            panic!("not the mapped robot")
        };
        assert_eq!(d.urdf_xml, std::fs::read_to_string(&map.urdf_path).unwrap());
        let humanoid_joints = robots.humanoid.joint_names.clone();
        let mut service = service_for(&params, robots).unwrap();
        let names = service.retargeter.joint_names().to_vec();
        assert_eq!(names.len(), 29);
        assert_eq!(names[0], "left_hip_pitch_joint");
        let goal = crate::pipeline::Goal {
            goal_id: "g1".into(),
            text: "a person walks forward".into(),
            duration_s: 1.0,
            seed: 1,
            num_candidates: 1,
            guidance: 2.5,
        };
        let o = service.process(&goal, Instant::now(), true);
        let r = &o.result;
        assert!(
            r.status == MotionResult::STATUS_OK || r.status == MotionResult::STATUS_GATE_FAILED,
            "{}",
            r.status_message
        );
        assert_eq!(r.trajectory.joint_names, names);
        assert_ne!(r.trajectory.joint_names, humanoid_joints);
        // 20 frames at 20 fps span 0.95 s: 48 points 0.02 s apart.
        let p = &r.trajectory.points;
        assert_eq!(p.len(), 48);
        assert_eq!(r.root_poses.len(), 48);
        for (i, pt) in p.iter().enumerate() {
            assert!((pt.time_from_start.as_secs_f64() - i as f64 * 0.02).abs() < 1e-6);
            assert_eq!((pt.positions.len(), pt.velocities.len()), (29, 29));
        }
        assert!(r.physics.rapier_checked, "{:?}", r.physics);
        if r.status == MotionResult::STATUS_OK {
            assert!(
                r.status_message.contains("48 frames at 50 fps"),
                "{}",
                r.status_message
            );
        }
    }

    #[test]
    fn a_bad_robot_map_is_an_error_naming_the_file() {
        let params = NodeParams {
            robot_map: "/nonexistent/robot.yaml".into(),
            ..g1_params()
        };
        let e = format!("{:#}", load_robot(&params).unwrap_err());
        assert!(
            e.contains("cannot load the robot map /nonexistent/robot.yaml (parameter robot_map"),
            "{e}"
        );
    }
}
