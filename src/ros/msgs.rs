//! Wire types of the node's topics: serde structs whose field order and types match the ROS 2
//! `.msg` definitions field for field (CDR serialises fields in declaration order, so the order
//! *is* the wire format). The standard ones mirror `std_msgs`, `builtin_interfaces`,
//! `geometry_msgs`, `trajectory_msgs`, `sensor_msgs`, `diagnostic_msgs` and `tf2_msgs` (ROS 2
//! Kilted); the `reindiffuse_msgs` ones mirror `msg/msg/*.msg` in this repository. The test
//! `ros_msgs` checks both against the `.msg` files.
use serde::{Deserialize, Serialize};

/// A ROS message type: its package and name as `ros2 topic` shows them (`pkg/msg/Name`).
pub trait RosMsg {
    /// ROS package, e.g. `"std_msgs"`.
    const PACKAGE: &'static str;
    /// Message name, e.g. `"String"`.
    const NAME: &'static str;
    /// An instance whose every sequence holds one element (so that a schema walk sees the
    /// element types); used by the `.msg` conformance test.
    fn sample() -> Self;
}

macro_rules! ros_msg {
    ($t:ty, $pkg:literal, $name:literal, $sample:expr) => {
        impl RosMsg for $t {
            const PACKAGE: &'static str = $pkg;
            const NAME: &'static str = $name;
            fn sample() -> Self {
                $sample
            }
        }
    };
}

/// `builtin_interfaces/Time`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Time {
    /// Seconds since the epoch.
    pub sec: i32,
    /// Nanoseconds past `sec`.
    pub nanosec: u32,
}

impl Time {
    /// The wall clock now (ROS time without simulation).
    pub fn now() -> Time {
        let d = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap_or_default();
        Time {
            sec: d.as_secs() as i32,
            nanosec: d.subsec_nanos(),
        }
    }

    /// This time `s` seconds later (`s` >= 0).
    pub fn plus_secs_f64(self, s: f64) -> Time {
        let total = self.sec as i64 * 1_000_000_000
            + self.nanosec as i64
            + (s.max(0.0) * 1e9).round() as i64;
        Time {
            sec: total.div_euclid(1_000_000_000) as i32,
            nanosec: total.rem_euclid(1_000_000_000) as u32,
        }
    }

    /// Whether this is time 0 (for a trajectory header: "start on receipt").
    pub fn is_zero(&self) -> bool {
        self.sec == 0 && self.nanosec == 0
    }
}
ros_msg!(
    Time,
    "builtin_interfaces",
    "Time",
    Time { sec: 1, nanosec: 2 }
);

/// `builtin_interfaces/Duration`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Duration {
    /// Whole seconds.
    pub sec: i32,
    /// Nanoseconds past `sec`.
    pub nanosec: u32,
}

impl Duration {
    /// A non-negative duration in seconds, split as ROS does (whole seconds + nanoseconds).
    pub fn from_secs_f64(s: f64) -> Duration {
        let total = (s.max(0.0) * 1e9).round() as i64;
        Duration {
            sec: (total / 1_000_000_000) as i32,
            nanosec: (total % 1_000_000_000) as u32,
        }
    }
    /// Seconds as f64.
    pub fn as_secs_f64(&self) -> f64 {
        self.sec as f64 + self.nanosec as f64 * 1e-9
    }
}
ros_msg!(
    Duration,
    "builtin_interfaces",
    "Duration",
    Duration { sec: 1, nanosec: 2 }
);

/// `std_msgs/String`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename = "String")]
pub struct StringMsg {
    /// The text.
    pub data: String,
}
ros_msg!(
    StringMsg,
    "std_msgs",
    "String",
    StringMsg { data: "x".into() }
);

/// `std_msgs/Header`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// When the data is from.
    pub stamp: Time,
    /// The frame the data is in.
    pub frame_id: String,
}
ros_msg!(Header, "std_msgs", "Header", Header::default());

/// `geometry_msgs/Point`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Point {
    /// x, metres.
    pub x: f64,
    /// y, metres.
    pub y: f64,
    /// z, metres.
    pub z: f64,
}
ros_msg!(Point, "geometry_msgs", "Point", Point::default());

/// `geometry_msgs/Vector3`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Vector3 {
    /// x component.
    pub x: f64,
    /// y component.
    pub y: f64,
    /// z component.
    pub z: f64,
}
ros_msg!(Vector3, "geometry_msgs", "Vector3", Vector3::default());

/// `geometry_msgs/Quaternion` (x, y, z, w).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    /// x of the vector part.
    pub x: f64,
    /// y of the vector part.
    pub y: f64,
    /// z of the vector part.
    pub z: f64,
    /// The scalar part.
    pub w: f64,
}
impl Default for Quaternion {
    fn default() -> Self {
        Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }
    }
}
ros_msg!(
    Quaternion,
    "geometry_msgs",
    "Quaternion",
    Quaternion::default()
);

/// `geometry_msgs/Pose`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Position, metres.
    pub position: Point,
    /// Orientation (unit quaternion).
    pub orientation: Quaternion,
}
ros_msg!(Pose, "geometry_msgs", "Pose", Pose::default());

/// `geometry_msgs/Transform`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Transform {
    /// Translation, metres.
    pub translation: Vector3,
    /// Rotation (unit quaternion).
    pub rotation: Quaternion,
}
ros_msg!(
    Transform,
    "geometry_msgs",
    "Transform",
    Transform::default()
);

/// `geometry_msgs/TransformStamped`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TransformStamped {
    /// Stamp and parent frame.
    pub header: Header,
    /// The child frame.
    pub child_frame_id: String,
    /// The child's pose in the parent frame.
    pub transform: Transform,
}
ros_msg!(
    TransformStamped,
    "geometry_msgs",
    "TransformStamped",
    TransformStamped::default()
);

/// `geometry_msgs/Twist`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Twist {
    /// Linear velocity, m/s.
    pub linear: Vector3,
    /// Angular velocity, rad/s.
    pub angular: Vector3,
}
ros_msg!(Twist, "geometry_msgs", "Twist", Twist::default());

/// `tf2_msgs/TFMessage` (the `/tf` topic).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename = "TFMessage")]
pub struct TfMessage {
    /// The transforms.
    pub transforms: Vec<TransformStamped>,
}
ros_msg!(
    TfMessage,
    "tf2_msgs",
    "TFMessage",
    TfMessage {
        transforms: vec![TransformStamped::default()]
    }
);

/// `trajectory_msgs/JointTrajectoryPoint`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct JointTrajectoryPoint {
    /// Joint positions (rad or m), in `joint_names` order.
    pub positions: Vec<f64>,
    /// Joint velocities; empty when not given.
    pub velocities: Vec<f64>,
    /// Joint accelerations; empty when not given.
    pub accelerations: Vec<f64>,
    /// Joint efforts; empty when not given.
    pub effort: Vec<f64>,
    /// When this point is reached, from the header stamp.
    pub time_from_start: Duration,
}
ros_msg!(
    JointTrajectoryPoint,
    "trajectory_msgs",
    "JointTrajectoryPoint",
    JointTrajectoryPoint {
        positions: vec![0.0],
        velocities: vec![0.0],
        accelerations: vec![0.0],
        effort: vec![0.0],
        time_from_start: Duration::default(),
    }
);

/// `trajectory_msgs/JointTrajectory`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct JointTrajectory {
    /// Start time (0: on receipt) and frame.
    pub header: Header,
    /// The joints, in the points' column order.
    pub joint_names: Vec<String>,
    /// The points, in time order.
    pub points: Vec<JointTrajectoryPoint>,
}
ros_msg!(
    JointTrajectory,
    "trajectory_msgs",
    "JointTrajectory",
    JointTrajectory {
        header: Header::default(),
        joint_names: vec!["j".into()],
        points: vec![JointTrajectoryPoint::sample()],
    }
);

/// `trajectory_msgs/MultiDOFJointTrajectoryPoint`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename = "MultiDOFJointTrajectoryPoint")]
pub struct MultiDofJointTrajectoryPoint {
    /// One pose per joint, in `joint_names` order.
    pub transforms: Vec<Transform>,
    /// One twist per joint; empty when not given.
    pub velocities: Vec<Twist>,
    /// One acceleration per joint; empty when not given.
    pub accelerations: Vec<Twist>,
    /// When this point is reached, from the header stamp.
    pub time_from_start: Duration,
}
ros_msg!(
    MultiDofJointTrajectoryPoint,
    "trajectory_msgs",
    "MultiDOFJointTrajectoryPoint",
    MultiDofJointTrajectoryPoint {
        transforms: vec![Transform::default()],
        velocities: vec![Twist::default()],
        accelerations: vec![Twist::default()],
        time_from_start: Duration::default(),
    }
);

/// `trajectory_msgs/MultiDOFJointTrajectory` (the root trajectory: one multi-DOF joint, the
/// floating base).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename = "MultiDOFJointTrajectory")]
pub struct MultiDofJointTrajectory {
    /// Start time (0: on receipt) and frame.
    pub header: Header,
    /// The multi-DOF joints (here: the root link).
    pub joint_names: Vec<String>,
    /// The points, in time order.
    pub points: Vec<MultiDofJointTrajectoryPoint>,
}
ros_msg!(
    MultiDofJointTrajectory,
    "trajectory_msgs",
    "MultiDOFJointTrajectory",
    MultiDofJointTrajectory {
        header: Header::default(),
        joint_names: vec!["j".into()],
        points: vec![MultiDofJointTrajectoryPoint::sample()],
    }
);

/// `sensor_msgs/JointState`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct JointState {
    /// Stamp of the state.
    pub header: Header,
    /// Joint names.
    pub name: Vec<String>,
    /// Positions (rad or m), in `name` order.
    pub position: Vec<f64>,
    /// Velocities; empty when not given.
    pub velocity: Vec<f64>,
    /// Efforts; empty when not given.
    pub effort: Vec<f64>,
}
ros_msg!(
    JointState,
    "sensor_msgs",
    "JointState",
    JointState {
        header: Header::default(),
        name: vec!["j".into()],
        position: vec![0.0],
        velocity: vec![0.0],
        effort: vec![0.0],
    }
);

/// `diagnostic_msgs/KeyValue`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct KeyValue {
    /// The value's name.
    pub key: String,
    /// The value, as text.
    pub value: String,
}
ros_msg!(KeyValue, "diagnostic_msgs", "KeyValue", KeyValue::default());

/// `diagnostic_msgs/DiagnosticStatus` (`level`: OK=0, WARN=1, ERROR=2, STALE=3).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct DiagnosticStatus {
    /// OK, WARN, ERROR or STALE.
    pub level: u8,
    /// What is reported on.
    pub name: String,
    /// A one-line summary.
    pub message: String,
    /// The hardware it runs on.
    pub hardware_id: String,
    /// The details.
    pub values: Vec<KeyValue>,
}
impl DiagnosticStatus {
    /// `level`: all well.
    pub const OK: u8 = 0;
    /// `level`: a warning.
    pub const WARN: u8 = 1;
    /// `level`: an error.
    pub const ERROR: u8 = 2;
}
ros_msg!(
    DiagnosticStatus,
    "diagnostic_msgs",
    "DiagnosticStatus",
    DiagnosticStatus {
        values: vec![KeyValue::default()],
        ..Default::default()
    }
);

/// `diagnostic_msgs/DiagnosticArray`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct DiagnosticArray {
    /// When the statuses were taken.
    pub header: Header,
    /// One status per component.
    pub status: Vec<DiagnosticStatus>,
}
ros_msg!(
    DiagnosticArray,
    "diagnostic_msgs",
    "DiagnosticArray",
    DiagnosticArray {
        header: Header::default(),
        status: vec![DiagnosticStatus::sample()],
    }
);

/// `reindiffuse_msgs/MotionGoal` (`msg/msg/MotionGoal.msg`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MotionGoal {
    /// The caller's id, echoed in the result; empty: the node assigns `goal-<n>`.
    pub goal_id: String,
    /// What the motion should show.
    pub text: String,
    /// Length of the motion, seconds, in (0, 9.8].
    pub duration_s: f32,
    /// Seed of the sampling noise (negative: the node picks one).
    pub seed: i64,
    /// Candidates to generate (0: `num_candidates`).
    pub num_candidates: u32,
    /// Classifier-free guidance scale (0: the node's).
    pub guidance: f32,
}
ros_msg!(
    MotionGoal,
    "reindiffuse_msgs",
    "MotionGoal",
    MotionGoal::default()
);

/// `reindiffuse_msgs/PhysicsReport` (`msg/msg/PhysicsReport.msg`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PhysicsReport {
    /// Foot skate ratio of the generated joints.
    pub skate_ratio: f32,
    /// Floating sum over frames, metres.
    pub float_m: f32,
    /// Ground penetration sum over frames, metres.
    pub penetrate_m: f32,
    /// Ground clipping sum over frames, metres.
    pub clip_m: f32,
    /// Whether the rapier ground scene ran.
    pub rapier_checked: bool,
    /// Frames with a robot link in the ground.
    pub rapier_penetrating_frames: u32,
    /// Deepest link in the ground, metres.
    pub rapier_max_penetration_m: f32,
    /// Frames with links intersecting each other.
    pub rapier_self_collision_frames: u32,
    /// Whether the candidate passed the gate.
    pub passed: bool,
    /// The candidate's score (higher is better).
    pub reward: f32,
    /// Which checker judged it.
    pub checker: String,
    /// Whether the robot dynamics check ran (joint-mapped robots).
    pub dynamics_checked: bool,
    /// Its verdict.
    pub dynamics_feasible: bool,
    /// Fraction of contact frames with the ZMP outside the support.
    pub zmp_outside_fraction: f32,
    /// Fraction of frames whose residual force is over its bound.
    pub residual_over_fraction: f32,
    /// Largest joint torque over its URDF effort limit.
    pub max_effort_ratio: f32,
    /// Whether the balance filter's trajectory was published.
    pub balance_filtered: bool,
}

impl PhysicsReport {
    /// The message of a pipeline verdict (`passed` by the gate, judged by `checker`): the one
    /// conversion between the two.
    pub fn from_check(r: &crate::pipeline::CheckReport, passed: bool, checker: String) -> Self {
        PhysicsReport {
            skate_ratio: r.skate_ratio,
            float_m: r.float_m,
            penetrate_m: r.penetrate_m,
            clip_m: r.clip_m,
            rapier_checked: r.rapier_checked,
            rapier_penetrating_frames: r.rapier_penetrating_frames,
            rapier_max_penetration_m: r.rapier_max_penetration_m,
            rapier_self_collision_frames: r.rapier_self_collision_frames,
            passed,
            reward: r.reward,
            checker,
            dynamics_checked: r.dynamics_checked,
            dynamics_feasible: r.dynamics_feasible,
            zmp_outside_fraction: r.zmp_outside_fraction,
            residual_over_fraction: r.residual_over_fraction,
            max_effort_ratio: r.max_effort_ratio,
            balance_filtered: r.balance_filtered,
        }
    }
}
ros_msg!(
    PhysicsReport,
    "reindiffuse_msgs",
    "PhysicsReport",
    PhysicsReport::default()
);

/// `reindiffuse_msgs/Timings` (`msg/msg/Timings.msg`), seconds.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Timings {
    /// Waiting in the queue, seconds.
    pub queue_s: f64,
    /// Generating the candidates, seconds.
    pub generate_s: f64,
    /// Retargeting, seconds.
    pub retarget_s: f64,
    /// Checking, seconds.
    pub check_s: f64,
    /// Receipt to result, seconds.
    pub total_s: f64,
}
ros_msg!(Timings, "reindiffuse_msgs", "Timings", Timings::default());

/// `reindiffuse_msgs/MotionResult` (`msg/msg/MotionResult.msg`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MotionResult {
    /// When the result was made.
    pub header: Header,
    /// The goal's id.
    pub goal_id: String,
    /// The goal's text.
    pub text: String,
    /// One of the `STATUS_*` constants.
    pub status: u8,
    /// Why, in words.
    pub status_message: String,
    /// The motion source that generated it.
    pub generator: String,
    /// Candidates generated.
    pub candidates_tried: u32,
    /// The chosen candidate's joint trajectory.
    pub trajectory: JointTrajectory,
    /// The root link's pose per trajectory point.
    pub root_poses: Vec<Pose>,
    /// The chosen candidate's physics verdict.
    pub physics: PhysicsReport,
    /// Where the time went.
    pub timings: Timings,
    /// Whether the prompt's coverage was computed (the checkpoint ships a caption index,
    /// `eval::coverage::CaptionIndex`); false: unknown, and `covered` is false.
    pub coverage_known: bool,
    /// The prompt is near a training caption and, once sampled, the motion shows the family it
    /// names (`eval::coverage::Coverage::covered`).
    pub covered: bool,
    /// Cosine of the nearest training caption in the text encoder's space (0 when unknown).
    pub coverage_nearest_cosine: f32,
    /// Why the prompt is not covered (empty when covered or unknown).
    pub coverage_reason: String,
}

impl MotionResult {
    /// The best candidate passed the gate.
    pub const STATUS_OK: u8 = 0;
    /// Invalid goal.
    pub const STATUS_REJECTED: u8 = 1;
    /// Queue full.
    pub const STATUS_BUSY: u8 = 2;
    /// Generation/retarget/check error, or shutdown before the goal ran.
    pub const STATUS_FAILED: u8 = 3;
    /// No candidate passed the gate; the best by reward is attached.
    pub const STATUS_GATE_FAILED: u8 = 4;
    /// Cancelled through the action `/generate_motion` before or while it was generated.
    pub const STATUS_CANCELED: u8 = 5;

    /// Name of a status code, for logs and the CLI.
    pub fn status_name(code: u8) -> &'static str {
        match code {
            Self::STATUS_OK => "OK",
            Self::STATUS_REJECTED => "REJECTED",
            Self::STATUS_BUSY => "BUSY",
            Self::STATUS_FAILED => "FAILED",
            Self::STATUS_GATE_FAILED => "GATE_FAILED",
            Self::STATUS_CANCELED => "CANCELED",
            _ => "UNKNOWN",
        }
    }
}
ros_msg!(
    MotionResult,
    "reindiffuse_msgs",
    "MotionResult",
    MotionResult {
        trajectory: JointTrajectory::sample(),
        root_poses: vec![Pose::default()],
        ..Default::default()
    }
);

/// The goal of the action `reindiffuse_msgs/action/GenerateMotion` (`msg/action/GenerateMotion.action`,
/// first section): the fields of a `MotionGoal` but the id (the action's goal UUID is the id).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct GenerateMotionGoal {
    /// What the motion should show.
    pub text: String,
    /// Length of the motion, seconds, in (0, 9.8].
    pub duration_s: f32,
    /// Seed of the sampling noise (negative: the node picks one).
    pub seed: i64,
    /// Classifier-free guidance scale (0: the node's).
    pub guidance: f32,
    /// Candidates to generate (0: `num_candidates`).
    pub num_candidates: u32,
}
impl ros2_client::Message for GenerateMotionGoal {}

impl GenerateMotionGoal {
    /// The same goal as a `MotionGoal` with id `goal_id`, validated by the topic goals' rules.
    pub fn to_motion_goal(&self, goal_id: String) -> MotionGoal {
        MotionGoal {
            goal_id,
            text: self.text.clone(),
            duration_s: self.duration_s,
            seed: self.seed,
            num_candidates: self.num_candidates,
            guidance: self.guidance,
        }
    }
}

/// The result of `GenerateMotion` (second section): the goal's `MotionResult` and the joint
/// trajectory as published on `/motion_trajectory` (empty when none was published).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct GenerateMotionResult {
    /// The goal's result.
    pub result: MotionResult,
    /// The trajectory as published (empty when none was).
    pub trajectory: JointTrajectory,
}
impl ros2_client::Message for GenerateMotionResult {}

/// The feedback of `GenerateMotion` (third section).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct GenerateMotionFeedback {
    /// `queued`, `sampling` or `checking`.
    pub stage: String,
    /// The candidate sampled or checked (0-based).
    pub candidate: u32,
    /// Candidates in all.
    pub num_candidates: u32,
    /// Denoising steps done.
    pub step: u32,
    /// Denoising steps per candidate.
    pub total_steps: u32,
}
impl ros2_client::Message for GenerateMotionFeedback {}

/// `rosgraph_msgs/Clock`: a simulator's time on `/clock`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Clock {
    /// The simulator's time.
    pub clock: Time,
}
ros_msg!(Clock, "rosgraph_msgs", "Clock", Clock::default());

#[cfg(test)]
mod tests {
    use super::PhysicsReport;
    use crate::pipeline::CheckReport;

    #[test]
    fn a_physics_report_carries_the_verdict_field_for_field() {
        let r = CheckReport {
            frames: 80,
            skate_ratio: 0.1,
            penetrate_m: 0.25,
            rapier_checked: true,
            rapier_max_penetration_m: 0.03,
            dynamics_checked: true,
            dynamics_feasible: false,
            zmp_outside_fraction: 0.4,
            max_effort_ratio: 1.5,
            reward: -0.2,
            ..CheckReport::default()
        };
        let m = PhysicsReport::from_check(&r, false, "rapier".into());
        assert!(m.rapier_checked && m.dynamics_checked && !m.dynamics_feasible && !m.passed);
        assert!(!m.balance_filtered);
        assert_eq!(
            (m.skate_ratio, m.penetrate_m, m.rapier_max_penetration_m),
            (0.1, 0.25, 0.03)
        );
        assert_eq!(
            (m.zmp_outside_fraction, m.max_effort_ratio, m.reward),
            (0.4, 1.5, -0.2)
        );
        assert_eq!(m.checker, "rapier");
    }
}
