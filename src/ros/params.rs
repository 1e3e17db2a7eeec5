//! The node's parameters, read as ROS 2 reads them: defaults, then `--params-file FILE` (the
//! `node_name: ros__parameters: {...}` format, also `/**` and `/node_name`), then `-p key:=value`.
//! Nested YAML maps become dotted names (`gate: {max_skate_ratio: 0.1}` = `gate.max_skate_ratio`).
//! An unknown name or a value of the wrong type or range stops start-up with a message naming the
//! parameter (and the file).
use crate::pipeline::{Gate, DEFAULT_NUM_CANDIDATES};
use crate::robot::balance::BalanceParams;
use crate::robot::dynamics::{
    DynamicsParams, Thresholds, ALLOWED_FRAME_FRACTION, DEFAULT_FRICTION_MU, MAX_EFFORT_RATIO,
    MAX_RESIDUAL_FRACTION, MAX_ZMP_OUTSIDE_M,
};
use anyhow::{bail, Context, Result};
use declare::{
    declare_params, Bool, Device, Float, Frame, Int, OneOf, Rate, SamplerName, Text, ToParameter,
    Topic,
};
use serde_yaml_ng::Value;
use std::path::{Path, PathBuf};

pub mod declare;

/// Longest goal text accepted, characters.
pub const MAX_TEXT_CHARS: usize = 1000;
/// Longest motion, seconds: MDM's 196 frames at 20 fps.
pub const MAX_DURATION_S: f32 = 9.8;

/// Highest `output_rate_hz`, Hz.
pub const MAX_OUTPUT_RATE_HZ: f64 = 1000.0;

/// Longest `trajectory_lead_s`, seconds.
pub const MAX_TRAJECTORY_LEAD_S: f64 = 60.0;

/// Reliability of the node's topics.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reliability {
    /// Resent until acknowledged (keep-last `qos.depth`).
    Reliable,
    /// Sent once.
    BestEffort,
}

/// The words of `qos.reliability`.
const RELIABILITY: OneOf<Reliability> = OneOf(&[
    ("reliable", Reliability::Reliable),
    ("best_effort", Reliability::BestEffort),
]);

impl ToParameter for Reliability {
    fn to_parameter(&self) -> ros2_client::ParameterValue {
        ros2_client::ParameterValue::String(RELIABILITY.word(*self).into())
    }
}

/// The words of `service_mapping` ([`super::mapping`]).
const SERVICE_MAPPING: OneOf<ros2_client::ServiceMapping> = OneOf(&[
    (
        super::mapping::FASTDDS,
        ros2_client::ServiceMapping::Enhanced,
    ),
    (
        super::mapping::CYCLONEDDS,
        ros2_client::ServiceMapping::Cyclone,
    ),
]);

impl ToParameter for ros2_client::ServiceMapping {
    fn to_parameter(&self) -> ros2_client::ParameterValue {
        ros2_client::ParameterValue::String(super::mapping::name(*self).into())
    }
}

// The one declaration of every parameter: its field (and doc comment, which is also its line in
// docs/ros.md's table), its default, and the kind that parses and range-checks it. Names, defaults
// and ranges are the node's contract (params files in params/, `-p name:=value`). A group
// (`gate: GateParams { ... }`) is the parameters `gate.*`.
declare_params! {
    /// Every parameter of `motion_node` (`params/motion_node.yaml` lists each with its default,
    /// docs/ros.md's parameter table is generated from these doc comments).
    pub struct NodeParams {
        names {
            /// The node's name (`-r __node:=NAME`); chooses the section of a params file.
            node_name: String = "motion_node";
            /// The node's namespace (`-r __ns:=/NS`); relative topic names resolve under it.
            namespace: String = "/";
        }
        params {
            /// Model checkpoint directory (model.safetensors, config.json, Mean.npy, Std.npy),
            /// loaded at start-up; `''` runs the labelled stand-in generator instead.
            model_path: String = "models/default", Text;
            /// libtorch device (`auto`: the first GPU libtorch sees, else the CPU).
            device: String = "auto", Device;
            /// libtorch CPU threads (0: libtorch's default, one per core).
            cpu_threads: i64 = 1, Int(0, 1024);
            /// Diffusion sampling steps (at most the checkpoint's `diffusion_steps`); 0: the
            /// checkpoint's `sample_steps` (config.json; 50 for models without one).
            steps: i64 = 0, Int(0, 1000);
            /// The sampler; `''`: the checkpoint's `sampler` (config.json; ancestral for models
            /// without one). docs/results.md "Quality against sampling steps" measures them.
            sampler: String = "", SamplerName;
            /// Classifier-free guidance scale for goals that set none; 0: the model's
            /// `guidance_param`.
            guidance: f64 = 0.0, Float(0.0, 100.0);
            /// Candidates generated per goal, as one batch; the first that passes the gate is
            /// sent, else the best.
            num_candidates: i64 = DEFAULT_NUM_CANDIDATES as i64, Int(1, 64);
            /// Length of the motions asked for by plain-text goals, seconds.
            default_duration_s: f64 = 4.0, Float(0.05, MAX_DURATION_S as f64);
            /// Friction coefficient between sole and floor, for the dynamics check and the balance
            /// filter.
            friction_mu: f64 = DEFAULT_FRICTION_MU, Float(0.01, 10.0);
            /// With `robot_map`, publish the balance filter's trajectory (`robot::balance`);
            /// `false`, or the humanoid: the plain retarget.
            balance_filter: bool = true, Bool;
            /// The balance filter's re-targeting passes (`BalanceParams::passes`).
            balance_passes: i64 = 3, Int(0, 20);
            /// Goals waiting for the generator at most; more get a BUSY result.
            queue_size: i64 = 4, Int(1, 10_000);
            /// The humanoid URDF: the physics gate checks every candidate on it and, without
            /// `robot_map`, it is the robot.
            urdf_path: String = "urdf/humanoid.urdf", Text;
            /// A joint-map file (`urdf/g1.yaml`): retarget onto that robot instead of the humanoid
            /// of `urdf_path` (which the physics gate keeps checking). `''`: the humanoid.
            robot_map: String = "", Text;
            /// Rate of the published trajectories and the playback, Hz; 0: the motion's own
            /// 20 fps.
            output_rate_hz: f64 = 0.0, Rate(MAX_OUTPUT_RATE_HZ);
            /// Frame of the root poses, the joint trajectories' headers and the `/tf` parent.
            world_frame: String = "world", Frame;
            /// `header.frame_id` of the root trajectory: the odometry frame (REP 105).
            odom_frame: String = "odom", Frame;
            /// `header.stamp` of the trajectories: 0 stamps them 0 ("start on receipt"); > 0:
            /// the time of publishing plus this, seconds.
            trajectory_lead_s: f64 = 0.0, Float(0.0, MAX_TRAJECTORY_LEAD_S);
            /// Fill the trajectories' accelerations (central differences of the velocities).
            trajectory_accelerations: bool = false, Bool;
            /// Blend from the robot's last `topics.joint_states_in` message into each motion over
            /// this many seconds (0: off); see `ros::blend`.
            blend_s: f64 = 0.0, Float(0.0, super::blend::MAX_BLEND_S);
            /// Replay each new trajectory in real time on `topics.joint_states` and `topics.tf`.
            playback: bool = false, Bool;
            /// Period of the diagnostics, seconds.
            diagnostics_period_s: f64 = 1.0, Float(0.05, 3600.0);
            /// The request/reply mapping of the action's and the parameter services: `fastdds`
            /// (rmw_fastrtps_cpp clients) or `cyclonedds` (rmw_cyclonedds_cpp clients, e.g.
            /// Unitree's `unitree_ros2`); one node serves one kind ([`super::mapping`]).
            service_mapping: ros2_client::ServiceMapping = ros2_client::ServiceMapping::Enhanced, SERVICE_MAPPING;
            /// DDS domain; -1: `ROS_DOMAIN_ID` from the environment, else 0.
            domain_id: i64 = -1, Int(-1, 232);
            /// Discovery on loopback only; also on with `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`
            /// or `ROS_LOCALHOST_ONLY=1`.
            localhost_only: bool = false, Bool;
            /// Stamp with the time of the last `topics.clock` message (`rosgraph_msgs/Clock`)
            /// instead of the wall clock.
            use_sim_time: bool = false, Bool;
        }
        groups {
            /// The physics gate (`gate.*`): a candidate passes when every metric is within these.
            /// The joint metrics are `eval::physical`'s, per frame. The defaults are
            /// `pipeline::Gate::DEFAULT`'s (f32 there; a test keeps the two equal).
            gate: GateParams {
                /// Largest foot-skate ratio (share of contact frames whose foot slides).
                max_skate_ratio: f64 = 0.2, Float(0.0, 1.0);
                /// Largest floating of the lowest joint above the floor, metres per frame.
                max_float_m: f64 = 0.05, Float(0.0, 10.0);
                /// Largest ground penetration of the joints, metres per frame.
                max_penetrate_m: f64 = 0.05, Float(0.0, 10.0);
                /// Largest ground clipping of the joints, metres per frame.
                max_clip_m: f64 = 0.02, Float(0.0, 10.0);
                /// Deepest robot link in the rapier ground, metres.
                max_rapier_penetration_m: f64 = 0.05, Float(0.0, 10.0);
                /// Also publish the trajectory when no candidate passed (the result always says).
                publish_failed: bool = false, Bool;
                /// Also fail a candidate the robot dynamics check finds infeasible (`robot_map`
                /// robots only); off: reported, never gated.
                dynamics: bool = Gate::DEFAULT.dynamics, Bool;
            }
            /// Prompt coverage (`coverage.*`, `eval::coverage`), with a checkpoint that ships a
            /// caption index (`captions.json`, `captions.npy`): every goal's nearest training
            /// captions and, after sampling, whether the motion shows the family they name.
            coverage: CoverageParams {
                /// Fail an uncovered goal with the reason before sampling it (the node keeps
                /// serving); `false`: serve it and log a warning with the reason.
                reject: bool = false, Bool;
            }
            /// The robot dynamics check's thresholds (`dynamics.*`, `robot::dynamics::Thresholds`).
            dynamics: DynamicsThresholdParams {
                /// A contact frame's zero-moment point farther than this outside the support
                /// polygon counts against the motion, metres.
                max_zmp_outside_m: f64 = MAX_ZMP_OUTSIDE_M, Float(0.0, 1.0);
                /// A frame whose residual force (what no foot contact explains) is over this
                /// fraction of m g counts against the motion.
                max_residual_fraction: f64 = MAX_RESIDUAL_FRACTION, Float(0.0, 10.0);
                /// A frame with a joint torque over this multiple of its URDF effort limit counts
                /// against the motion.
                max_effort_ratio: f64 = MAX_EFFORT_RATIO, Float(0.0, 100.0);
                /// The motion is feasible when each kind of violation is on at most this fraction
                /// of frames.
                allowed_frame_fraction: f64 = ALLOWED_FRAME_FRACTION, Float(0.0, 1.0);
            }
            /// The topic names (`topics.*`). Relative names (the node's topics, as
            /// robot_state_publisher's) resolve under the namespace; `/diagnostics`, `/tf` and
            /// `/clock` are global, as in ROS 2.
            topics: TopicParams {
                /// Plain-text goals (`std_msgs/String`), in.
                goal: String = "motion_goal", Topic;
                /// Goals with id, duration, seed, candidates, guidance (`MotionGoal`), in.
                goal_ex: String = "motion_goal_ex", Topic;
                /// The motion's joints (`trajectory_msgs/JointTrajectory`), out.
                trajectory: String = "motion_trajectory", Topic;
                /// The root link's poses (`trajectory_msgs/MultiDOFJointTrajectory`) in
                /// `odom_frame`, out.
                root_trajectory: String = "motion_root_trajectory", Topic;
                /// One `MotionResult` per goal, out.
                result: String = "motion_result", Topic;
                /// `diagnostic_msgs/DiagnosticArray` every `diagnostics_period_s`, out.
                diagnostics: String = "/diagnostics", Topic;
                /// The robot's URDF text (latched), out.
                robot_description: String = "robot_description", Topic;
                /// The playback's joint states, out with `playback`.
                joint_states: String = "joint_states", Topic;
                /// The playback's transforms, out with `playback`.
                tf: String = "/tf", Topic;
                /// The robot's joint states, read when `blend_s` > 0; may be the same name as
                /// `topics.joint_states` unless the playback is on too.
                joint_states_in: String = "joint_states", Topic;
                /// The simulator's clock (`rosgraph_msgs/Clock`), read with `use_sim_time`.
                clock: String = "/clock", Topic;
            }
            /// The action names (`actions.*`).
            actions: ActionParams {
                /// The action `reindiffuse_msgs/action/GenerateMotion`: goals with feedback and
                /// cancel.
                generate_motion: String = "generate_motion", Topic;
            }
            /// The QoS of the goal readers and result writers (`qos.*`).
            qos: QosParams {
                /// Whether samples are resent until acknowledged (`reliable`) or sent once.
                reliability: Reliability = Reliability::Reliable, RELIABILITY;
                /// Keep-last history depth.
                depth: i64 = 10, Int(1, 10_000);
            }
            /// The stand-in generator (`stand_in.*`), used when `model_path` is `''`.
            stand_in: StandInParams {
                /// Seconds the stand-in generator sleeps per candidate, to mimic a model's latency.
                delay_s: f64 = 0.0, Float(0.0, 60.0);
            }
        }
    }
}

/// The line before docs/ros.md's generated parameter table.
pub const DOCS_TABLE_BEGIN: &str =
    "<!-- parameter table: generated from src/ros/params.rs (REINDIFFUSE_BLESS=1 cargo test --lib ros::params) -->";
/// The line after it.
pub const DOCS_TABLE_END: &str = "<!-- end of parameter table -->";

/// The pair of topic parameters that may share a name: the robot's joint states in and the
/// playback's out (both `/joint_states` by default; `validate` refuses it with the playback on).
const SHARED_TOPICS: [&str; 2] = ["topics.joint_states_in", "topics.joint_states"];

/// What the command line asked for besides parameters.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LaunchArgs {
    /// `--params-file FILE`s, in order.
    pub params_files: Vec<PathBuf>,
    /// `(name, value text)` from `-p name:=value`, in order.
    pub overrides: Vec<(String, String)>,
    /// `(from, to)` from `-r from:=to` / `--remap from:=to` for names (not `__node`/`__ns`), in
    /// order; `from` may carry a `node_name:` prefix.
    pub remaps: Vec<(String, String)>,
    /// `-h` / `--help` was given.
    pub help: bool,
}

/// Parses `motion_node [--help] [--ros-args (--params-file FILE | -p k:=v | -r __node:=N |
/// -r __ns:=NS | -r [node:]from:=to | --log-level L)... [--]]`.
pub fn parse_command_line(args: &[String]) -> Result<LaunchArgs> {
    let mut out = LaunchArgs::default();
    let mut in_ros = false;
    let mut i = 0;
    let need = |i: usize, flag: &str| -> Result<String> {
        args.get(i + 1)
            .cloned()
            .with_context(|| format!("{flag} needs a value"))
    };
    while i < args.len() {
        let a = args[i].as_str();
        if !in_ros {
            match a {
                "--ros-args" => in_ros = true,
                "-h" | "--help" => out.help = true,
                other => bail!(
                    "unexpected argument {other:?}: parameters go after --ros-args (see --help)"
                ),
            }
            i += 1;
            continue;
        }
        match a {
            "--" => in_ros = false,
            "--ros-args" => {}
            "--params-file" => {
                out.params_files.push(PathBuf::from(need(i, a)?));
                i += 1;
            }
            "-p" | "--param" => {
                let kv = need(i, a)?;
                let (k, v) = kv
                    .split_once(":=")
                    .with_context(|| format!("{a} {kv:?}: expected name:=value"))?;
                out.overrides.push((k.trim().to_string(), v.to_string()));
                i += 1;
            }
            "-r" | "--remap" => {
                let kv = need(i, a)?;
                let (k, v) = kv
                    .split_once(":=")
                    .with_context(|| format!("{a} {kv:?}: expected from:=to"))?;
                // `node_name:__ns:=...` and the like apply only to that node.
                let (node, key) = match k.split_once(':') {
                    Some((n, key)) => (Some(n), key),
                    None => (None, k),
                };
                match key {
                    "__node" | "__name" | "__ns" => {
                        if node.is_some() {
                            bail!("{a} {kv:?}: a node prefix on {key} is not supported");
                        }
                        let key = if key == "__ns" { "__ns" } else { "__node" };
                        out.overrides.push((key.into(), v.into()))
                    }
                    k if k.starts_with("__") => {
                        bail!("{a} {kv:?}: only __node, __name and __ns are supported")
                    }
                    _ => out.remaps.push((k.to_string(), v.to_string())),
                }
                i += 1;
            }
            "--log-level" => i += 1,
            other => bail!("unknown ROS argument {other:?} (supported: --params-file, -p, -r from:=to, --log-level)"),
        }
        i += 1;
    }
    Ok(out)
}

impl NodeParams {
    /// The candidate gate of the `gate.*` parameters.
    pub fn gate(&self) -> Gate {
        Gate {
            max_skate_ratio: self.gate.max_skate_ratio as f32,
            max_float_m: self.gate.max_float_m as f32,
            max_penetrate_m: self.gate.max_penetrate_m as f32,
            max_clip_m: self.gate.max_clip_m as f32,
            max_rapier_penetration_m: self.gate.max_rapier_penetration_m as f32,
            dynamics: self.gate.dynamics,
        }
    }

    /// The robot dynamics check's parameters: `friction_mu` and the `dynamics.*` thresholds.
    pub fn dynamics_params(&self) -> DynamicsParams {
        DynamicsParams {
            friction_mu: self.friction_mu,
            thresholds: Thresholds {
                max_residual_fraction: self.dynamics.max_residual_fraction,
                max_zmp_outside_m: self.dynamics.max_zmp_outside_m,
                max_effort_ratio: self.dynamics.max_effort_ratio,
                allowed_frame_fraction: self.dynamics.allowed_frame_fraction,
            },
            ..DynamicsParams::default()
        }
    }

    /// The balance filter's parameters (`balance_passes`, the dynamics check's), `None` when
    /// `balance_filter` is off.
    pub fn balance_params(&self) -> Option<BalanceParams> {
        self.balance_filter.then(|| BalanceParams {
            passes: self.balance_passes as usize,
            dynamics: self.dynamics_params(),
            ..BalanceParams::default()
        })
    }

    /// The trajectories' rate: `output_rate_hz`, or `None` (0) for the motion's own rate.
    pub fn output_rate(&self) -> Option<f64> {
        (self.output_rate_hz > 0.0).then_some(self.output_rate_hz)
    }

    /// How the trajectories are stamped and filled; `root_link` names the root trajectory's joint.
    pub fn trajectory_options(&self, root_link: &str) -> super::service::TrajectoryOptions {
        super::service::TrajectoryOptions {
            lead_s: self.trajectory_lead_s,
            accelerations: self.trajectory_accelerations,
            odom_frame: self.odom_frame.clone(),
            root_link: root_link.to_string(),
        }
    }

    /// The joint-map file of `robot_map`, `None` when empty.
    pub fn robot_map_path(&self) -> Option<&Path> {
        (!self.robot_map.trim().is_empty()).then(|| Path::new(&self.robot_map))
    }

    /// Defaults, then each params file, then each `-p` override.
    pub fn from_launch(launch: &LaunchArgs) -> Result<NodeParams> {
        let mut p = NodeParams::default();
        // Node-name remaps come first: they decide which section of a params file applies.
        for (k, v) in &launch.overrides {
            match k.as_str() {
                "__node" => p.node_name = v.clone(),
                "__ns" => p.namespace = v.clone(),
                _ => {}
            }
        }
        for file in &launch.params_files {
            p.apply_file(file)?;
        }
        for (k, v) in &launch.overrides {
            if k.starts_with("__") {
                continue;
            }
            let value: Value =
                serde_yaml_ng::from_str(v).unwrap_or_else(|_| Value::String(v.clone()));
            p.set(k, &value).with_context(|| format!("-p {k}:={v}"))?;
        }
        // The cross-parameter checks name where the values came from (a params file or -p).
        let from = || format!("parameters from {:?} and -p", launch.params_files);
        p.resolve_names().with_context(from)?;
        p.apply_remaps(&launch.remaps)?;
        p.validate().with_context(from)?;
        Ok(p)
    }

    /// A topic name as the node resolves it: absolute names as they are, relative ones under the
    /// namespace (`__ns`); private (`~`) names are not supported.
    pub fn resolve_topic(&self, name: &str) -> Result<String> {
        anyhow::ensure!(
            !name.starts_with('~'),
            "private (~) topic names are not supported"
        );
        let full = if name.starts_with('/') {
            name.to_string()
        } else {
            format!("{}/{name}", self.namespace.trim_end_matches('/'))
        };
        ros2_client::Name::parse(&full)
            .map_err(|e| anyhow::anyhow!("bad topic name {full:?}: {e:?}"))?;
        Ok(full)
    }

    /// Resolves every topic (and the action) name: relative ones under the namespace, as rcl
    /// does before remapping.
    pub fn resolve_names(&mut self) -> Result<()> {
        let ns = self.clone();
        for (_, t) in self.topics_mut() {
            *t = ns.resolve_topic(t)?;
        }
        Ok(())
    }

    /// Applies `-r from:=to` rules to the topic names, as rcl does: both sides resolved (relative
    /// names under the namespace), a rule with a `node:` prefix only for that node name, and
    /// each topic renamed by the first rule that matches it. Rules that match no topic are
    /// ignored (as ROS 2 does).
    pub fn apply_remaps(&mut self, rules: &[(String, String)]) -> Result<()> {
        let mut resolved = Vec::new();
        for (from, to) in rules {
            let (node, f) = match from.split_once(':') {
                Some((n, f)) => (Some(n), f),
                None => (None, from.as_str()),
            };
            if node.is_some_and(|n| n != self.node_name) {
                continue;
            }
            let f = self
                .resolve_topic(f)
                .with_context(|| format!("-r {from}:={to}"))?;
            let t = self
                .resolve_topic(to)
                .with_context(|| format!("-r {from}:={to}"))?;
            resolved.push((f, t));
        }
        for (_, topic) in self.topics_mut() {
            if let Some((_, to)) = resolved.iter().find(|(from, _)| from == topic) {
                *topic = to.clone();
            }
        }
        Ok(())
    }

    /// Applies the sections of a ROS 2 params file that name this node.
    pub fn apply_file(&mut self, path: &Path) -> Result<()> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read params file {}", path.display()))?;
        self.apply_yaml(&text)
            .with_context(|| format!("params file {}", path.display()))
    }

    /// Applies ROS 2 params-file text.
    pub fn apply_yaml(&mut self, text: &str) -> Result<()> {
        let doc: Value = serde_yaml_ng::from_str(text).context("not valid YAML")?;
        let Value::Mapping(top) = doc else {
            bail!("expected `node_name: ros__parameters: ...` at the top")
        };
        let fq = if self.namespace == "/" {
            format!("/{}", self.node_name)
        } else {
            format!(
                "{}/{}",
                self.namespace.trim_end_matches('/'),
                self.node_name
            )
        };
        let mut matched = false;
        let mut seen = Vec::new();
        for (k, v) in &top {
            let key = k.as_str().context("section names must be strings")?;
            seen.push(key.to_string());
            let applies = key == "/**"
                || key == self.node_name
                || key == fq
                || key == format!("/**/{}", self.node_name);
            if !applies {
                continue;
            }
            matched = true;
            let params = v
                .get("ros__parameters")
                .with_context(|| format!("section {key:?} has no ros__parameters"))?;
            let Value::Mapping(_) = params else {
                bail!("{key}.ros__parameters must be a mapping")
            };
            let mut flat = Vec::new();
            flatten("", params, &mut flat);
            for (name, value) in flat {
                self.set(&name, &value)
                    .with_context(|| format!("section {key:?}"))?;
            }
        }
        if !matched {
            bail!(
                "no section for node {fq} (sections: {seen:?}; expected `{}:` or `/**:`)",
                self.node_name
            );
        }
        Ok(())
    }

    /// Cross-parameter checks.
    pub fn validate(&self) -> Result<()> {
        // Two parameters naming one topic would cross the node's readers and writers; only
        // the robot's joint states in and the playback's out may share one (`SHARED_TOPICS`).
        let topics = self.topics();
        for (i, (pa, a)) in topics.iter().enumerate() {
            for (pb, _) in topics[i + 1..].iter().filter(|(_, b)| b == a) {
                if SHARED_TOPICS.contains(pa) && SHARED_TOPICS.contains(pb) {
                    continue;
                }
                match [*pa, *pb].into_iter().find(|p| *p == SHARED_TOPICS[0]) {
                    Some(shared) => bail!(
                        "topic {a} is used for {shared} and another topics.* parameter \
                         ({pa} and {pb})"
                    ),
                    None => bail!("topic {a} is used for two topics.* parameters ({pa} and {pb})"),
                }
            }
        }
        // The robot's state comes in on topics.joint_states_in; the playback goes out on
        // topics.joint_states. Both default to /joint_states (the playback is off by default),
        // but with both on, the node would blend from its own replay.
        let js_in = &self.topics.joint_states_in;
        if self.blend_s > 0.0 && self.playback && *js_in == self.topics.joint_states {
            bail!(
                "blend_s > 0 with playback: topics.joint_states_in and topics.joint_states are \
                 both {js_in}: the node would blend from its own playback; set \
                 topics.joint_states_in to the robot's joint states (e.g. /robot/joint_states)"
            );
        }
        ros2_client::NodeName::new(&self.namespace, &self.node_name).map_err(|e| {
            anyhow::anyhow!(
                "bad node name {:?} / namespace {:?}: {e:?}",
                self.node_name,
                self.namespace
            )
        })?;
        Ok(())
    }

    /// The parameter table of docs/ros.md (between [`DOCS_TABLE_BEGIN`] and
    /// [`DOCS_TABLE_END`]): one row per declared parameter, from the declaration's defaults,
    /// kinds and doc comments.
    pub fn markdown_table() -> String {
        let mut out =
            String::from("| parameter | default | values | meaning |\n|---|---|---|---|\n");
        for d in NodeParams::declarations() {
            // A `|` in a doc comment would end the cell.
            let doc = d.doc.replace('|', "\\|");
            out.push_str(&format!(
                "| `{}` | `{}` | {} | {doc} |\n",
                d.name, d.default, d.accepts
            ));
        }
        out
    }

    /// The DDS domain: the parameter, else `ROS_DOMAIN_ID`, else 0.
    pub fn effective_domain_id(&self) -> Result<u16> {
        if self.domain_id >= 0 {
            return Ok(self.domain_id as u16);
        }
        domain_from_env()
    }

    /// Localhost-only discovery: the parameter or the ROS 2 environment variables.
    pub fn effective_localhost_only(&self) -> bool {
        self.localhost_only || localhost_only_from_env()
    }
}

/// `ROS_DOMAIN_ID` (0..=232), default 0.
pub fn domain_from_env() -> Result<u16> {
    match std::env::var("ROS_DOMAIN_ID") {
        Ok(s) if !s.trim().is_empty() => {
            let d: u16 = s
                .trim()
                .parse()
                .with_context(|| format!("ROS_DOMAIN_ID={s:?} is not a number"))?;
            anyhow::ensure!(d <= 232, "ROS_DOMAIN_ID={d} is out of range 0..=232");
            Ok(d)
        }
        _ => Ok(0),
    }
}

/// `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST` (Iron and later) or `ROS_LOCALHOST_ONLY=1` (older).
pub fn localhost_only_from_env() -> bool {
    let range = std::env::var("ROS_AUTOMATIC_DISCOVERY_RANGE").unwrap_or_default();
    range.trim().eq_ignore_ascii_case("LOCALHOST")
        || std::env::var("ROS_LOCALHOST_ONLY")
            .map(|v| v.trim() == "1")
            .unwrap_or(false)
}

fn flatten(prefix: &str, v: &Value, out: &mut Vec<(String, Value)>) {
    match v {
        Value::Mapping(m) => {
            for (k, v) in m {
                let k = match k {
                    Value::String(s) => s.clone(),
                    other => serde_yaml_ng::to_string(other)
                        .unwrap_or_default()
                        .trim()
                        .to_string(),
                };
                let name = if prefix.is_empty() {
                    k
                } else {
                    format!("{prefix}.{k}")
                };
                flatten(&name, v, out);
            }
        }
        other => out.push((prefix.to_string(), other.clone())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(s: &str) -> Vec<String> {
        s.split_whitespace().map(String::from).collect()
    }

    #[test]
    fn shipped_params_file_parses_to_the_defaults() {
        let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("params/motion_node.yaml");
        let mut p = NodeParams::default();
        p.apply_file(&file).unwrap();
        assert_eq!(
            p,
            NodeParams::default(),
            "params/motion_node.yaml and NodeParams::default() disagree"
        );
    }

    #[test]
    fn file_then_overrides() {
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("p.yaml");
        std::fs::write(&f, "/**:\n  ros__parameters:\n    queue_size: 7\n    gate:\n      max_clip_m: 0.5\nother_node:\n  ros__parameters:\n    bogus: 1\n").unwrap();
        let la = parse_command_line(&args(&format!(
            "--ros-args --params-file {} -p queue_size:=9 -p playback:=true -p topics.goal:=/g2",
            f.display()
        )))
        .unwrap();
        let p = NodeParams::from_launch(&la).unwrap();
        assert_eq!(p.queue_size, 9);
        assert_eq!(p.gate.max_clip_m, 0.5);
        assert!(p.playback);
        assert_eq!(p.topics.goal, "/g2");
        assert_eq!((p.output_rate(), p.robot_map_path()), (None, None));
        let la = parse_command_line(&args(
            "--ros-args -p robot_map:=urdf/g1.yaml -p output_rate_hz:=50",
        ))
        .unwrap();
        let p = NodeParams::from_launch(&la).unwrap();
        assert_eq!(p.output_rate(), Some(50.0));
        assert_eq!(p.robot_map_path(), Some(Path::new("urdf/g1.yaml")));
        let la = parse_command_line(&args(
            "--ros-args -p trajectory_lead_s:=0.5 -p trajectory_accelerations:=true \
             -p odom_frame:=map -p topics.root_trajectory:=/root",
        ))
        .unwrap();
        let p = NodeParams::from_launch(&la).unwrap();
        let o = p.trajectory_options("pelvis");
        assert_eq!(
            (
                o.lead_s,
                o.accelerations,
                o.odom_frame.as_str(),
                o.root_link.as_str()
            ),
            (0.5, true, "map", "pelvis")
        );
        assert_eq!(p.topics.root_trajectory, "/root");
        // Blending: off by default; with playback, the robot's state on another topic.
        assert_eq!(
            (p.blend_s, p.topics.joint_states_in.as_str()),
            (0.0, "/joint_states")
        );
        let la = parse_command_line(&args(
            "--ros-args -p blend_s:=1.5 -p playback:=true -p topics.joint_states_in:=/robot/js \
             -r /robot/js:=/robot/joint_states",
        ))
        .unwrap();
        let p = NodeParams::from_launch(&la).unwrap();
        assert_eq!(
            (p.blend_s, p.topics.joint_states_in.as_str()),
            (1.5, "/robot/joint_states")
        );
        // The dynamics check and balance filter: reported, not gated, filter on by default; the
        // gate is the pipeline's.
        let d = NodeParams::default();
        assert_eq!(d.gate(), Gate::DEFAULT);
        assert!(!d.gate().dynamics && d.balance_filter);
        assert_eq!(d.dynamics_params(), DynamicsParams::default());
        assert_eq!(
            d.balance_params().unwrap().passes,
            BalanceParams::default().passes
        );
        let la = parse_command_line(&args(
            "--ros-args -p gate.dynamics:=true -p dynamics.max_zmp_outside_m:=0.03 \
             -p dynamics.max_residual_fraction:=0.2 -p dynamics.max_effort_ratio:=1.5 \
             -p dynamics.allowed_frame_fraction:=0.1 -p friction_mu:=0.5 -p balance_passes:=2",
        ))
        .unwrap();
        let p = NodeParams::from_launch(&la).unwrap();
        assert!(p.gate().dynamics);
        let dp = p.dynamics_params();
        assert_eq!(
            (
                dp.friction_mu,
                dp.thresholds.max_zmp_outside_m,
                dp.thresholds.max_residual_fraction,
                dp.thresholds.max_effort_ratio,
                dp.thresholds.allowed_frame_fraction
            ),
            (0.5, 0.03, 0.2, 1.5, 0.1)
        );
        let bp = p.balance_params().unwrap();
        assert_eq!((bp.passes, bp.dynamics), (2, dp));
        let la = parse_command_line(&args("--ros-args -p balance_filter:=false")).unwrap();
        assert!(NodeParams::from_launch(&la)
            .unwrap()
            .balance_params()
            .is_none());
        let d = NodeParams::default().trajectory_options("base_link");
        assert_eq!(d, crate::ros::service::TrajectoryOptions::default());
    }

    #[test]
    fn unknown_or_bad_values_are_clear_errors() {
        let bad = |s: &str| {
            let la = parse_command_line(&args(s)).unwrap();
            format!("{:#}", NodeParams::from_launch(&la).unwrap_err())
        };
        assert!(bad("--ros-args -p queue_sise:=3").contains("unknown parameter \"queue_sise\""));
        assert!(bad("--ros-args -p queue_size:=0").contains("out of range"));
        assert!(bad("--ros-args -p queue_size:=abc").contains("must be an integer"));
        assert!(bad("--ros-args -p playback:=yes_please").contains("true or false"));
        assert!(bad("--ros-args -p device:=tpu").contains("bad device"));
        assert!(bad("--ros-args -p topics.goal:=/motion_result").contains("used for two"));
        assert!(bad("--ros-args -p guidance:=.nan").contains("out of range"));
        let rate = bad("--ros-args -p output_rate_hz:=-50");
        assert!(
            rate.contains("output_rate_hz = -50 is out of range: a positive rate"),
            "{rate}"
        );
        assert!(bad("--ros-args -p output_rate_hz:=fast").contains("must be a number"));
        assert!(bad("--ros-args -p robot_map:=3").contains("robot_map must be a string"));
        assert!(bad("--ros-args -p balance_passes:=21").contains("out of range 0..=20"));
        assert!(bad("--ros-args -p balance_passes:=-1").contains("out of range"));
        assert!(bad("--ros-args -p balance_filter:=on").contains("true or false"));
        assert!(bad("--ros-args -p gate.dynamics:=1").contains("true or false"));
        assert!(bad("--ros-args -p friction_mu:=0").contains("friction_mu = 0 is out of range"));
        assert!(bad("--ros-args -p friction_mu:=.nan").contains("out of range"));
        assert!(bad("--ros-args -p dynamics.max_zmp_outside_m:=-0.01").contains("out of range"));
        assert!(bad("--ros-args -p dynamics.max_residual_fraction:=.inf").contains("out of range"));
        assert!(bad("--ros-args -p dynamics.max_effort_ratio:=-1").contains("out of range"));
        assert!(bad("--ros-args -p dynamics.allowed_frame_fraction:=1.5").contains("out of range"));
        assert!(bad("--ros-args -p trajectory_lead_s:=-0.1").contains("out of range"));
        assert!(bad("--ros-args -p trajectory_lead_s:=.inf").contains("out of range"));
        assert!(bad("--ros-args -p trajectory_lead_s:=soon").contains("must be a number"));
        assert!(bad("--ros-args -p trajectory_accelerations:=1").contains("true or false"));
        assert!(bad("--ros-args -p odom_frame:=''").contains("bad frame id"));
        assert!(bad("--ros-args -p blend_s:=-0.5").contains("blend_s = -0.5 is out of range"));
        assert!(bad("--ros-args -p blend_s:=10.5").contains("out of range 0..=10"));
        assert!(bad("--ros-args -p blend_s:=.nan").contains("out of range"));
        assert!(bad("--ros-args -p blend_s:=slow").contains("must be a number"));
        let own = bad("--ros-args -p blend_s:=1.0 -p playback:=true");
        assert!(own.contains("blend from its own playback"), "{own}");
        assert!(bad("--ros-args -p topics.joint_states_in:=/motion_goal")
            .contains("joint_states_in and another"));
        assert!(bad("--ros-args -p topics.joint_states_in:=~/robot").contains("private"));
        assert!(
            bad("--ros-args -p topics.root_trajectory:=/motion_trajectory")
                .contains("used for two")
        );
        assert!(parse_command_line(&args("--bogus")).is_err());
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("p.yaml");
        std::fs::write(&f, "someone_else:\n  ros__parameters: {a: 1}\n").unwrap();
        let msg = bad(&format!("--ros-args --params-file {}", f.display()));
        assert!(
            msg.contains("no section for node /motion_node") && msg.contains("p.yaml"),
            "{msg}"
        );
    }

    /// The declared values are the parameters' own: set back through `set`, they give the
    /// same parameters, and every name `set` knows is declared.
    #[test]
    fn declared_values_round_trip_through_set() {
        use ros2_client::ParameterValue as V;
        let mut p =
            NodeParams::from_launch(&parse_command_line(&args("--ros-args")).unwrap()).unwrap();
        p.queue_size = 7;
        p.blend_s = 0.25;
        p.use_sim_time = true;
        let mut q = NodeParams::default();
        for (name, v) in p.values() {
            let y = match v {
                V::Boolean(b) => Value::Bool(b),
                V::Integer(i) => Value::Number(i.into()),
                V::Double(d) => Value::Number(d.into()),
                V::String(s) => Value::String(s),
                other => panic!("{name}: {other:?}"),
            };
            q.set(name, &y).unwrap_or_else(|e| panic!("{name}: {e:#}"));
        }
        assert_eq!(p, q);
        let yaml = std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("params/motion_node.yaml"),
        )
        .unwrap();
        let doc: Value = serde_yaml_ng::from_str(&yaml).unwrap();
        let mut flat = Vec::new();
        flatten("", &doc["motion_node"]["ros__parameters"], &mut flat);
        let mut in_file: Vec<String> = flat.into_iter().map(|(n, _)| n).collect();
        let mut declared: Vec<String> = p.values().iter().map(|(n, _)| n.to_string()).collect();
        in_file.sort();
        declared.sort();
        assert_eq!(
            declared, in_file,
            "params/motion_node.yaml lists every declared parameter"
        );
    }

    /// docs/ros.md's parameter table is the declaration's (`REINDIFFUSE_BLESS=1` rewrites it),
    /// and every other table row there that starts with a parameter's name gives its default.
    #[test]
    fn docs_parameter_table_is_generated_from_the_declaration() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/ros.md");
        let text = std::fs::read_to_string(&path).unwrap();
        let (before, rest) = text
            .split_once(DOCS_TABLE_BEGIN)
            .expect("docs/ros.md has the parameter table's begin marker");
        let (_, after) = rest
            .split_once(DOCS_TABLE_END)
            .expect("docs/ros.md has the parameter table's end marker");
        let table = NodeParams::markdown_table();
        let want = format!("{before}{DOCS_TABLE_BEGIN}\n{table}{DOCS_TABLE_END}{after}");
        if std::env::var("REINDIFFUSE_BLESS").is_ok() {
            crate::motion::io::write_atomic(&path, want.as_bytes()).unwrap();
        }
        let committed = std::fs::read_to_string(&path).unwrap();
        assert!(
            committed == want,
            "docs/ros.md's parameter table is stale: run \
             REINDIFFUSE_BLESS=1 cargo test --lib ros::params"
        );
        let declared = NodeParams::declarations();
        for line in before.lines().chain(after.lines()) {
            let cells: Vec<&str> = line.split('|').map(str::trim).collect();
            let [_, name, default, ..] = cells.as_slice() else {
                continue;
            };
            let name = name.trim_matches('`');
            if let Some(d) = declared.iter().find(|d| d.name == name) {
                assert_eq!(
                    default.trim_matches('`'),
                    d.default,
                    "docs/ros.md: the default of {name}"
                );
            }
        }
    }

    /// Every topic parameter is in `topics()`, each resolved and remapped.
    #[test]
    fn topics_lists_every_topic_and_action_name() {
        let p = NodeParams::default();
        let names: Vec<&str> = p.topics().into_iter().map(|(n, _)| n).collect();
        let expected: Vec<&str> = NodeParams::declarations()
            .into_iter()
            .filter(|d| d.name.starts_with("topics.") || d.name.starts_with("actions."))
            .map(|d| d.name)
            .collect();
        assert_eq!(names, expected);
        assert_eq!(names.len(), 12);
        let la = parse_command_line(&args(
            "--ros-args -r __ns:=/r1 -p use_sim_time:=true -r /clock:=/sim_clock",
        ))
        .unwrap();
        let p = NodeParams::from_launch(&la).unwrap();
        let resolved: Vec<&str> = p.topics().into_iter().map(|(_, t)| t.as_str()).collect();
        assert!(resolved.iter().all(|t| t.starts_with('/')), "{resolved:?}");
        assert_eq!(p.topics.clock, "/sim_clock");
        assert_eq!(p.topics.goal, "/r1/motion_goal");
        let la = parse_command_line(&args("--ros-args -p topics.clock:=/tf")).unwrap();
        let e = format!("{:#}", NodeParams::from_launch(&la).unwrap_err());
        assert!(e.contains("topics.tf and topics.clock"), "{e}");
    }

    #[test]
    fn node_remap_selects_section() {
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("p.yaml");
        std::fs::write(&f, "mover:\n  ros__parameters:\n    queue_size: 2\n").unwrap();
        let la = parse_command_line(&args(&format!(
            "--ros-args -r __node:=mover --params-file {}",
            f.display()
        )))
        .unwrap();
        let p = NodeParams::from_launch(&la).unwrap();
        assert_eq!((p.node_name.as_str(), p.queue_size), ("mover", 2));
    }

    #[test]
    fn remapping_renames_topics_absolute_and_relative_under_the_namespace() {
        let p = |s: &str| NodeParams::from_launch(&parse_command_line(&args(s)).unwrap());
        let r = p("--ros-args -r /motion_goal:=/robot1/goal --remap /tf:=tf_motion").unwrap();
        assert_eq!(r.topics.goal, "/robot1/goal");
        assert_eq!(
            r.topics.tf, "/tf_motion",
            "relative target under the root namespace"
        );
        assert_eq!(r.topics.result, "/motion_result");
        // Relative names resolve under __ns (wherever -r __ns comes), on both sides; the node's
        // own topics are relative, the global ones (/tf, /diagnostics, /clock) are not.
        let r = p("--ros-args -r motion_result:=result -r __ns:=/robot1 -r /robot1/x:=/y").unwrap();
        assert_eq!(r.topics.result, "/robot1/result");
        assert_eq!(r.topics.goal, "/robot1/motion_goal");
        assert_eq!(r.actions.generate_motion, "/robot1/generate_motion");
        assert_eq!(r.topics.joint_states_in, "/robot1/joint_states");
        assert_eq!(
            (r.topics.tf.as_str(), r.topics.diagnostics.as_str()),
            ("/tf", "/diagnostics")
        );
        assert_eq!(r.topics.clock, "/clock");
        let r = p(
            "--ros-args -r __ns:=/robot1 -p topics.result:=/motion_result \
             -r /motion_result:=result -r /motion_trajectory:=/t",
        )
        .unwrap();
        assert_eq!(r.topics.result, "/robot1/result", "an absolute parameter");
        assert_eq!(
            r.topics.trajectory, "/robot1/motion_trajectory",
            "/motion_trajectory is not its name"
        );
        let r = p("--ros-args -r motion_trajectory:=traj").unwrap();
        assert_eq!(r.topics.trajectory, "/traj");
        // A node prefix applies to that node only; the first matching rule wins; a remap after
        // a -p changes what the parameter set.
        let r = p(
            "--ros-args -r other:/motion_goal:=/x -r motion_node:/motion_goal:=/y \
             -r /motion_goal:=/z -p topics.goal_ex:=/gx -r /gx:=/gx2",
        )
        .unwrap();
        assert_eq!(
            (r.topics.goal.as_str(), r.topics.goal_ex.as_str()),
            ("/y", "/gx2")
        );
        let r = p("--ros-args -r __node:=mover -r mover:/motion_goal:=/m").unwrap();
        assert_eq!(r.topics.goal, "/m");
        // Errors: bad names, private names, clashes, other __ rules, no :=.
        let bad = |s: &str| match parse_command_line(&args(s)) {
            Err(e) => format!("{e:#}"),
            Ok(la) => format!("{:#}", NodeParams::from_launch(&la).unwrap_err()),
        };
        assert!(bad("--ros-args -r /motion_goal:=/bad//name").contains("bad topic name"));
        assert!(bad("--ros-args -r ~/goal:=/g").contains("private"));
        assert!(bad("--ros-args -r /motion_goal:=/motion_result").contains("used for two"));
        assert!(bad("--ros-args -r __log_level:=debug").contains("only __node"));
        assert!(bad("--ros-args -r /motion_goal").contains("expected from:=to"));
    }
}
