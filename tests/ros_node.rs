//! `motion_node` against real ROS 2 peers: rclpy (Kilted, Fast DDS) and Cyclone DDS, from
//! `tests/py/ros_peer.py`. Run inside a loopback-only network namespace:
//! `bash scripts/test.sh --test ros_node`. Each test uses its own ROS_DOMAIN_ID, so they can run
//! in parallel. The peers wait for discovery and matching, never a fixed sleep. Tests needing the
//! Python peers skip (with a message) when REINDIFFUSE_PYTHON is unset.
mod common;
use common::ros::*;
use serde_json::Value;

use std::path::Path;
use std::process::Command;

#[test]
fn rclpy_goal_gives_a_checked_trajectory_and_the_graph_shows_the_node() {
    let Some(h) = Harness::with_python(61) else {
        return;
    };
    let node = h.start(&[]);
    let v = h.peer(&[
        "trajectory",
        "--text",
        "a person walks forward",
        "--timeout",
        "60",
    ]);
    let names: Vec<&str> = v["joint_names"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_str().unwrap())
        .collect();
    let movable = movable_joints();
    assert_eq!(
        names, movable,
        "trajectory joints are the URDF's movable joints, in order"
    );
    // Default duration 4 s at 20 fps.
    let points = v["points"].as_u64().unwrap() as usize;
    assert_eq!(points, 80);
    times_ok(v["times"].as_array().unwrap(), points);
    let dofs = Some(movable.len() as u64);
    assert!(all_counts(&v["n_positions"], dofs));
    assert!(all_counts(&v["n_velocities"], dofs));
    assert_eq!(v["finite"], Value::Bool(true));
    assert_eq!(v["frame_id"], "world");
    assert_eq!(
        v["stamp_s"].as_f64(),
        Some(0.0),
        "header stamp 0: a joint_trajectory_controller starts it on receipt"
    );
    assert!(
        all_counts(&v["accelerations"], Some(0)),
        "no accelerations by default"
    );
    // The floating base on /motion_root_trajectory: one point per joint-trajectory point.
    let root = &v["root"];
    assert_eq!(root["frame_id"], "odom");
    assert_eq!(root["stamp_s"].as_f64(), Some(0.0));
    assert_eq!(root["joint_names"], serde_json::json!([root_link()]));
    assert_eq!(root["points"].as_u64(), Some(points as u64));
    times_ok(root["times"].as_array().unwrap(), points);
    for k in ["n_transforms", "n_velocities"] {
        assert!(all_counts(&root[k], Some(1)), "{k}: {root}");
    }
    assert_eq!(root["finite"], Value::Bool(true));
    let urdf = std::fs::read_to_string(urdf_path()).unwrap();
    assert_eq!(
        v["robot_description"].as_str().unwrap(),
        urdf,
        "latched /robot_description is the URDF"
    );
    let d = &v["diagnostics"];
    assert_eq!(d["message"], "stand-in generator, no model loaded");
    for k in ["device", "model", "queue_depth", "last_latency_s"] {
        assert!(d["values"].get(k).is_some(), "diagnostics lack {k}: {d}");
    }
    assert!(v["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .any(|n| n == "motion_node"));
    let types = &v["topic_types"];
    for (topic, ty) in [
        ("/motion_goal", "std_msgs/msg/String"),
        ("/motion_goal_ex", "reindiffuse_msgs/msg/MotionGoal"),
        ("/motion_trajectory", "trajectory_msgs/msg/JointTrajectory"),
        (
            "/motion_root_trajectory",
            "trajectory_msgs/msg/MultiDOFJointTrajectory",
        ),
        ("/motion_result", "reindiffuse_msgs/msg/MotionResult"),
        ("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray"),
        ("/robot_description", "std_msgs/msg/String"),
    ] {
        assert_eq!(types[topic][0], ty, "graph type of {topic}: {types}");
    }
    let (status, log) = node.stop();
    assert!(status.success(), "motion_node exit {status}: {log}");
    assert!(
        log.contains("SIGTERM") && log.contains("shut down: 1 goals, 1 ok"),
        "{log}"
    );
}

#[test]
fn remapped_topics_under_a_namespace_are_what_rclpy_finds() {
    let Some(h) = Harness::with_python(68) else {
        return;
    };
    // A namespaced robot: the node's relative topic names, and relative remap rules and
    // targets, resolve under __ns; /diagnostics stays global.
    let node = h.start_with(
        &[],
        &[
            "-r",
            "__ns:=/robot1",
            "-r",
            "motion_goal:=goal",
            "--remap",
            "/robot1/motion_trajectory:=/robot1/trajectory",
            "-r",
            "motion_node:motion_root_trajectory:=root_trajectory",
        ],
    );
    let v = h.peer(&[
        "trajectory",
        "--goal-topic",
        "/robot1/goal",
        "--trajectory-topic",
        "/robot1/trajectory",
        "--root-topic",
        "/robot1/root_trajectory",
        "--description-topic",
        "/robot1/robot_description",
        "--timeout",
        "60",
    ]);
    assert_eq!(v["points"].as_u64(), Some(80));
    assert_eq!(v["root"]["points"].as_u64(), Some(80));
    let types = &v["topic_types"];
    assert_eq!(types["/robot1/goal"][0], "std_msgs/msg/String", "{types}");
    assert_eq!(
        types["/robot1/trajectory"][0],
        "trajectory_msgs/msg/JointTrajectory"
    );
    for (topic, ty) in [
        ("/robot1/motion_result", "reindiffuse_msgs/msg/MotionResult"),
        ("/robot1/motion_goal_ex", "reindiffuse_msgs/msg/MotionGoal"),
        ("/robot1/robot_description", "std_msgs/msg/String"),
        ("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray"),
    ] {
        assert_eq!(types[topic][0], ty, "{topic}: {types}");
    }
    for gone in [
        "/motion_goal",
        "/robot1/motion_goal",
        "/motion_trajectory",
        "/motion_root_trajectory",
        "/motion_result",
        "/robot_description",
    ] {
        assert!(types.get(gone).is_none(), "{gone} is still there: {types}");
    }
    // The log reaches /rosout under rcl's logger name for the namespaced node.
    let rosout = v["rosout"].as_array().unwrap();
    assert!(
        rosout.iter().any(|l| l[0] == "robot1.motion_node"
            && l[1] == 20
            && l[2].as_str().unwrap().contains("queued")),
        "{rosout:?}"
    );
    let (status, log) = node.stop();
    assert!(status.success(), "motion_node exit {status}: {log}");
}

#[test]
fn cyclone_decodes_results_and_bad_goals_are_rejected() {
    let Some(h) = Harness::with_python(62) else {
        return;
    };
    let node = h.start(&[]);
    let v = h.peer(&["goal_ex", "--timeout", "60"]);
    let r = &v["results"];
    for (id, why) in [
        ("cyc-zero", "duration_s = 0"),
        ("cyc-neg", "duration_s = -1"),
        ("cyc-long", "duration_s = 9.81"),
        ("cyc-nan", "duration_s = NaN"),
        ("cyc-empty", "text is empty"),
    ] {
        assert_eq!(r[id]["status"], 1, "{id} not REJECTED: {}", r[id]);
        assert!(
            r[id]["status_message"].as_str().unwrap().contains(why),
            "{id}: {}",
            r[id]["status_message"]
        );
        assert_eq!(r[id]["points"], 0);
    }
    let ok = &r["cyc-ok"];
    assert_eq!(ok["status"], 0, "{ok}");
    assert_eq!(ok["text"], "a person runs");
    assert_eq!(ok["points"], 40, "2 s at 20 fps");
    assert_eq!(ok["root_poses"], 40);
    times_ok(ok["times"].as_array().unwrap(), 40);
    assert_eq!(ok["finite"], Value::Bool(true));
    assert_eq!(ok["generator"], "stand-in generator, no model loaded");
    assert!(
        ok["physics"]["checker"]
            .as_str()
            .unwrap()
            .contains("rapier"),
        "{ok}"
    );
    assert_eq!(ok["physics"]["rapier_checked"], Value::Bool(true), "{ok}");
    assert_eq!(ok["physics"]["passed"], Value::Bool(true));
    assert!(
        ok["timings"]["total_s"].as_f64().unwrap() >= ok["timings"]["queue_s"].as_f64().unwrap()
    );
    let (status, log) = node.stop();
    assert!(status.success(), "{log}");
}

#[test]
fn flood_gets_busy_answers_every_goal_one_result_and_the_node_keeps_serving() {
    let Some(h) = Harness::with_python(63) else {
        return;
    };
    // 50 ms per candidate and a queue of 2: a burst of 40 must overflow. The topics' keep-last
    // depth must hold the burst (45 goals, 45 results): with the default 10 a loaded machine
    // drops a goal or a result before it is taken (seen once in `make test` beside a build).
    let node = h.start(&["queue_size:=2", "stand_in.delay_s:=0.05", "qos.depth:=100"]);
    let v = h.peer(&["flood", "--n", "40", "--timeout", "60"]);
    let results = v["results"].as_array().unwrap();
    let sent = v["sent"].as_u64().unwrap() as usize;
    if results.len() != sent {
        // Which goal went unanswered; the node logs each goal it queued and each result it
        // could not publish.
        let texts: Vec<&Value> = results.iter().map(|r| &r["text"]).collect();
        let (_, log) = node.stop();
        panic!(
            "one result per goal: {} for {sent}: {texts:?}\nnode log:\n{log}",
            results.len()
        );
    }
    let mut texts: Vec<&str> = results
        .iter()
        .map(|r| r["text"].as_str().unwrap())
        .collect();
    texts.sort();
    texts.dedup();
    assert_eq!(
        texts.len(),
        sent,
        "every goal answered once (texts are distinct)"
    );
    let count = |s: u64| results.iter().filter(|r| r["status"] == s).count();
    assert_eq!(count(1), 5, "the five bad texts are REJECTED");
    assert!(
        count(2) >= 20,
        "BUSY answers when the queue is full: {}",
        count(2)
    );
    assert!(count(0) >= 2, "queued goals are served: {}", count(0));
    assert_eq!(
        count(0) + count(1) + count(2),
        sent,
        "no FAILED or GATE_FAILED"
    );
    for r in results.iter().filter(|r| r["status"] == 2) {
        assert!(r["status_message"].as_str().unwrap().contains("queue full"));
    }
    let after = v["after"].as_array().unwrap();
    assert_eq!(after.len(), 1);
    assert_eq!(
        after[0]["status"], 0,
        "the node keeps serving after the flood: {}",
        after[0]
    );
    let (status, log) = node.stop();
    assert!(status.success(), "{log}");
}

#[test]
fn playback_publishes_real_time_joint_states_and_tf() {
    let Some(h) = Harness::with_python(64) else {
        return;
    };
    let node = h.start(&["playback:=true"]);
    let v = h.peer(&["playback", "--timeout", "60"]);
    let count = v["count"].as_u64().unwrap();
    let span = v["span_s"].as_f64().unwrap();
    let rate = (count - 1) as f64 / span;
    assert!(
        (12.0..=28.0).contains(&rate),
        "joint_states at {rate:.1} Hz, expected ~20 (real time)"
    );
    assert!(
        v["distinct_positions"].as_u64().unwrap() > 5,
        "the replay moves"
    );
    let names: Vec<&str> = v["names"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_str().unwrap())
        .collect();
    assert_eq!(names, movable_joints());
    assert_eq!(v["topic_types"]["/tf"][0], "tf2_msgs/msg/TFMessage");
    assert_eq!(
        v["topic_types"]["/joint_states"][0],
        "sensor_msgs/msg/JointState"
    );
    let (status, _) = node.stop();
    assert!(status.success());
}

#[test]
fn goal_cli_waits_for_the_result() {
    let Some(h) = Harness::new(65) else {
        return;
    };
    let node = h.start(&[]);
    let r = h.goal_cli(&["--goal-id", "cli-1"]);
    assert_eq!(r["goal_id"], "cli-1");
    assert_eq!(r["status"], 0);
    assert_eq!(r["trajectory"]["points"].as_array().unwrap().len(), 60);
    // A rejected goal makes the CLI fail with the reason.
    let bad = Command::new(env!("CARGO_BIN_EXE_reindiffuse"))
        .args(["goal", "walk", "--wait", "--duration-s", "20"])
        .env("ROS_DOMAIN_ID", h.domain.to_string())
        .output()
        .unwrap();
    assert!(!bad.status.success());
    assert!(
        String::from_utf8_lossy(&bad.stderr).contains("REJECTED"),
        "{}",
        String::from_utf8_lossy(&bad.stderr)
    );
    let (status, _) = node.stop();
    assert!(status.success());
}

/// `urdf/g1.yaml`'s robot: `robot_map` retargets onto it, resampled to `output_rate_hz`.
#[test]
fn robot_map_g1_at_50_hz_names_its_joints_and_publishes_its_urdf() {
    let Some(h) = Harness::new(67) else {
        return;
    };
    let map = Path::new(env!("CARGO_MANIFEST_DIR")).join("urdf/g1.yaml");
    let robot_map = format!("robot_map:={}", map.display());
    let node = h.start(&[
        &robot_map,
        "output_rate_hz:=50",
        "playback:=true",
        "trajectory_lead_s:=2.0",
        "trajectory_accelerations:=true",
    ]);
    g1_goal_result(&h.goal_cli(&[]));
    if let Some(py) = python() {
        g1_over_rclpy(&py, h.domain);
    }
    let (status, log) = node.stop();
    assert!(status.success(), "motion_node exit {status}: {log}");
    assert!(log.contains("robot g1_29dof_rev_1_0 (29 joints)"), "{log}");
}

/// The G1's 29 joints, in URDF order, none of the humanoid's.
fn assert_g1_joints(names: Vec<&str>) {
    assert_eq!(names.len(), 29, "{names:?}");
    assert_eq!(names[0], "left_hip_pitch_joint", "{names:?}");
    assert!(!names.contains(&movable_joints()[0].as_str()), "{names:?}");
}

/// Points 0.02 s apart from 0 (50 Hz).
fn assert_spaced_50_hz(times: Vec<f64>) {
    for (i, t) in times.iter().enumerate() {
        assert!(
            (t - i as f64 * 0.02).abs() < 1e-6,
            "point {i} at {t} s, not {} (50 Hz)",
            i as f64 * 0.02
        );
    }
}

/// Without ROS: the goal CLI's MotionResult of a 3 s goal on the G1 at 50 Hz (2.95 s at 20 fps:
/// 148 points), balance-filtered and checked.
fn g1_goal_result(r: &Value) {
    assert!(
        r["status"] == 0 || r["status"] == 4,
        "{}",
        r["status_message"]
    );
    let tr = &r["trajectory"];
    assert_g1_joints(
        tr["joint_names"]
            .as_array()
            .unwrap()
            .iter()
            .map(|n| n.as_str().unwrap())
            .collect(),
    );
    let points = tr["points"].as_array().unwrap();
    assert_eq!(points.len(), 148);
    assert_eq!(r["root_poses"].as_array().unwrap().len(), 148);
    assert_spaced_50_hz(
        points
            .iter()
            .map(|p| {
                let t = &p["time_from_start"];
                t["sec"].as_f64().unwrap() + t["nanosec"].as_f64().unwrap() * 1e-9
            })
            .collect(),
    );
    assert!(points
        .iter()
        .all(|p| p["positions"].as_array().unwrap().len() == 29));
    assert_eq!(r["physics"]["rapier_checked"], Value::Bool(true));
    // The G1 trajectory is the balance filter's (the default) and its dynamics are checked.
    assert_eq!(r["physics"]["dynamics_checked"], Value::Bool(true));
    assert_eq!(r["physics"]["balance_filtered"], Value::Bool(true));
    assert!(r["physics"]["max_effort_ratio"].as_f64().unwrap() > 0.0);
}

/// rclpy on `domain`: /motion_trajectory (the default 4 s goal: 198 points at 50 Hz, stamped
/// the publish time + 2 s), the latched /robot_description, diagnostics and playback at the
/// output rate.
fn g1_over_rclpy(py: &str, domain: u32) {
    let v = peer(
        py,
        domain,
        &[
            "trajectory",
            "--text",
            "a person walks forward",
            "--timeout",
            "60",
        ],
    );
    assert_g1_joints(
        v["joint_names"]
            .as_array()
            .unwrap()
            .iter()
            .map(|n| n.as_str().unwrap())
            .collect(),
    );
    // Default duration 4 s: 80 frames at 20 fps span 3.95 s, 198 points at 50 Hz.
    assert_eq!(v["points"].as_u64(), Some(198));
    assert_spaced_50_hz(
        v["times"]
            .as_array()
            .unwrap()
            .iter()
            .map(|t| t.as_f64().unwrap())
            .collect(),
    );
    assert!(all_counts(&v["n_positions"], Some(29)));
    assert!(
        all_counts(&v["accelerations"], Some(29)),
        "trajectory_accelerations:=true fills the accelerations"
    );
    assert_eq!(v["finite"], Value::Bool(true));
    // trajectory_lead_s:=2.0: stamped the time of publishing + 2 s, both trajectories.
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_secs_f64();
    let stamp = v["stamp_s"].as_f64().unwrap();
    let since_publish = now + 2.0 - stamp;
    assert!(
        (0.0..30.0).contains(&since_publish),
        "stamp {stamp}, now {now}: not the publish time + 2 s"
    );
    assert_eq!(v["root"]["stamp_s"], v["stamp_s"]);
    assert_eq!(v["root"]["joint_names"], serde_json::json!(["pelvis"]));
    assert_eq!(v["root"]["points"].as_u64(), Some(198));
    let desc = v["robot_description"].as_str().unwrap();
    assert!(
        desc.contains("g1_29dof_rev_1_0"),
        "{}",
        &desc[..desc.len().min(300)]
    );
    assert!(desc.contains("left_hip_pitch_joint"));
    let retargeter = v["diagnostics"]["values"]["retargeter"]
        .as_str()
        .unwrap_or("");
    assert!(
        retargeter.contains("g1.yaml") && retargeter.contains("50 Hz"),
        "{}",
        v["diagnostics"]
    );
    // Playback replays at the output rate with the G1's joints.
    let v = peer(py, domain, &["playback", "--timeout", "60"]);
    let rate = (v["count"].as_u64().unwrap() - 1) as f64 / v["span_s"].as_f64().unwrap();
    assert!(
        (30.0..=70.0).contains(&rate),
        "joint_states at {rate:.1} Hz, expected ~50 (the output rate)"
    );
    assert_g1_joints(
        v["names"]
            .as_array()
            .unwrap()
            .iter()
            .map(|n| n.as_str().unwrap())
            .collect(),
    );
}

#[test]
fn bad_start_up_stops_with_a_clear_message() {
    // These fail before any DDS participant is created, so they need no network namespace.
    let run = |args: &[&str]| {
        let out = Command::new(env!("CARGO_BIN_EXE_motion_node"))
            .args(args)
            .output()
            .unwrap();
        (
            out.status.code(),
            String::from_utf8_lossy(&out.stderr).to_string(),
        )
    };
    let (code, err) = run(&["--ros-args", "-p", "queue_sise:=3"]);
    assert_eq!(code, Some(1));
    assert!(err.contains("unknown parameter \"queue_sise\""), "{err}");
    let (code, err) = run(&["--ros-args", "-p", "num_candidates:=0"]);
    assert_eq!(code, Some(1));
    assert!(
        err.contains("num_candidates") && err.contains("out of range"),
        "{err}"
    );
    let (code, err) = run(&["--ros-args", "-p", "urdf_path:=/nonexistent/humanoid.urdf"]);
    assert_eq!(code, Some(1));
    assert!(
        err.contains("cannot read the robot URDF /nonexistent/humanoid.urdf"),
        "{err}"
    );
    let (code, err) = run(&["--ros-args", "-p", "robot_map:=/nonexistent/robot.yaml"]);
    assert_eq!(code, Some(1));
    assert!(
        err.contains("cannot load the robot map /nonexistent/robot.yaml"),
        "{err}"
    );
    let (code, err) = run(&["--ros-args", "-p", "output_rate_hz:=-50"]);
    assert_eq!(code, Some(1));
    assert!(
        err.contains("output_rate_hz = -50 is out of range: a positive rate"),
        "{err}"
    );
    let (code, err) = run(&[
        "--ros-args",
        "-p",
        "model_path:=/nonexistent/ckpt",
        "-p",
        "device:=cpu",
    ]);
    assert_eq!(code, Some(1));
    assert!(
        err.contains("cannot load the model checkpoint /nonexistent/ckpt"),
        "{err}"
    );
    let (code, err) = run(&["--ros-args", "--params-file", "/nonexistent.yaml"]);
    assert_eq!(code, Some(1));
    assert!(
        err.contains("cannot read params file /nonexistent.yaml"),
        "{err}"
    );
    let (code, out) = run(&["--help"]);
    assert_eq!(code, Some(0), "{out}");
}

/// A tiny random-weight MDM checkpoint (MiniLM text encoder) with unit statistics, written by
/// the test itself (as `tests/rl_finetune.rs` does); `None` when MiniLM is not installed.
fn write_tiny_checkpoint(dir: &Path) -> Option<()> {
    use reindiffuse::model::{checkpoint::save_normalizer, Config, Mdm};
    common::minilm()?;
    tch::manual_seed(5);
    let cfg = Config {
        latent_dim: 32,
        ff_size: 64,
        num_layers: 1,
        diffusion_steps: 20,
        text_encoder: "minilm".into(),
        ..Config::small()
    };
    let m = Mdm::new(&cfg, tch::Device::Cpu).unwrap();
    m.save(dir).unwrap();
    let f = cfg.input_feats() as usize;
    let norm =
        reindiffuse::motion::normalize::Normalizer::new(&vec![0.0; f], &vec![1.0; f]).unwrap();
    save_normalizer(&norm, dir).unwrap();
    Some(())
}

#[test]
fn mdm_checkpoint_goal_gives_a_urdf_trajectory_to_rclpy() {
    let Some(h) = Harness::with_python(66) else {
        return;
    };
    let ck = tempfile::tempdir().unwrap();
    if write_tiny_checkpoint(ck.path()).is_none() {
        return;
    }
    let model = format!("model_path:={}", ck.path().display());
    // More sampling steps than the model was trained with stop start-up, naming both.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_motion_node"))
        .args([
            "--ros-args",
            "-p",
            &model,
            "-p",
            "device:=cpu",
            "-p",
            "steps:=50",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("steps = 50") && err.contains("20 diffusion steps"),
        "{err}"
    );
    // Random weights rarely pass the gate: publish the best candidate anyway.
    let node = h.start(&[
        &model,
        "device:=cpu",
        "steps:=10",
        "num_candidates:=2",
        "default_duration_s:=3.0",
        "gate.publish_failed:=true",
    ]);
    let v = h.peer(&[
        "trajectory",
        "--text",
        "a person jumps in place",
        "--timeout",
        "120",
    ]);
    let names: Vec<String> = v["joint_names"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_str().unwrap().to_string())
        .collect();
    assert_eq!(
        names,
        movable_joints(),
        "trajectory joints are the URDF's movable joints, in order"
    );
    let points = v["points"].as_u64().unwrap() as usize;
    assert_eq!(points, 60, "3 s at 20 fps");
    times_ok(v["times"].as_array().unwrap(), points);
    assert_eq!(v["finite"], Value::Bool(true));
    let d = &v["diagnostics"];
    assert!(d["message"].as_str().unwrap().starts_with("MDM "), "{d}");
    assert!(
        d["values"]["device"].as_str().unwrap().starts_with("cpu"),
        "{d}"
    );
    assert_eq!(d["level"], 0, "a loaded model is diagnostics level OK: {d}");
    let (status, log) = node.stop();
    assert!(status.success(), "motion_node exit {status}: {log}");
    assert!(
        log.contains("loaded MDM") && log.contains("shut down: 1 goals"),
        "{log}"
    );
}

/// With `blend_s`, a trajectory replayed by a minimal controller (stamp 0 = start on
/// receipt, linear by `time_from_start`) starts at the robot's last `/joint_states` and reaches
/// the motion's first frame (that of the same goal sent before any state: no blend) at `blend_s`.
#[test]
fn blend_s_starts_the_replayed_trajectory_at_the_robots_joint_state() {
    let Some(h) = Harness::with_python(71) else {
        return;
    };
    let blend_s = 0.5;
    let node = h.start(&[
        &format!("blend_s:={blend_s}"),
        // One candidate per goal: published whatever the gate says.
        "gate.publish_failed:=true",
    ]);
    let joints = movable_joints().join(",");
    let v = h.peer(&[
        "blend",
        "--joints",
        &joints,
        "--value",
        "0.1",
        "--blend-s",
        &blend_s.to_string(),
        "--timeout",
        "60",
    ]);
    let floats = |k: &str| -> Vec<f64> {
        v[k].as_array()
            .unwrap_or_else(|| panic!("{k} in {v}"))
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    };
    assert_eq!(v["stamp_s"].as_f64(), Some(0.0), "start on receipt");
    let n = movable_joints().len();
    let r0 = floats("replay_0");
    assert_eq!(r0.len(), n);
    assert!(
        r0.iter().all(|q| (q - 0.1).abs() < 1e-9),
        "replay at 0: {r0:?}"
    );
    let (rb, first) = (floats("replay_blend"), floats("ref_first"));
    for (a, b) in rb.iter().zip(&first) {
        assert!(
            (a - b).abs() < 1e-9,
            "replay at blend_s {rb:?} != first frame {first:?}"
        );
    }
    let (ra, ref_after) = (floats("replay_after"), floats("ref_after"));
    for (a, b) in ra.iter().zip(&ref_after) {
        assert!(
            (a - b).abs() < 1e-9,
            "the motion follows, shifted by blend_s"
        );
    }
    // Halfway through the blend: halfway between the state and the first frame (smoothstep).
    let mid = floats("replay_mid");
    for ((m, s), f) in mid.iter().zip(&r0).zip(&first) {
        assert!((m - (s + f) / 2.0).abs() < 1e-9, "{m} {s} {f}");
    }
    // At rest at the start: the one-sided difference into smoothstep(0.1) = 0.0086 of the way.
    let v0 = floats("velocities_0");
    for ((v, s), f) in v0.iter().zip(&r0).zip(&first) {
        assert!(
            v.abs() <= 0.2 * (f - s).abs() + 1e-9,
            "the blend starts at rest: {v0:?}"
        );
    }
    let (times, ref_times) = (floats("times"), floats("ref_times"));
    assert_eq!(
        times.len(),
        ref_times.len() + 10,
        "0.5 s of blend at 20 fps"
    );
    assert!(times.windows(2).all(|w| w[1] > w[0]));
    for (t, r) in times[10..].iter().zip(&ref_times) {
        assert!((t - (r + blend_s)).abs() < 1e-6);
    }
    // The root trajectory stays aligned: same times, the first pose held during the blend.
    assert_eq!(floats("root_times"), times);
    let root = v["root_translations"].as_array().unwrap();
    let ref_root = v["ref_root_translations"].as_array().unwrap();
    for p in &root[..=10] {
        assert_eq!(p, &ref_root[0]);
    }
    assert_eq!(&root[10..], &ref_root[..]);
    let (status, log) = node.stop();
    assert!(status.success(), "{log}");
    assert!(
        log.contains("no blend: no JointState received yet on /joint_states"),
        "the reference goal: {log}"
    );
    assert!(
        log.contains("blended from /joint_states over 0.5 s"),
        "{log}"
    );
}

/// The action `/generate_motion` to a Cyclone DDS action client (types from
/// `msg/action/GenerateMotion.action`): bad goals rejected by the topic goals' rules, feedback
/// per denoising step and a result; a goal cancelled mid-sampling frees the worker for the next
/// goal, a goal cancelled in the queue is never sampled, a full queue rejects.
#[test]
fn action_goals_give_feedback_results_and_cancel_between_steps() {
    let Some(h) = Harness::with_python(72) else {
        return;
    };
    // The stand-in sleeps its delay in `steps` reported, cancellable steps: 100 ms each.
    let node = h.start(&[
        "stand_in.delay_s:=2.0",
        "steps:=20",
        "num_candidates:=1",
        "queue_size:=2",
        "gate.publish_failed:=true",
    ]);
    let v = h.peer(&["action", "--cancel-after-step", "3", "--timeout", "60"]);
    for (k, accepted) in v["bad"].as_object().unwrap() {
        assert_eq!(accepted, false, "bad goal {k} accepted: {v}");
    }
    assert_eq!(v["unknown_cancel"], 2, "ERROR_UNKNOWN_GOAL_ID");
    assert_eq!(v["unknown_result_status"], 0, "STATUS_UNKNOWN");

    // Goal A: queued, 20 sampling steps in order, checked, SUCCEEDED with its trajectory.
    assert_eq!(v["a_accepted"], true);
    let fb = v["a_feedback"].as_array().unwrap();
    assert_eq!(fb[0][0], "queued", "{fb:?}");
    let steps: Vec<u64> = fb
        .iter()
        .filter(|f| f[0] == "sampling")
        .map(|f| f[2].as_u64().unwrap())
        .collect();
    assert_eq!(steps, (1..=20).collect::<Vec<u64>>(), "{fb:?}");
    assert!(fb.iter().all(|f| f[0] != "sampling" || f[3] == 20));
    assert_eq!(fb.last().unwrap()[0], "checking");
    let a = &v["a_result"];
    assert_eq!(a["action_status"], 4, "SUCCEEDED: {a}");
    assert!(
        a["status"] == 0 || a["status"] == 4,
        "OK or GATE_FAILED: {a}"
    );
    assert_eq!(a["goal_id"], v["a_id"]);
    assert_eq!(a["points"], 40, "2 s at 20 fps");
    assert_eq!(a["trajectory_points"], 40, "the published trajectory");
    assert_eq!(
        a["trajectory_joints"].as_u64(),
        Some(movable_joints().len() as u64)
    );

    // B cancelled at step >= 3 of 20: stopped between steps, CANCELED, no trajectory.
    assert_eq!(v["queued_accepted"], serde_json::json!([true, true]));
    assert_eq!(v["busy_accepted"], false, "the full queue rejects");
    assert_eq!(v["b_cancel"][0], 0, "ERROR_NONE: {}", v["b_cancel"]);
    assert_eq!(v["b_cancel"][1], serde_json::json!([v["ids"]["b"]]));
    let b = &v["b_result"];
    assert_eq!(b["action_status"], 5, "CANCELED: {b}");
    assert_eq!(b["status"], 5, "MotionResult STATUS_CANCELED: {b}");
    assert_eq!(b["trajectory_points"], 0);
    let msg = b["status_message"].as_str().unwrap();
    assert!(
        msg.starts_with("canceled while sampling candidate 0 of 1 at step ") && msg.contains("/20"),
        "{msg}"
    );
    let b_steps: Vec<u64> = v["b_steps"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s.as_u64().unwrap())
        .collect();
    let last = *b_steps.last().unwrap();
    assert!(last < 20, "B sampled to the end: {b_steps:?}");
    assert!(
        msg.contains(&format!("at step {last}/20")),
        "{msg} {b_steps:?}"
    );
    assert!(v["node_cancel_latency_ms"].as_f64().is_some(), "{msg}");
    // D, cancelled in the queue, was never sampled; C ran after B.
    assert_eq!(v["d_cancel"][0], 0);
    let d = &v["d_result"];
    assert_eq!(d["action_status"], 5);
    assert_eq!(
        d["status_message"],
        "canceled before sampling, in the queue"
    );
    assert_eq!(v["d_feedback_stages"], serde_json::json!(["queued"]));
    let c = &v["c_result"];
    assert_eq!(
        c["action_status"], 4,
        "the goal after the cancelled one: {c}"
    );
    assert_eq!(c["trajectory_points"], 40);
    assert_eq!(
        v["statuses"],
        serde_json::json!({"a": 4, "b": 5, "c": 4, "d": 5}),
        "action_msgs/GoalStatusArray"
    );
    eprintln!(
        "cancel latency: node {} ms (cancel request -> worker free); client: reply {:.1} ms, result {:.1} ms, next goal sampling {:.1} ms",
        v["node_cancel_latency_ms"],
        v["client_cancel_reply_ms"].as_f64().unwrap(),
        v["client_cancel_to_result_ms"].as_f64().unwrap(),
        v["client_cancel_to_next_goal_ms"].as_f64().unwrap()
    );
    let (status, log) = node.stop();
    assert!(status.success(), "{log}");
    assert!(log.contains("rejected (REJECTED): text is empty"), "{log}");
    assert!(log.contains("rejected (BUSY): queue full"), "{log}");
}

/// A burst of action goals into a full queue: X runs, Y and Z fill the queue (`queue_size` 2), a
/// fourth is refused. Y, cancelled while still queued and never sampled, ends CANCELED (status
/// and result) within 50 ms of the cancel request, not when the goal ahead of it is done, and
/// gives its slot back at once: a goal W sent right after the cancel response is accepted while
/// X still runs. X, Z and W are served, in that order.
#[test]
fn a_goal_cancelled_in_the_queue_ends_at_once_and_frees_its_slot() {
    /// The issue's bound: the goal ends within this long of the cancel request.
    const QUEUED_CANCEL_MAX_MS: f64 = 50.0;
    let Some(h) = Harness::with_python(75) else {
        return;
    };
    // The stand-in runs each goal 1 s (10 steps of 100 ms): X is still sampling when Y ends.
    let node = h.start(&[
        "stand_in.delay_s:=1.0",
        "steps:=10",
        "num_candidates:=1",
        "queue_size:=2",
        "gate.publish_failed:=true",
    ]);
    let v = h.peer(&["burst", "--timeout", "60"]);
    assert_eq!(v["accepted"], serde_json::json!([true, true, true]), "{v}");
    assert_eq!(
        v["full_queue_accepted"], false,
        "X runs, Y and Z fill the queue: {v}"
    );
    assert_eq!(v["y_cancel"][0], 0, "ERROR_NONE: {v}");
    assert_eq!(v["y_cancel"][1], serde_json::json!([v["ids"]["y"]]));
    assert_eq!(
        v["w_accepted"], true,
        "W takes the cancelled goal's slot: {v}"
    );
    assert_eq!(v["x_running_at_w_accept"], true, "{v}");
    let y = &v["y_result"];
    assert_eq!(y["action_status"], 5, "CANCELED: {y}");
    assert_eq!(y["status"], 5, "MotionResult STATUS_CANCELED: {y}");
    assert_eq!(
        y["status_message"],
        "canceled before sampling, in the queue"
    );
    assert_eq!(y["trajectory_points"], 0);
    assert_eq!(v["y_feedback_stages"], serde_json::json!(["queued"]));
    assert_eq!(v["x_running_at_y_end"], true, "Y ended while X ran: {v}");
    // Timed from the cancel request, so within the bound of the response too.
    let status_ms = v["cancel_to_canceled_status_ms"].as_f64().unwrap();
    let result_ms = v["cancel_to_result_ms"].as_f64().unwrap();
    assert!(
        status_ms <= QUEUED_CANCEL_MAX_MS && result_ms <= QUEUED_CANCEL_MAX_MS,
        "CANCELED status {status_ms:.1} ms, result {result_ms:.1} ms after the cancel request"
    );
    for k in ["x_result", "z_result", "w_result"] {
        let r = &v[k];
        assert_eq!(r["action_status"], 4, "{k} SUCCEEDED: {r}");
        assert_eq!(r["trajectory_points"], 40, "{k}: 2 s at 20 fps");
    }
    assert_eq!(v["z_sampled_after_x_result"], true, "Z ran after X: {v}");
    assert_eq!(v["w_sampled_after_z_result"], true, "W ran after Z: {v}");
    assert_eq!(
        v["statuses"],
        serde_json::json!({"x": 4, "y": 5, "z": 4, "w": 4}),
        "action_msgs/GoalStatusArray"
    );
    eprintln!(
        "queued cancel, from the request: response {:.1} ms, CANCELED status {status_ms:.1} ms, result {result_ms:.1} ms; the next goal accepted {:.1} ms after the response",
        v["cancel_reply_ms"].as_f64().unwrap(),
        v["cancel_reply_to_w_accepted_ms"].as_f64().unwrap()
    );
    let (status, log) = node.stop();
    assert!(status.success(), "{log}");
    assert_eq!(
        log.matches("CANCELED").count(),
        1,
        "one CANCELED result line: {log}"
    );
    assert_eq!(
        log.matches("rejected (BUSY): queue full").count(),
        1,
        "{log}"
    );
}

/// `service_mapping:=cyclonedds`: a client speaking rmw_cyclonedds_cpp's request/reply layout
/// (each request and reply sample starts with `cdds_request_header_t { uint64 guid; int64 seq }`,
/// the reply repeating its request's) calls `list_parameters`, sends a goal that gets its
/// feedback and SUCCEEDED result, and cancels a goal while it samples; every reply carries one
/// of the client's own request headers.
#[test]
fn a_cyclone_dds_client_calls_the_action_and_the_parameter_services() {
    let Some(h) = Harness::with_python(77) else {
        return;
    };
    let node = h.start(&[
        "service_mapping:=cyclonedds",
        "stand_in.delay_s:=1.0",
        "steps:=10",
        "num_candidates:=1",
        "gate.publish_failed:=true",
    ]);
    let v = h.peer(&[
        "cyclone_mapping",
        "--cancel-after-step",
        "2",
        "--timeout",
        "60",
    ]);
    let names: Vec<&str> = v["parameters"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_str().unwrap())
        .collect();
    // Every parameter the node declares, read independently of the node's own list.
    let want = reindiffuse::ros::params::NodeParams::default().values();
    assert!(names.contains(&"service_mapping"), "{names:?}");
    for (n, _) in &want {
        assert!(names.contains(n), "list_parameters lacks {n}: {names:?}");
    }
    assert_eq!(v["a_accepted"], true, "{v}");
    let fb = v["a_feedback"].as_array().unwrap();
    assert_eq!(fb[0][0], "queued", "{fb:?}");
    let steps: Vec<u64> = fb
        .iter()
        .filter(|f| f[0] == "sampling")
        .map(|f| f[2].as_u64().unwrap())
        .collect();
    assert_eq!(steps, (1..=10).collect::<Vec<u64>>(), "{fb:?}");
    let a = &v["a_result"];
    assert_eq!(a["action_status"], 4, "SUCCEEDED: {a}");
    assert_eq!(a["trajectory_points"], 40, "2 s at 20 fps: {a}");
    assert_eq!(v["b_accepted"], true);
    assert_eq!(v["b_cancel"][0], 0, "ERROR_NONE: {v}");
    assert_eq!(v["b_cancel"][1], serde_json::json!([v["ids"]["b"]]));
    let b = &v["b_result"];
    assert_eq!(b["action_status"], 5, "CANCELED: {b}");
    assert!(
        b["status_message"]
            .as_str()
            .unwrap()
            .starts_with("canceled while sampling"),
        "{b}"
    );
    assert_eq!(b["trajectory_points"], 0);
    assert_eq!(v["statuses"], serde_json::json!({"a": 4, "b": 5}));
    assert_eq!(v["unknown_cancel"], 2, "ERROR_UNKNOWN_GOAL_ID");
    assert_eq!(v["foreign_replies"], 0, "replies without our header: {v}");
    assert_eq!(v["foreign_parameter_replies"], 0, "{v}");
    eprintln!(
        "Cyclone DDS mapping: {} parameters listed; A {} feedback messages; B cancelled, result {:.1} ms after the cancel",
        names.len(),
        fb.len(),
        v["b_cancel_to_result_ms"].as_f64().unwrap()
    );
    let (status, log) = node.stop();
    assert!(status.success(), "{log}");
    assert!(log.contains("services for cyclonedds clients"), "{log}");
}

/// rclpy's own `ActionClient` with `reindiffuse_msgs` built by `scripts/build-msgs.sh` (the venv
/// of `REINDIFFUSE_MSGS_PYTHON`, which scripts/test.sh builds): a goal with feedback per step and
/// its SUCCEEDED result with the trajectory, then a goal cancelled mid-sampling ends CANCELED.
#[test]
fn rclpy_action_client_gets_feedback_the_result_and_cancels_a_goal() {
    let py = match std::env::var("REINDIFFUSE_MSGS_PYTHON") {
        Ok(p) if !p.is_empty() && Path::new(&p).exists() => p,
        _ => {
            eprintln!("skipped: REINDIFFUSE_MSGS_PYTHON is unset or missing (bash scripts/build-msgs.sh VENV)");
            return;
        }
    };
    let Some(h) = Harness::new(76) else {
        return;
    };
    let node = h.start(&[
        "stand_in.delay_s:=2.0",
        "steps:=20",
        "num_candidates:=1",
        "gate.publish_failed:=true",
    ]);
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/py/rclpy_action.py");
    let out = Command::new(&py)
        .arg(&script)
        .args(["--timeout", "60"])
        .env("ROS_DOMAIN_ID", h.domain.to_string())
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .output()
        .expect("run the rclpy action client");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "rclpy action client failed: {}\n{stdout}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_str(stdout.lines().last().unwrap_or("")).expect("JSON");
    // A: "queued", then the 20 sampling steps in order; SUCCEEDED (4).
    assert_eq!(v["a_accepted"], true, "{v}");
    let fb = v["a_feedback"].as_array().unwrap();
    assert_eq!(fb[0][0], "queued", "{fb:?}");
    let steps: Vec<u64> = fb
        .iter()
        .filter(|f| f[0] == "sampling")
        .map(|f| f[1].as_u64().unwrap())
        .collect();
    // (The "checking" feedback may reach rclpy after the result, on its own topic.)
    assert_eq!(steps, (1..=20).collect::<Vec<u64>>(), "{fb:?}");
    assert_eq!(v["a_status"], 4, "SUCCEEDED: {v}");
    assert_eq!(v["a_result"]["goal_id"], v["a_goal_id"]);
    assert_eq!(v["a_result"]["points"], 40, "2 s at 20 fps: {v}");
    assert_eq!(
        v["a_result"]["joints"].as_u64(),
        Some(movable_joints().len() as u64)
    );
    // B: cancelled while sampling; CANCELED (5) in the action status and the MotionResult.
    assert_eq!(v["b_accepted"], true);
    assert_eq!(v["b_cancel_error_none"], true, "{v}");
    assert_eq!(v["b_goals_canceling"], serde_json::json!([v["b_goal_id"]]));
    assert_eq!(v["b_status_canceled"], true, "{v}");
    assert_eq!(v["b_result"]["status"], 5, "STATUS_CANCELED: {v}");
    assert_eq!(v["b_result"]["points"], 0);
    let msg = v["b_result"]["status_message"].as_str().unwrap();
    assert!(msg.starts_with("canceled while sampling"), "{msg}");
    assert!(v["b_last_step"].as_u64().unwrap() < 20, "{v}");
    eprintln!(
        "rclpy ActionClient: {} feedback messages for A; B cancelled at step {}, result {:.1} ms after the cancel",
        fb.len(),
        v["b_last_step"],
        v["b_cancel_to_result_ms"].as_f64().unwrap()
    );
    let (status, log) = node.stop();
    assert!(status.success(), "{log}");
}

/// With `use_sim_time`, stamps come from the last `/clock` (a simulator's, published
/// by rclpy): `/diagnostics` carries it, a trajectory with `trajectory_lead_s` is stamped it
/// plus the lead; the log goes to `/rosout` too.
#[test]
fn sim_time_stamps_come_from_clock_and_the_log_reaches_rosout() {
    let Some(h) = Harness::with_python(73) else {
        return;
    };
    let node = h.start(&["use_sim_time:=true", "trajectory_lead_s:=0.5"]);
    let v = h.peer(&["trajectory", "--clock-sec", "1234", "--timeout", "60"]);
    assert_eq!(v["diag_stamp_s"].as_f64(), Some(1234.0), "{v}");
    assert_eq!(
        v["stamp_s"].as_f64(),
        Some(1234.5),
        "sim time + trajectory_lead_s"
    );
    assert_eq!(v["root"]["stamp_s"].as_f64(), Some(1234.5));
    let rosout = v["rosout"].as_array().unwrap();
    assert!(
        rosout
            .iter()
            .any(|l| l[0] == "motion_node" && l[2].as_str().unwrap().contains("goal")),
        "{rosout:?}"
    );
    let (status, log) = node.stop();
    assert!(status.success(), "{log}");
}

/// The parameters through ROS 2's parameter services (ros2-client's), as
/// `ros2 param list/get/set` reach them: all listed with their values, read-only.
#[test]
fn parameter_services_list_and_get_the_parameters_read_only() {
    let Some(h) = Harness::with_python(74) else {
        return;
    };
    let node = h.start_with(&["queue_size:=3"], &["-r", "__ns:=/robot1"]);
    let v = h.peer(&["params", "--node", "/robot1/motion_node", "--timeout", "60"]);
    let names: Vec<&str> = v["names"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_str().unwrap())
        .collect();
    for n in [
        "queue_size",
        "gate.max_skate_ratio",
        "topics.goal",
        "use_sim_time",
    ] {
        assert!(names.contains(&n), "{n} not listed: {names:?}");
    }
    // [type, integer, string, bool, double]: INTEGER 3, STRING (resolved), BOOL false, DOUBLE 0.
    let values = &v["values"];
    assert_eq!(values[0][0], 2);
    assert_eq!(values[0][1], 3);
    assert_eq!(values[1][0], 4);
    assert_eq!(values[1][2], "/robot1/motion_goal");
    assert_eq!(values[2][0], 1);
    assert_eq!(values[2][3], false);
    assert_eq!(values[3][0], 3);
    assert_eq!(v["set"][0][0], false, "read-only: {}", v["set"]);
    assert!(v["set"][0][1]
        .as_str()
        .unwrap()
        .contains("read at start-up"));
    assert_eq!(v["queue_size_after"], 3);
    let (status, log) = node.stop();
    assert!(status.success(), "{log}");
}

/// `reindiffuse goal TEXT --wait --json --duration-s 2` on domain `domain`: the JSON result it
/// prints (also when the goal did not end OK, which makes the CLI fail).
fn goal_cli_text(domain: u32, text: &str) -> Value {
    let out = Command::new(env!("CARGO_BIN_EXE_reindiffuse"))
        .args(["goal", text, "--wait", "--json", "--duration-s", "2"])
        .args(["--timeout-s", "120"])
        .env("ROS_DOMAIN_ID", domain.to_string())
        .env("ROS_LOCALHOST_ONLY", "1")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let r: Value = serde_json::from_str(stdout.lines().last().unwrap_or("")).unwrap_or_else(|e| {
        panic!(
            "goal CLI printed no result ({e}): {stdout}\n{}",
            String::from_utf8_lossy(&out.stderr)
        )
    });
    eprintln!(
        "{text:?}: status {}, nearest cosine {}, covered {}, {}",
        r["status"], r["coverage_nearest_cosine"], r["covered"], r["coverage_reason"]
    );
    r
}

/// The shipped model with its caption index: with `coverage.reject:=true` an out-of-family goal
/// is FAILED with the reason and nothing sampled while an in-family goal is served (covered);
/// with the default the out-of-family goal is served, its result saying covered=false.
#[test]
fn an_out_of_family_goal_is_refused_with_coverage_reject_and_served_flagged_by_default() {
    let Some(h) = Harness::new(75) else {
        return;
    };
    let model = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/default");
    if common::minilm().is_none() || !model.join("captions.json").exists() {
        eprintln!("skipped: models/default or its caption index or MiniLM is missing");
        return;
    }
    let model = format!("model_path:={}", model.display());
    let cartwheel = "a person does a cartwheel";
    let served = |r: &Value| r["status"] == 0 || r["status"] == 4;
    let node = h.start(&[&model, "device:=cpu", "coverage.reject:=true"]);
    let r = goal_cli_text(h.domain, cartwheel);
    assert_eq!(r["status"], 3, "FAILED: {r}");
    assert_eq!(r["candidates_tried"], 0, "nothing sampled: {r}");
    assert_eq!(r["coverage_known"], true, "{r}");
    assert_eq!(r["covered"], false, "{r}");
    let reason = r["coverage_reason"].as_str().unwrap();
    assert!(reason.starts_with("out of reach"), "{r}");
    assert!(
        r["status_message"].as_str().unwrap().contains(reason),
        "{r}"
    );
    // The node keeps serving: an in-family goal comes back with a motion, covered.
    let r = goal_cli_text(h.domain, "a person walks forward");
    assert!(served(&r), "{r}");
    assert_eq!(r["trajectory"]["points"].as_array().unwrap().len(), 40);
    assert_eq!(
        (&r["coverage_known"], &r["covered"]),
        (&serde_json::json!(true), &serde_json::json!(true)),
        "{r}"
    );
    assert!(
        r["coverage_nearest_cosine"].as_f64().unwrap() >= 0.70,
        "{r}"
    );
    let (status, log) = node.stop();
    assert!(status.success(), "motion_node exit {status}: {log}");

    let node = h.start(&[&model, "device:=cpu"]);
    let r = goal_cli_text(h.domain, cartwheel);
    assert!(served(&r), "served by default: {r}");
    assert_eq!(r["trajectory"]["points"].as_array().unwrap().len(), 40);
    assert_eq!(
        (&r["coverage_known"], &r["covered"]),
        (&serde_json::json!(true), &serde_json::json!(false)),
        "{r}"
    );
    assert!(r["coverage_nearest_cosine"].as_f64().unwrap() < 0.70, "{r}");
    let (status, log) = node.stop();
    assert!(status.success(), "motion_node exit {status}: {log}");
    assert!(
        log.contains("served uncovered") && log.contains("out of reach"),
        "{log}"
    );
}
