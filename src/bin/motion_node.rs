//! `motion_node`: the ROS 2 node (text goals in, checked joint trajectories out).
fn main() -> std::process::ExitCode {
    reindiffuse::cli::motion_node_main()
}
