//! Command-line front ends of the robot side. Each subcommand lives in its own file; the
//! `reindiffuse-core` binary runs them, and `reindiffuse` offers the same subcommands.
use clap::{Parser, Subcommand};
use std::process::ExitCode;

pub mod check;
pub mod joints;
pub mod metrics;
pub mod render;
pub mod retarget;

/// ReinDiffuse's robot side: retarget, check and render motions you already have, without
/// libtorch or ROS.
#[derive(Parser, Debug)]
#[command(name = "reindiffuse-core", version, about)]
pub struct Cli {
    /// The subcommand.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands of `reindiffuse-core` (each is also a `reindiffuse` subcommand).
#[derive(Subcommand, Debug)]
pub enum Command {
    /// Physical metrics (skate ratio, float, penetrate, clip) of motion files.
    Metrics(metrics::Args),
    /// HumanML3D features -> joint positions.
    Joints(joints::Args),
    /// Render joints (.npy) as a stick-figure GIF or PNG.
    Render(render::Args),
    /// Retarget joint positions to the humanoid URDF, or a robot through its joint map (TRAJ.json).
    Retarget(retarget::Args),
    /// Print the folder of the example-robot-data URDFs (G1, TALOS, ...), installing it into the
    /// per-user cache first if missing.
    RobotData,
    /// Check a motion against the ground scene (rapier/parry) and the joint metrics.
    Check(check::Args),
}

impl Command {
    /// Runs the subcommand.
    pub fn run(self) -> anyhow::Result<()> {
        match self {
            Command::Metrics(a) => metrics::run(a),
            Command::Joints(a) => joints::run(a),
            Command::Render(a) => render::run(a),
            Command::Retarget(a) => retarget::run(a),
            Command::RobotData => {
                crate::robot::assets::example_robot_data().map(|d| println!("{}", d.display()))
            }
            Command::Check(a) => check::run(a),
        }
    }
}

/// Runs `reindiffuse-core`; errors are printed as one clear message and exit code 1.
pub fn main() -> ExitCode {
    report(Cli::parse().command.run())
}

/// Prints an error chain as `error: a: b: c` and maps it to an exit code.
pub fn report(result: anyhow::Result<()>) -> ExitCode {
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
