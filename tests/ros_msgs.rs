//! The Rust wire structs match the `.msg` files field for field: ours in `msg/msg/`, and the
//! standard ones in the ROS packages installed in the test venv (`$REINDIFFUSE_PYTHON`'s prefix
//! `share/<pkg>/msg/`). The layout is read through serde, i.e. what the CDR encoder writes.
use reindiffuse::ros::msgs::*;
#[path = "common/schema.rs"]
mod schema;
use schema::{layout, parse_msg};
use std::path::{Path, PathBuf};

fn check<M: RosMsg + serde::Serialize>(dir: &Path) {
    let (top, structs) = layout(&M::sample()).unwrap();
    assert_eq!(top, M::NAME, "serde name of {}", M::NAME);
    let file = dir.join(format!("{}.msg", M::NAME));
    let text = std::fs::read_to_string(&file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
    let want = parse_msg(&text).unwrap();
    assert_eq!(structs[M::NAME], want, "{} vs {}", M::NAME, file.display());
}

#[test]
fn reindiffuse_msgs_match_the_msg_files() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("msg/msg");
    check::<MotionGoal>(&dir);
    check::<MotionResult>(&dir);
    check::<PhysicsReport>(&dir);
    check::<Timings>(&dir);
    // Every .msg file of the package has a struct and is listed in CMakeLists.txt.
    let cmake = std::fs::read_to_string(dir.parent().unwrap().join("CMakeLists.txt")).unwrap();
    for e in std::fs::read_dir(&dir).unwrap() {
        let name = e.unwrap().file_name().into_string().unwrap();
        assert!(
            [
                "MotionGoal.msg",
                "MotionResult.msg",
                "PhysicsReport.msg",
                "Timings.msg"
            ]
            .contains(&name.as_str()),
            "{name} has no Rust struct"
        );
        assert!(
            cmake.contains(&format!("\"msg/{name}\"")),
            "{name} missing from CMakeLists.txt"
        );
    }
}

/// The action's three sections (goal, result, feedback) match their wire structs, and the
/// action is in CMakeLists.txt (with action_msgs, which rosidl needs for actions).
#[test]
fn the_generate_motion_action_matches_its_structs() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("msg");
    let text = std::fs::read_to_string(dir.join("action/GenerateMotion.action")).unwrap();
    let sections: Vec<&str> = text.split("\n---\n").collect();
    assert_eq!(sections.len(), 3, "goal, result, feedback");
    let result = GenerateMotionResult {
        result: MotionResult::sample(),
        trajectory: JointTrajectory::sample(),
    };
    for (section, (name, structs)) in sections.iter().zip([
        layout(&GenerateMotionGoal::default()).unwrap(),
        layout(&result).unwrap(),
        layout(&GenerateMotionFeedback::default()).unwrap(),
    ]) {
        assert_eq!(structs[&name], parse_msg(section).unwrap(), "{name}");
    }
    let cmake = std::fs::read_to_string(dir.join("CMakeLists.txt")).unwrap();
    assert!(cmake.contains("\"action/GenerateMotion.action\""));
    assert!(cmake.contains("DEPENDENCIES action_msgs"));
    let package = std::fs::read_to_string(dir.join("package.xml")).unwrap();
    assert!(package.contains("<depend>action_msgs</depend>"));
}

#[test]
fn result_status_constants_match_the_msg_file() {
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("msg/msg/MotionResult.msg"),
    )
    .unwrap();
    for (name, code) in [
        ("STATUS_OK", MotionResult::STATUS_OK),
        ("STATUS_REJECTED", MotionResult::STATUS_REJECTED),
        ("STATUS_BUSY", MotionResult::STATUS_BUSY),
        ("STATUS_FAILED", MotionResult::STATUS_FAILED),
        ("STATUS_GATE_FAILED", MotionResult::STATUS_GATE_FAILED),
        ("STATUS_CANCELED", MotionResult::STATUS_CANCELED),
    ] {
        assert!(
            text.contains(&format!("uint8 {name}={code}\n")),
            "{name}={code} not in MotionResult.msg"
        );
    }
}

fn ros_share() -> Option<PathBuf> {
    let py = std::env::var("REINDIFFUSE_PYTHON").ok()?;
    let prefix = Path::new(&py).parent()?.parent()?.to_path_buf();
    Some(prefix.join("share"))
}

#[test]
fn standard_msgs_match_the_installed_ros_packages() {
    let Some(share) = ros_share() else {
        eprintln!(
            "skipped: REINDIFFUSE_PYTHON is unset (the ROS message packages live in its venv)"
        );
        return;
    };
    if !share.join("std_msgs/msg").is_dir() {
        eprintln!("skipped: {} has no ROS message packages", share.display());
        return;
    }
    check::<StringMsg>(&share.join("std_msgs/msg"));
    check::<Header>(&share.join("std_msgs/msg"));
    check::<Time>(&share.join("builtin_interfaces/msg"));
    check::<Duration>(&share.join("builtin_interfaces/msg"));
    check::<Point>(&share.join("geometry_msgs/msg"));
    check::<Vector3>(&share.join("geometry_msgs/msg"));
    check::<Quaternion>(&share.join("geometry_msgs/msg"));
    check::<Pose>(&share.join("geometry_msgs/msg"));
    check::<Transform>(&share.join("geometry_msgs/msg"));
    check::<TransformStamped>(&share.join("geometry_msgs/msg"));
    check::<JointTrajectory>(&share.join("trajectory_msgs/msg"));
    check::<JointTrajectoryPoint>(&share.join("trajectory_msgs/msg"));
    check::<Twist>(&share.join("geometry_msgs/msg"));
    check::<MultiDofJointTrajectory>(&share.join("trajectory_msgs/msg"));
    check::<MultiDofJointTrajectoryPoint>(&share.join("trajectory_msgs/msg"));
    check::<JointState>(&share.join("sensor_msgs/msg"));
    check::<KeyValue>(&share.join("diagnostic_msgs/msg"));
    check::<DiagnosticStatus>(&share.join("diagnostic_msgs/msg"));
    check::<DiagnosticArray>(&share.join("diagnostic_msgs/msg"));
    check::<Clock>(&share.join("rosgraph_msgs/msg"));
}
