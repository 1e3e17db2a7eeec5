//! `reindiffuse pretrain`: trains an MDM from scratch on a HumanML3D-layout folder; the run
//! itself (loop, resume, checkpoint layout, log) is [`crate::model::run::PretrainRun`].
use crate::device::DeviceSpec;
use crate::model::run::{PretrainRun, PretrainSpec};
use crate::text::TextEncoder as _;
use std::path::PathBuf;

/// Arguments of `reindiffuse pretrain`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Dataset folder in the HumanML3D layout (new_joint_vecs/, texts/, train.txt, Mean.npy, Std.npy).
    #[arg(long)]
    pub data: PathBuf,
    /// Checkpoint folder to write (model.safetensors, config.json, Mean/Std, optimizer state, log.csv, loss.png).
    #[arg(long)]
    pub out: PathBuf,
    /// Architecture: `small`, `small-tokens`, `mdm` or a config.json path (ignored with --resume).
    #[arg(long, default_value = "small")]
    pub config: String,
    /// Total number of optimisation steps (with --resume: the step to reach). 4000 batch-64 steps
    /// of `small` take ~30 min on 2 CPU cores (docs/benchmarks-mdm.md).
    #[arg(long, default_value_t = 4_000)]
    pub steps: u64,
    /// Motions per step.
    #[arg(long, default_value_t = 64)]
    pub batch: usize,
    /// AdamW learning rate (default: the config's `lr`, 5e-4 for `small`, 1e-4 for `mdm`).
    #[arg(long)]
    pub lr: Option<f64>,
    /// Motions per forward/backward pass (length-sorted micro-batches, gradients accumulated;
    /// 0: the whole batch at once). Same gradient, less padding computed.
    #[arg(long, default_value_t = 16)]
    pub micro_batch: usize,
    /// Threads running the micro-batches side by side (data parallel; each uses one libtorch
    /// thread, so `--threads` must stay 1). On 2 CPU cores `--workers 2` trains `small` ~1.9x
    /// faster than one worker; a step is reproducible for a given N.
    #[arg(long, default_value_t = 1)]
    pub workers: usize,
    /// Continue from the checkpoint in --out.
    #[arg(long)]
    pub resume: bool,
    /// auto, cpu, cuda or cuda:N.
    #[arg(long, default_value = "auto")]
    pub device: DeviceSpec,
    /// libtorch CPU threads.
    #[command(flatten)]
    pub threads: super::ThreadsArg,
    /// Dataset split to train on.
    #[arg(long, default_value = "train")]
    pub split: String,
    /// Text encoder spec overriding the config's (`minilm`, `minilm:DIR`, `clip:DIR`).
    #[arg(long)]
    pub text_encoder: Option<String>,
    /// Write a checkpoint every this many steps (and at the end).
    #[arg(long, default_value_t = 1000)]
    pub save_every: u64,
    /// Seed of batches, timesteps and noise.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

/// Runs the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    let kernels = crate::device::cap_cpu_kernels_for_training();
    anyhow::ensure!(
        args.workers == 1 || args.threads.threads == 1,
        "--workers {} runs one libtorch thread per worker: leave --threads at 1",
        args.workers
    );
    args.threads.apply();
    crate::device::keep_freed_memory();
    let device = args.device.resolve()?;
    let spec = PretrainSpec {
        data: args.data.clone(),
        out: args.out.clone(),
        config: args.config.clone(),
        text_encoder: args.text_encoder.clone(),
        lr: args.lr,
        steps: args.steps,
        batch: args.batch,
        micro_batch: args.micro_batch,
        workers: args.workers,
        split: args.split.parse().map_err(anyhow::Error::msg)?,
        save_every: args.save_every,
        seed: args.seed,
        resume: args.resume,
    };
    let mut run = PretrainRun::open(spec, device)?;
    eprintln!(
        "pretrain: {} samples ({} skipped) from {}, device {}, {kernels}",
        run.data.len(),
        run.data.skipped,
        args.data.display(),
        crate::device::describe(device)
    );
    if args.resume {
        eprintln!("pretrain: resuming at step {}", run.step());
    }
    eprintln!(
        "pretrain: {} parameters",
        run.trainer.model.num_parameters()
    );
    let tbar = indicatif::ProgressBar::new(0).with_message("embedding captions");
    let n = run.embed_captions(|done, total| {
        tbar.set_length(total as u64);
        tbar.set_position(done as u64);
    })?;
    tbar.finish_and_clear();
    eprintln!(
        "pretrain: {n} distinct captions embedded with {}",
        run.trainer.text.name()
    );
    let start_step = run.step();
    let bar = indicatif::ProgressBar::new(args.steps.max(start_step));
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} [{elapsed_precise}<{eta_precise}] {msg}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar.set_position(start_step);
    let mut ema: Option<f64> = None;
    run.train(|row| {
        let e = ema.map_or(row.terms.loss, |e| 0.98 * e + 0.02 * row.terms.loss);
        ema = Some(e);
        bar.set_position(row.step);
        bar.set_message(format!("loss {e:.4}"));
    })?;
    bar.finish();
    if start_step >= args.steps {
        eprintln!(
            "pretrain: checkpoint already at step {start_step} >= --steps {}",
            args.steps
        );
    }
    eprintln!("pretrain: checkpoint in {}", args.out.display());
    Ok(())
}
