//! The ROS 2 node `motion_node`: text goals in (the action `/generate_motion`
//! reindiffuse_msgs/action/GenerateMotion, `/motion_goal` std_msgs/String, `/motion_goal_ex`
//! reindiffuse_msgs/MotionGoal), checked joint trajectories out
//! (`/motion_trajectory`, `/motion_result`), plus `/diagnostics`, a latched `/robot_description`
//! and, with `playback: true`, real-time `/joint_states` and `/tf`.
//!
//! - [`msgs`]: serde wire structs matching the `.msg` files field for field (`tests/ros_msgs.rs`
//!   checks that through serde itself).
//! - [`params`]: ROS 2 params-file / `--ros-args` parsing with strict validation.
//! - The motion pipeline the node serves, ROS-free, is [`crate::pipeline`] (sources, retarget,
//!   check, gate, candidate choice).
//! - [`service`]: goal validation and the generate -> retarget -> check -> pick loop, DDS-free.
//! - [`action`]: the action `/generate_motion` (goal table, cancel policy, result requests).
//! - [`mapping`]: the services' request/reply mapping (Fast DDS's or Cyclone DDS's).
//! - [`clock`]: the node's ROS time (the wall clock, or `/clock` with `use_sim_time`).
//! - [`node`]: the ros2-client node, worker thread, bounded queue, signals.
pub mod action;
pub mod blend;
pub mod clock;
pub mod mapping;
pub mod msgs;
pub mod node;
pub mod params;
pub mod service;

/// Usage text of the `motion_node` binary.
pub const USAGE: &str = "\
motion_node: ReinDiffuse text-to-motion ROS 2 node

usage: motion_node [--ros-args [--params-file FILE] [-p NAME:=VALUE]... [-r __node:=NAME] [-r __ns:=NS]
                   [-r FROM:=TO]...]

Serves the action /generate_motion (reindiffuse_msgs/action/GenerateMotion: feedback per
denoising step, cancel); subscribes /motion_goal (std_msgs/String) and /motion_goal_ex
(reindiffuse_msgs/MotionGoal); publishes /motion_trajectory (trajectory_msgs/JointTrajectory),
/motion_root_trajectory (trajectory_msgs/MultiDOFJointTrajectory, the floating base in odom),
/motion_result (reindiffuse_msgs/MotionResult), /diagnostics, /robot_description (latched), /rosout
and, with playback:=true, /joint_states and /tf. Parameters: params/motion_node.yaml (read-only on
the parameter services); e.g. -p robot_map:=urdf/g1.yaml retargets onto that joint map's robot (its
URDF on /robot_description, its joints in the trajectories), -p output_rate_hz:=50.0 resamples the
output (default: 20 fps), -p use_sim_time:=true stamps with /clock. The node's topic names are
relative: -r __ns:=/robot1 moves them to /robot1/... (not /tf, /diagnostics, /clock);
-r FROM:=TO renames a topic (-r motion_goal:=/robot1/goal).
Environment: ROS_DOMAIN_ID, ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, ROS_LOCALHOST_ONLY=1.";

/// Entry point of the `motion_node` binary: parses the ROS arguments and runs the node.
pub fn main_with_args(args: &[String]) -> anyhow::Result<()> {
    let launch = params::parse_command_line(args)?;
    if launch.help {
        println!("{USAGE}");
        return Ok(());
    }
    let p = params::NodeParams::from_launch(&launch)?;
    node::run(p, None)
}
