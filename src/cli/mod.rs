//! Command-line front ends. Each subcommand lives in its own file; the binaries call these.
use clap::{Parser, Subcommand};
use std::process::ExitCode;

pub use reindiffuse_core::cli::{check, joints, metrics, render, report, retarget};

pub mod bench_motion;
pub mod caption_index;
pub mod chart;
pub mod demo;
pub mod evaluate;
pub mod features;
pub mod fid;
pub mod finetune;
pub mod generate;
pub mod goal;
pub mod pretrain;
pub mod synth;
pub mod train_evaluator;

/// ReinDiffuse: physically plausible text-to-motion for robots.
#[derive(Parser, Debug)]
#[command(name = "reindiffuse", version, about)]
pub struct Cli {
    /// The subcommand.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands of `reindiffuse`.
#[derive(Subcommand, Debug)]
pub enum Command {
    /// The main job: prompts -> motions -> physics check -> URDF retargeting -> files + summary.
    Demo(demo::Args),
    /// FID between two [N, D] embedding sets (.npy).
    Fid(fid::Args),
    /// Joint positions -> HumanML3D features.
    Features(features::Args),
    /// Benchmark features -> joints and the physical metrics against NumPy.
    BenchMotion(bench_motion::Args),
    /// Train an MDM from scratch on a HumanML3D-layout folder.
    Pretrain(pretrain::Args),
    /// Generate motions from text with a checkpoint.
    Generate(generate::Args),
    /// Generate a procedural text-annotated motion corpus in HumanML3D layout.
    Synth(synth::Args),
    /// Publish a text goal to a running motion_node and (with --wait) print its result.
    Goal(goal::Args),
    /// The paper's Table 1: FID, R-precision, physical metrics of Real and each model.
    Evaluate(evaluate::Args),
    /// Draw a metric table (`evaluate`'s JSON or tools/pool_seeds.py's) as bar panels (PNG).
    Chart(chart::Args),
    /// Train the T2M text-motion evaluator on a HumanML3D-layout dataset.
    TrainEvaluator(train_evaluator::Args),
    /// Index a corpus's training captions beside a checkpoint (captions.json, captions.npy) for
    /// the prompt coverage score that `generate` and `motion_node` report.
    CaptionIndex(caption_index::Args),
    /// The robot side's subcommands (`reindiffuse-core`'s): metrics, joints, render, retarget,
    /// robot-data, check.
    #[command(flatten)]
    Core(reindiffuse_core::cli::Command),
}

/// Runs `reindiffuse`; errors are printed as one clear message and exit code 1.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    report(match cli.command {
        Command::Demo(a) => demo::run(a),
        Command::Fid(a) => fid::run(a),
        Command::Features(a) => features::run(a),
        Command::BenchMotion(a) => bench_motion::run(a),
        Command::Pretrain(a) => pretrain::run(a),
        Command::Generate(a) => generate::run(a),
        Command::Synth(a) => synth::run(a),
        Command::Goal(a) => goal::run(a),
        Command::Evaluate(a) => evaluate::run(a),
        Command::Chart(a) => chart::run(a),
        Command::TrainEvaluator(a) => train_evaluator::run(a),
        Command::CaptionIndex(a) => caption_index::run(a),
        Command::Core(c) => c.run(),
    })
}

/// Runs the `finetune` binary.
pub fn finetune_main() -> ExitCode {
    finetune::main()
}

/// Runs the `motion_node` binary.
pub fn motion_node_main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    report(crate::ros::main_with_args(&args))
}

/// `--threads N`: libtorch's CPU intra-op threads, shared by every command that runs a model.
#[derive(clap::Args, Debug, Clone, Copy)]
pub struct ThreadsArg {
    /// libtorch CPU threads (0: one per core). 1 by default: with more, libtorch's workers
    /// spin-wait between the small model's many tiny ops and ran many times slower on a shared
    /// 2-core CPU (docs/benchmarks-mdm.md).
    #[arg(long = "threads", default_value_t = 1)]
    pub threads: usize,
}

impl ThreadsArg {
    /// Sets libtorch's thread count (a no-op for 0).
    pub fn apply(&self) {
        crate::device::set_cpu_threads(self.threads);
    }
}
