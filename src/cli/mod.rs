//! Command-line front ends. Each subcommand lives in its own file; the binaries call these.
use clap::{Parser, Subcommand};
use std::process::ExitCode;

pub mod check;
pub mod retarget;

/// ReinDiffuse: physically plausible text-to-motion for robots.
#[derive(Parser, Debug)]
#[command(name = "reindiffuse", version, about)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Retarget joint positions to the humanoid URDF (TRAJ.json).
    Retarget(retarget::Args),
    /// Check a motion against the ground scene (rapier/parry) and the joint metrics.
    Check(check::Args),
}

/// Runs `reindiffuse`; errors are printed as one clear message and exit code 1.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    report(match cli.command {
        Command::Retarget(a) => retarget::run(a),
        Command::Check(a) => check::run(a),
    })
}

/// Runs the `finetune` binary.
pub fn finetune_main() -> ExitCode {
    eprintln!("finetune: not built yet");
    ExitCode::from(2)
}

/// Runs the `motion_node` binary.
pub fn motion_node_main() -> ExitCode {
    eprintln!("motion_node: not built yet");
    ExitCode::from(2)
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
