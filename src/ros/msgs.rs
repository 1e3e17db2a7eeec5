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
    pub sec: i32,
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
    pub sec: i32,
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
    pub stamp: Time,
    pub frame_id: String,
}
ros_msg!(Header, "std_msgs", "Header", Header::default());

/// `geometry_msgs/Point`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Point {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}
ros_msg!(Point, "geometry_msgs", "Point", Point::default());

/// `geometry_msgs/Vector3`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Vector3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}
ros_msg!(Vector3, "geometry_msgs", "Vector3", Vector3::default());

/// `geometry_msgs/Quaternion` (x, y, z, w).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    pub x: f64,
    pub y: f64,
    pub z: f64,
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
    pub position: Point,
    pub orientation: Quaternion,
}
ros_msg!(Pose, "geometry_msgs", "Pose", Pose::default());

/// `geometry_msgs/Transform`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Transform {
    pub translation: Vector3,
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
    pub header: Header,
    pub child_frame_id: String,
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
    pub linear: Vector3,
    pub angular: Vector3,
}
ros_msg!(Twist, "geometry_msgs", "Twist", Twist::default());

/// `tf2_msgs/TFMessage` (the `/tf` topic).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename = "TFMessage")]
pub struct TfMessage {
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
    pub positions: Vec<f64>,
    pub velocities: Vec<f64>,
    pub accelerations: Vec<f64>,
    pub effort: Vec<f64>,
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
    pub header: Header,
    pub joint_names: Vec<String>,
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
    pub transforms: Vec<Transform>,
    pub velocities: Vec<Twist>,
    pub accelerations: Vec<Twist>,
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
    pub header: Header,
    pub joint_names: Vec<String>,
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
    pub header: Header,
    pub name: Vec<String>,
    pub position: Vec<f64>,
    pub velocity: Vec<f64>,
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
    pub key: String,
    pub value: String,
}
ros_msg!(KeyValue, "diagnostic_msgs", "KeyValue", KeyValue::default());

/// `diagnostic_msgs/DiagnosticStatus` (`level`: OK=0, WARN=1, ERROR=2, STALE=3).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct DiagnosticStatus {
    pub level: u8,
    pub name: String,
    pub message: String,
    pub hardware_id: String,
    pub values: Vec<KeyValue>,
}
impl DiagnosticStatus {
    pub const OK: u8 = 0;
    pub const WARN: u8 = 1;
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
    pub header: Header,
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
    pub goal_id: String,
    pub text: String,
    pub duration_s: f32,
    pub seed: i64,
    pub num_candidates: u32,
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
    pub skate_ratio: f32,
    pub float_m: f32,
    pub penetrate_m: f32,
    pub clip_m: f32,
    pub rapier_checked: bool,
    pub rapier_penetrating_frames: u32,
    pub rapier_max_penetration_m: f32,
    pub rapier_self_collision_frames: u32,
    pub passed: bool,
    pub reward: f32,
    pub checker: String,
    pub dynamics_checked: bool,
    pub dynamics_feasible: bool,
    pub zmp_outside_fraction: f32,
    pub residual_over_fraction: f32,
    pub max_effort_ratio: f32,
    pub balance_filtered: bool,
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
    pub queue_s: f64,
    pub generate_s: f64,
    pub retarget_s: f64,
    pub check_s: f64,
    pub total_s: f64,
}
ros_msg!(Timings, "reindiffuse_msgs", "Timings", Timings::default());

/// `reindiffuse_msgs/MotionResult` (`msg/msg/MotionResult.msg`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MotionResult {
    pub header: Header,
    pub goal_id: String,
    pub text: String,
    pub status: u8,
    pub status_message: String,
    pub generator: String,
    pub candidates_tried: u32,
    pub trajectory: JointTrajectory,
    pub root_poses: Vec<Pose>,
    pub physics: PhysicsReport,
    pub timings: Timings,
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
    pub text: String,
    pub duration_s: f32,
    pub seed: i64,
    pub guidance: f32,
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
    pub result: MotionResult,
    pub trajectory: JointTrajectory,
}
impl ros2_client::Message for GenerateMotionResult {}

/// The feedback of `GenerateMotion` (third section).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct GenerateMotionFeedback {
    pub stage: String,
    pub candidate: u32,
    pub num_candidates: u32,
    pub step: u32,
    pub total_steps: u32,
}
impl ros2_client::Message for GenerateMotionFeedback {}

/// `rosgraph_msgs/Clock`: a simulator's time on `/clock`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Clock {
    pub clock: Time,
}
ros_msg!(Clock, "rosgraph_msgs", "Clock", Clock::default());
