//! Command-line front ends. Each subcommand lives in its own file; the binaries call these.
use clap::{Parser, Subcommand};
use std::process::ExitCode;

pub mod evaluate;
pub mod fid;
pub mod train_evaluator;

/// ReinDiffuse: physically plausible text-to-motion for robots.
#[derive(Parser, Debug)]
#[command(name = "reindiffuse", version, about)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// FID between two [N, D] embedding sets (.npy).
    Fid(fid::Args),
    /// The paper's Table 1: FID, R-precision, physical metrics of Real and each model.
    Evaluate(evaluate::Args),
    /// Train the T2M text-motion evaluator on a HumanML3D-layout dataset.
    TrainEvaluator(train_evaluator::Args),
}

/// Runs `reindiffuse`; errors are printed as one clear message and exit code 1.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    report(match cli.command {
        Command::Fid(a) => fid::run(a),
        Command::Evaluate(a) => evaluate::run(a),
        Command::TrainEvaluator(a) => train_evaluator::run(a),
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
