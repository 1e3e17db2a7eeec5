//! The node's parameters, read as ROS 2 reads them: defaults, then `--params-file FILE` (the
//! `node_name: ros__parameters: {...}` format, also `/**` and `/node_name`), then `-p key:=value`.
//! Nested YAML maps become dotted names (`gate: {max_skate_ratio: 0.1}` = `gate.max_skate_ratio`).
//! An unknown name or a value of the wrong type or range stops start-up with a message naming the
//! parameter (and the file).
use crate::robot::balance::BalanceParams;
use crate::robot::dynamics::{
    DynamicsParams, Thresholds, ALLOWED_FRAME_FRACTION, DEFAULT_FRICTION_MU, MAX_EFFORT_RATIO,
    MAX_RESIDUAL_FRACTION, MAX_ZMP_OUTSIDE_M,
};
use anyhow::{bail, Context, Result};
use serde_yaml_ng::Value;
use std::path::{Path, PathBuf};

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
    Reliable,
    BestEffort,
}

/// Every parameter of `motion_node` (see `params/motion_node.yaml` for the documented defaults).
#[derive(Debug, Clone, PartialEq)]
pub struct NodeParams {
    pub node_name: String,
    pub namespace: String,
    pub model_path: String,
    pub device: String,
    /// libtorch CPU threads (0: libtorch's default, one per core).
    pub cpu_threads: i64,
    pub steps: i64,
    /// Guidance for goals that set none; 0: the model's `guidance_param`.
    pub guidance: f64,
    pub num_candidates: i64,
    pub default_duration_s: f64,
    pub gate_max_skate_ratio: f64,
    pub gate_max_float_m: f64,
    pub gate_max_penetrate_m: f64,
    pub gate_max_clip_m: f64,
    pub gate_max_rapier_penetration_m: f64,
    pub gate_publish_failed: bool,
    /// Fail the gate on the robot dynamics check's verdict (parameter `gate.dynamics`); off: the
    /// check is reported in every result but never rejects a candidate.
    pub gate_dynamics: bool,
    /// Dynamics check: a contact frame's zero-moment point farther than this outside the support
    /// polygon counts against the motion, metres (`dynamics.max_zmp_outside_m`).
    pub dynamics_max_zmp_outside_m: f64,
    /// Dynamics check: a frame whose residual force is over this fraction of m g counts against
    /// the motion (`dynamics.max_residual_fraction`).
    pub dynamics_max_residual_fraction: f64,
    /// Dynamics check: a frame with a joint torque over this multiple of its URDF effort limit
    /// counts against the motion (`dynamics.max_effort_ratio`).
    pub dynamics_max_effort_ratio: f64,
    /// Dynamics check: the motion is feasible when each kind of violation is on at most this
    /// fraction of frames (`dynamics.allowed_frame_fraction`).
    pub dynamics_allowed_frame_fraction: f64,
    /// Friction coefficient between sole and floor of the dynamics check and the balance filter.
    pub friction_mu: f64,
    /// Publish the balance filter's trajectory (`crate::robot::balance`) for a joint-mapped robot
    /// (`robot_map`); off, or on the humanoid: the plain retarget.
    pub balance_filter: bool,
    /// The balance filter's re-targeting passes (`BalanceParams::passes`).
    pub balance_passes: i64,
    pub queue_size: i64,
    pub urdf_path: String,
    /// A joint-map file (`urdf/g1.yaml`): retarget onto that robot instead of the humanoid of
    /// `urdf_path` (which the physics gate keeps checking). Empty: the humanoid.
    pub robot_map: String,
    /// Rate of the published trajectories, Hz; 0: the motion's own rate (20 fps).
    pub output_rate_hz: f64,
    pub world_frame: String,
    /// `header.frame_id` of the root trajectory: the odometry frame (REP 105).
    pub odom_frame: String,
    /// 0: trajectories stamped 0 ("start on receipt"); > 0: stamped now + this, seconds.
    pub trajectory_lead_s: f64,
    /// Fill the trajectories' accelerations (central differences of the velocities).
    pub trajectory_accelerations: bool,
    /// Blend from the robot's last `topics.joint_states_in` message into each motion over this
    /// many seconds (0: off); see `ros::blend`.
    pub blend_s: f64,
    pub topic_goal: String,
    pub topic_goal_ex: String,
    pub topic_trajectory: String,
    pub topic_root_trajectory: String,
    pub topic_result: String,
    pub topic_diagnostics: String,
    pub topic_robot_description: String,
    pub topic_joint_states: String,
    pub topic_tf: String,
    /// The robot's joint states, read when `blend_s` > 0.
    pub topic_joint_states_in: String,
    /// The action `reindiffuse_msgs/action/GenerateMotion` (parameter `actions.generate_motion`).
    pub action_generate_motion: String,
    pub qos_reliability: Reliability,
    /// The services' request/reply mapping (parameter `service_mapping`, [`super::mapping`]).
    pub service_mapping: ros2_client::ServiceMapping,
    pub qos_depth: i64,
    pub playback: bool,
    pub diagnostics_period_s: f64,
    /// -1: `ROS_DOMAIN_ID` from the environment, else 0.
    pub domain_id: i64,
    /// Also honoured: `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`, `ROS_LOCALHOST_ONLY=1`.
    pub localhost_only: bool,
    /// Seconds the stand-in generator sleeps per candidate, to mimic a model's latency.
    pub stand_in_delay_s: f64,
    /// Stamp with the time of the last `topics.clock` message (`rosgraph_msgs/Clock`) instead of
    /// the wall clock.
    pub use_sim_time: bool,
    /// The simulator's clock, read with `use_sim_time`.
    pub topic_clock: String,
}

impl Default for NodeParams {
    fn default() -> Self {
        NodeParams {
            node_name: "motion_node".into(),
            namespace: "/".into(),
            model_path: "models/default".into(),
            device: "auto".into(),
            cpu_threads: 1,
            steps: 50,
            guidance: 0.0,
            num_candidates: 6,
            default_duration_s: 4.0,
            gate_max_skate_ratio: 0.2,
            gate_max_float_m: 0.05,
            gate_max_penetrate_m: 0.05,
            gate_max_clip_m: 0.02,
            gate_max_rapier_penetration_m: 0.05,
            gate_publish_failed: false,
            gate_dynamics: false,
            dynamics_max_zmp_outside_m: MAX_ZMP_OUTSIDE_M,
            dynamics_max_residual_fraction: MAX_RESIDUAL_FRACTION,
            dynamics_max_effort_ratio: MAX_EFFORT_RATIO,
            dynamics_allowed_frame_fraction: ALLOWED_FRAME_FRACTION,
            friction_mu: DEFAULT_FRICTION_MU,
            balance_filter: true,
            balance_passes: 6,
            queue_size: 4,
            urdf_path: "urdf/humanoid.urdf".into(),
            robot_map: String::new(),
            output_rate_hz: 0.0,
            world_frame: "world".into(),
            odom_frame: "odom".into(),
            trajectory_lead_s: 0.0,
            trajectory_accelerations: false,
            blend_s: 0.0,
            // Relative names (the node's topics, as robot_state_publisher's) resolve under the
            // namespace `__ns`; /diagnostics, /tf and /clock are global, as in ROS 2.
            topic_goal: "motion_goal".into(),
            topic_goal_ex: "motion_goal_ex".into(),
            topic_trajectory: "motion_trajectory".into(),
            topic_root_trajectory: "motion_root_trajectory".into(),
            topic_result: "motion_result".into(),
            topic_diagnostics: "/diagnostics".into(),
            topic_robot_description: "robot_description".into(),
            topic_joint_states: "joint_states".into(),
            topic_tf: "/tf".into(),
            topic_joint_states_in: "joint_states".into(),
            action_generate_motion: "generate_motion".into(),
            qos_reliability: Reliability::Reliable,
            service_mapping: ros2_client::ServiceMapping::Enhanced,
            qos_depth: 10,
            playback: false,
            diagnostics_period_s: 1.0,
            domain_id: -1,
            localhost_only: false,
            stand_in_delay_s: 0.0,
            use_sim_time: false,
            topic_clock: "/clock".into(),
        }
    }
}

/// What the command line asked for besides parameters.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LaunchArgs {
    pub params_files: Vec<PathBuf>,
    /// `(name, value text)` from `-p name:=value`, in order.
    pub overrides: Vec<(String, String)>,
    /// `(from, to)` from `-r from:=to` / `--remap from:=to` for names (not `__node`/`__ns`), in
    /// order; `from` may carry a `node_name:` prefix.
    pub remaps: Vec<(String, String)>,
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
    /// The candidate gate of the `gate_max_*` parameters.
    pub fn gate(&self) -> super::source::Gate {
        super::source::Gate {
            max_skate_ratio: self.gate_max_skate_ratio as f32,
            max_float_m: self.gate_max_float_m as f32,
            max_penetrate_m: self.gate_max_penetrate_m as f32,
            max_clip_m: self.gate_max_clip_m as f32,
            max_rapier_penetration_m: self.gate_max_rapier_penetration_m as f32,
            dynamics: self.gate_dynamics,
        }
    }

    /// The robot dynamics check's parameters: `friction_mu` and the `dynamics.*` thresholds.
    pub fn dynamics_params(&self) -> DynamicsParams {
        DynamicsParams {
            friction_mu: self.friction_mu,
            thresholds: Thresholds {
                max_residual_fraction: self.dynamics_max_residual_fraction,
                max_zmp_outside_m: self.dynamics_max_zmp_outside_m,
                max_effort_ratio: self.dynamics_max_effort_ratio,
                allowed_frame_fraction: self.dynamics_allowed_frame_fraction,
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

    /// The node's topic names (the `topics.*` parameters) and its action's name
    /// (`actions.generate_motion`), for reading.
    pub fn topics(&self) -> [&String; 10] {
        [
            &self.topic_goal,
            &self.topic_goal_ex,
            &self.topic_trajectory,
            &self.topic_root_trajectory,
            &self.topic_result,
            &self.topic_diagnostics,
            &self.topic_robot_description,
            &self.topic_joint_states,
            &self.topic_tf,
            &self.action_generate_motion,
        ]
    }

    fn topics_mut(&mut self) -> [&mut String; 10] {
        [
            &mut self.topic_goal,
            &mut self.topic_goal_ex,
            &mut self.topic_trajectory,
            &mut self.topic_root_trajectory,
            &mut self.topic_result,
            &mut self.topic_diagnostics,
            &mut self.topic_robot_description,
            &mut self.topic_joint_states,
            &mut self.topic_tf,
            &mut self.action_generate_motion,
        ]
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
        for t in self.topics_mut() {
            *t = ns.resolve_topic(t)?;
        }
        self.topic_joint_states_in = ns.resolve_topic(&self.topic_joint_states_in)?;
        self.topic_clock = ns.resolve_topic(&self.topic_clock)?;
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
        // `topics.joint_states_in` is remapped like the others but may share its name with
        // `topics.joint_states` (see `validate`).
        let rename = |topic: &mut String| {
            if let Some((_, to)) = resolved.iter().find(|(from, _)| from == topic) {
                *topic = to.clone();
            }
        };
        self.topics_mut().into_iter().for_each(rename);
        rename(&mut self.topic_joint_states_in);
        rename(&mut self.topic_clock);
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

    /// Sets one parameter by its dotted name.
    pub fn set(&mut self, name: &str, v: &Value) -> Result<()> {
        match name {
            "model_path" => self.model_path = string(name, v)?,
            "device" => {
                let d = string(name, v)?;
                d.parse::<crate::device::DeviceSpec>()
                    .map_err(|e| anyhow::anyhow!("parameter device: {e}"))?;
                self.device = d;
            }
            "cpu_threads" => self.cpu_threads = int(name, v, 0, 1024)?,
            "steps" => self.steps = int(name, v, 1, 1000)?,
            "guidance" => self.guidance = float(name, v, 0.0, 100.0)?,
            "num_candidates" => self.num_candidates = int(name, v, 1, 64)?,
            "default_duration_s" => {
                self.default_duration_s = float(name, v, 0.05, MAX_DURATION_S as f64)?
            }
            "gate.max_skate_ratio" => self.gate_max_skate_ratio = float(name, v, 0.0, 1.0)?,
            "gate.max_float_m" => self.gate_max_float_m = float(name, v, 0.0, 10.0)?,
            "gate.max_penetrate_m" => self.gate_max_penetrate_m = float(name, v, 0.0, 10.0)?,
            "gate.max_clip_m" => self.gate_max_clip_m = float(name, v, 0.0, 10.0)?,
            "gate.max_rapier_penetration_m" => {
                self.gate_max_rapier_penetration_m = float(name, v, 0.0, 10.0)?
            }
            "gate.publish_failed" => self.gate_publish_failed = boolean(name, v)?,
            "gate.dynamics" => self.gate_dynamics = boolean(name, v)?,
            "dynamics.max_zmp_outside_m" => {
                self.dynamics_max_zmp_outside_m = float(name, v, 0.0, 1.0)?
            }
            "dynamics.max_residual_fraction" => {
                self.dynamics_max_residual_fraction = float(name, v, 0.0, 10.0)?
            }
            "dynamics.max_effort_ratio" => {
                self.dynamics_max_effort_ratio = float(name, v, 0.0, 100.0)?
            }
            "dynamics.allowed_frame_fraction" => {
                self.dynamics_allowed_frame_fraction = float(name, v, 0.0, 1.0)?
            }
            "friction_mu" => self.friction_mu = float(name, v, 0.01, 10.0)?,
            "balance_filter" => self.balance_filter = boolean(name, v)?,
            "balance_passes" => self.balance_passes = int(name, v, 0, 20)?,
            "queue_size" => self.queue_size = int(name, v, 1, 10_000)?,
            "urdf_path" => self.urdf_path = string(name, v)?,
            "robot_map" => self.robot_map = string(name, v)?,
            "output_rate_hz" => self.output_rate_hz = rate(name, v)?,
            "world_frame" => self.world_frame = frame(name, v)?,
            "odom_frame" => self.odom_frame = frame(name, v)?,
            "trajectory_lead_s" => {
                self.trajectory_lead_s = float(name, v, 0.0, MAX_TRAJECTORY_LEAD_S)?
            }
            "trajectory_accelerations" => self.trajectory_accelerations = boolean(name, v)?,
            "blend_s" => self.blend_s = float(name, v, 0.0, super::blend::MAX_BLEND_S)?,
            "topics.goal" => self.topic_goal = topic(name, v)?,
            "topics.goal_ex" => self.topic_goal_ex = topic(name, v)?,
            "topics.trajectory" => self.topic_trajectory = topic(name, v)?,
            "topics.root_trajectory" => self.topic_root_trajectory = topic(name, v)?,
            "topics.result" => self.topic_result = topic(name, v)?,
            "topics.diagnostics" => self.topic_diagnostics = topic(name, v)?,
            "topics.robot_description" => self.topic_robot_description = topic(name, v)?,
            "topics.joint_states" => self.topic_joint_states = topic(name, v)?,
            "topics.tf" => self.topic_tf = topic(name, v)?,
            "topics.joint_states_in" => self.topic_joint_states_in = topic(name, v)?,
            "actions.generate_motion" => self.action_generate_motion = topic(name, v)?,
            "qos.reliability" => {
                self.qos_reliability = match string(name, v)?.as_str() {
                    "reliable" => Reliability::Reliable,
                    "best_effort" => Reliability::BestEffort,
                    o => bail!("parameter {name}: {o:?} is not reliable or best_effort"),
                }
            }
            "qos.depth" => self.qos_depth = int(name, v, 1, 10_000)?,
            "service_mapping" => {
                self.service_mapping = super::mapping::parse(&string(name, v)?)
                    .map_err(|e| anyhow::anyhow!("parameter {name}: {e}"))?
            }
            "playback" => self.playback = boolean(name, v)?,
            "diagnostics_period_s" => self.diagnostics_period_s = float(name, v, 0.05, 3600.0)?,
            "domain_id" => self.domain_id = int(name, v, -1, 232)?,
            "localhost_only" => self.localhost_only = boolean(name, v)?,
            "stand_in.delay_s" => self.stand_in_delay_s = float(name, v, 0.0, 60.0)?,
            "use_sim_time" => self.use_sim_time = boolean(name, v)?,
            "topics.clock" => self.topic_clock = topic(name, v)?,
            other => {
                bail!("unknown parameter {other:?} (see params/motion_node.yaml for the list)")
            }
        }
        Ok(())
    }

    /// Every parameter with its value, as the node declares them to ROS 2's parameter services
    /// (`ros2 param list/get`), names as in params files (`gate.max_skate_ratio`).
    pub fn values(&self) -> Vec<(&'static str, ros2_client::ParameterValue)> {
        use ros2_client::ParameterValue::{Boolean as B, Double as D, Integer as I, String as S};
        let reliability = match self.qos_reliability {
            Reliability::Reliable => "reliable",
            Reliability::BestEffort => "best_effort",
        };
        vec![
            ("model_path", S(self.model_path.clone())),
            ("device", S(self.device.clone())),
            ("cpu_threads", I(self.cpu_threads)),
            ("steps", I(self.steps)),
            ("guidance", D(self.guidance)),
            ("num_candidates", I(self.num_candidates)),
            ("default_duration_s", D(self.default_duration_s)),
            ("gate.max_skate_ratio", D(self.gate_max_skate_ratio)),
            ("gate.max_float_m", D(self.gate_max_float_m)),
            ("gate.max_penetrate_m", D(self.gate_max_penetrate_m)),
            ("gate.max_clip_m", D(self.gate_max_clip_m)),
            (
                "gate.max_rapier_penetration_m",
                D(self.gate_max_rapier_penetration_m),
            ),
            ("gate.publish_failed", B(self.gate_publish_failed)),
            ("gate.dynamics", B(self.gate_dynamics)),
            (
                "dynamics.max_zmp_outside_m",
                D(self.dynamics_max_zmp_outside_m),
            ),
            (
                "dynamics.max_residual_fraction",
                D(self.dynamics_max_residual_fraction),
            ),
            (
                "dynamics.max_effort_ratio",
                D(self.dynamics_max_effort_ratio),
            ),
            (
                "dynamics.allowed_frame_fraction",
                D(self.dynamics_allowed_frame_fraction),
            ),
            ("friction_mu", D(self.friction_mu)),
            ("balance_filter", B(self.balance_filter)),
            ("balance_passes", I(self.balance_passes)),
            ("queue_size", I(self.queue_size)),
            ("urdf_path", S(self.urdf_path.clone())),
            ("robot_map", S(self.robot_map.clone())),
            ("output_rate_hz", D(self.output_rate_hz)),
            ("world_frame", S(self.world_frame.clone())),
            ("odom_frame", S(self.odom_frame.clone())),
            ("trajectory_lead_s", D(self.trajectory_lead_s)),
            ("trajectory_accelerations", B(self.trajectory_accelerations)),
            ("blend_s", D(self.blend_s)),
            ("topics.goal", S(self.topic_goal.clone())),
            ("topics.goal_ex", S(self.topic_goal_ex.clone())),
            ("topics.trajectory", S(self.topic_trajectory.clone())),
            (
                "topics.root_trajectory",
                S(self.topic_root_trajectory.clone()),
            ),
            ("topics.result", S(self.topic_result.clone())),
            ("topics.diagnostics", S(self.topic_diagnostics.clone())),
            (
                "topics.robot_description",
                S(self.topic_robot_description.clone()),
            ),
            ("topics.joint_states", S(self.topic_joint_states.clone())),
            ("topics.tf", S(self.topic_tf.clone())),
            (
                "topics.joint_states_in",
                S(self.topic_joint_states_in.clone()),
            ),
            ("topics.clock", S(self.topic_clock.clone())),
            (
                "actions.generate_motion",
                S(self.action_generate_motion.clone()),
            ),
            ("qos.reliability", S(reliability.into())),
            ("qos.depth", I(self.qos_depth)),
            (
                "service_mapping",
                S(super::mapping::name(self.service_mapping).into()),
            ),
            ("playback", B(self.playback)),
            ("diagnostics_period_s", D(self.diagnostics_period_s)),
            ("domain_id", I(self.domain_id)),
            ("localhost_only", B(self.localhost_only)),
            ("stand_in.delay_s", D(self.stand_in_delay_s)),
            ("use_sim_time", B(self.use_sim_time)),
        ]
    }

    /// Cross-parameter checks.
    pub fn validate(&self) -> Result<()> {
        let topics = self.topics();
        for (i, a) in topics.iter().enumerate() {
            if topics[i + 1..].contains(a) {
                bail!("topic {a} is used for two topics.* parameters");
            }
        }
        // The robot's state comes in on topics.joint_states_in; the playback goes out on
        // topics.joint_states. Both default to /joint_states (the playback is off by default),
        // but with both on, the node would blend from its own replay.
        let js_in = &self.topic_joint_states_in;
        if self.blend_s > 0.0 && self.playback && *js_in == self.topic_joint_states {
            bail!(
                "blend_s > 0 with playback: topics.joint_states_in and topics.joint_states are \
                 both {js_in}: the node would blend from its own playback; set \
                 topics.joint_states_in to the robot's joint states (e.g. /robot/joint_states)"
            );
        }
        if topics
            .iter()
            .any(|t| *t == js_in && *t != &self.topic_joint_states)
        {
            bail!(
                "topic {js_in} is used for topics.joint_states_in and another topics.* parameter"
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

fn describe(v: &Value) -> String {
    serde_yaml_ng::to_string(v)
        .unwrap_or_default()
        .trim()
        .to_string()
}

fn string(name: &str, v: &Value) -> Result<String> {
    match v {
        Value::String(s) => Ok(s.clone()),
        other => bail!("parameter {name} must be a string, got {}", describe(other)),
    }
}

fn boolean(name: &str, v: &Value) -> Result<bool> {
    match v {
        Value::Bool(b) => Ok(*b),
        other => bail!(
            "parameter {name} must be true or false, got {}",
            describe(other)
        ),
    }
}

fn int(name: &str, v: &Value, lo: i64, hi: i64) -> Result<i64> {
    let Some(i) = v.as_i64() else {
        bail!("parameter {name} must be an integer, got {}", describe(v))
    };
    anyhow::ensure!(
        (lo..=hi).contains(&i),
        "parameter {name} = {i} is out of range {lo}..={hi}"
    );
    Ok(i)
}

fn float(name: &str, v: &Value, lo: f64, hi: f64) -> Result<f64> {
    let Some(f) = v.as_f64() else {
        bail!("parameter {name} must be a number, got {}", describe(v))
    };
    anyhow::ensure!(
        f.is_finite() && f >= lo && f <= hi,
        "parameter {name} = {f} is out of range {lo}..={hi}"
    );
    Ok(f)
}

/// A rate in Hz: 0 (the motion's own rate) or positive, at most [`MAX_OUTPUT_RATE_HZ`].
fn rate(name: &str, v: &Value) -> Result<f64> {
    let Some(f) = v.as_f64() else {
        bail!("parameter {name} must be a number, got {}", describe(v))
    };
    anyhow::ensure!(
        f.is_finite() && (0.0..=MAX_OUTPUT_RATE_HZ).contains(&f),
        "parameter {name} = {f} is out of range: a positive rate up to {MAX_OUTPUT_RATE_HZ} Hz, \
         or 0 for the motion's own {} fps",
        crate::motion::skeleton::T2M_FPS
    );
    Ok(f)
}

/// A topic name parameter: absolute, or relative (resolved under the namespace); private (`~`)
/// names are not supported.
fn topic(name: &str, v: &Value) -> Result<String> {
    let s = string(name, v)?;
    anyhow::ensure!(
        !s.starts_with('~'),
        "parameter {name}: private (~) topic names are not supported"
    );
    ros2_client::Name::parse(&s)
        .map_err(|e| anyhow::anyhow!("parameter {name}: bad topic name {s:?}: {e:?}"))?;
    Ok(s)
}

fn frame(name: &str, v: &Value) -> Result<String> {
    let s = string(name, v)?;
    anyhow::ensure!(
        !s.is_empty() && !s.contains(char::is_whitespace),
        "parameter {name}: bad frame id {s:?}"
    );
    Ok(s)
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
        assert_eq!(p.gate_max_clip_m, 0.5);
        assert!(p.playback);
        assert_eq!(p.topic_goal, "/g2");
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
        assert_eq!(p.topic_root_trajectory, "/root");
        // Blending: off by default; with playback, the robot's state on another topic.
        assert_eq!(
            (p.blend_s, p.topic_joint_states_in.as_str()),
            (0.0, "/joint_states")
        );
        let la = parse_command_line(&args(
            "--ros-args -p blend_s:=1.5 -p playback:=true -p topics.joint_states_in:=/robot/js \
             -r /robot/js:=/robot/joint_states",
        ))
        .unwrap();
        let p = NodeParams::from_launch(&la).unwrap();
        assert_eq!(
            (p.blend_s, p.topic_joint_states_in.as_str()),
            (1.5, "/robot/joint_states")
        );
        // The dynamics check and balance filter: reported, not gated, filter on by default.
        let d = NodeParams::default();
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
        assert_eq!(r.topic_goal, "/robot1/goal");
        assert_eq!(
            r.topic_tf, "/tf_motion",
            "relative target under the root namespace"
        );
        assert_eq!(r.topic_result, "/motion_result");
        // Relative names resolve under __ns (wherever -r __ns comes), on both sides; the node's
        // own topics are relative, the global ones (/tf, /diagnostics, /clock) are not.
        let r = p("--ros-args -r motion_result:=result -r __ns:=/robot1 -r /robot1/x:=/y").unwrap();
        assert_eq!(r.topic_result, "/robot1/result");
        assert_eq!(r.topic_goal, "/robot1/motion_goal");
        assert_eq!(r.action_generate_motion, "/robot1/generate_motion");
        assert_eq!(r.topic_joint_states_in, "/robot1/joint_states");
        assert_eq!(
            (r.topic_tf.as_str(), r.topic_diagnostics.as_str()),
            ("/tf", "/diagnostics")
        );
        assert_eq!(r.topic_clock, "/clock");
        let r = p(
            "--ros-args -r __ns:=/robot1 -p topics.result:=/motion_result \
             -r /motion_result:=result -r /motion_trajectory:=/t",
        )
        .unwrap();
        assert_eq!(r.topic_result, "/robot1/result", "an absolute parameter");
        assert_eq!(
            r.topic_trajectory, "/robot1/motion_trajectory",
            "/motion_trajectory is not its name"
        );
        let r = p("--ros-args -r motion_trajectory:=traj").unwrap();
        assert_eq!(r.topic_trajectory, "/traj");
        // A node prefix applies to that node only; the first matching rule wins; a remap after
        // a -p changes what the parameter set.
        let r = p(
            "--ros-args -r other:/motion_goal:=/x -r motion_node:/motion_goal:=/y \
             -r /motion_goal:=/z -p topics.goal_ex:=/gx -r /gx:=/gx2",
        )
        .unwrap();
        assert_eq!(
            (r.topic_goal.as_str(), r.topic_goal_ex.as_str()),
            ("/y", "/gx2")
        );
        let r = p("--ros-args -r __node:=mover -r mover:/motion_goal:=/m").unwrap();
        assert_eq!(r.topic_goal, "/m");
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
