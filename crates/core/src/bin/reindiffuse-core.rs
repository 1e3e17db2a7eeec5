//! `reindiffuse-core`: retarget, check, render motions without libtorch or ROS.
fn main() -> std::process::ExitCode {
    reindiffuse_core::cli::main()
}
