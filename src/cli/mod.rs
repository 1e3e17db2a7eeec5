//! Command-line front ends. Each subcommand lives in its own file; the binaries call these.
use clap::{Parser, Subcommand};
use std::process::ExitCode;

pub mod goal;

/// ReinDiffuse: physically plausible text-to-motion for robots.
#[derive(Parser, Debug)]
#[command(name = "reindiffuse", version, about)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Publish a text goal to a running motion_node and (with --wait) print its result.
    Goal(goal::Args),
}

/// Runs `reindiffuse`; errors are printed as one clear message and exit code 1.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    report(match cli.command {
        Command::Goal(a) => goal::run(a),
    })
}

/// Runs the `finetune` binary.
pub fn finetune_main() -> ExitCode {
    eprintln!("finetune: not built yet");
    ExitCode::from(2)
}

/// Runs the `motion_node` binary.
pub fn motion_node_main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    report(crate::ros::main_with_args(&args))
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
