//! `reindiffuse pretrain`: trains an MDM from scratch on a HumanML3D-layout folder.
use crate::device::DeviceSpec;
use crate::model::checkpoint::save_normalizer;
use crate::model::{Config, Mdm, TrainOptions, Trainer};
use crate::motion::dataset::{Dataset, Split};
use crate::motion::skeleton::Skeleton;
use crate::text::{load_encoder, TextEncoder};
use anyhow::Context;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Arguments of `reindiffuse pretrain`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Dataset folder in the HumanML3D layout (new_joint_vecs/, texts/, train.txt, Mean.npy, Std.npy).
    #[arg(long)]
    pub data: PathBuf,
    /// Checkpoint folder to write (model.safetensors, config.json, Mean/Std, optimizer state, log.csv, loss.png).
    #[arg(long)]
    pub out: PathBuf,
    /// Architecture: `small`, `mdm` or a config.json path (ignored with --resume).
    #[arg(long, default_value = "small")]
    pub config: String,
    /// Total number of optimisation steps (with --resume: the step to reach). 4000 batch-64 steps
    /// of `small` take ~30 min on 2 CPU cores (docs/benchmarks-mdm.md).
    #[arg(long, default_value_t = 4_000)]
    pub steps: i64,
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
    pub save_every: i64,
    /// Seed of batches, timesteps and noise.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

/// `train_state.json`.
#[derive(Debug, Serialize, Deserialize)]
struct TrainState {
    step: i64,
    seed: u64,
    batch: usize,
    lr: f64,
    data: String,
}

/// One `log.csv` row.
#[derive(Debug, Clone, Copy)]
struct LogRow {
    step: i64,
    loss: f64,
    simple: f64,
    xyz: f64,
    vel: f64,
    fc: f64,
    secs: f64,
}

const LOG_HEADER: &str = "step,loss,l_simple,l_xyz,l_vel,l_fc,elapsed_s";

fn read_log(path: &Path) -> anyhow::Result<Vec<LogRow>> {
    if !path.exists() {
        return Ok(Vec::new());
    }
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut rows = Vec::new();
    for (i, l) in text.lines().enumerate().skip(1) {
        let v: Vec<f64> = l
            .split(',')
            .map(|x| x.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .with_context(|| format!("{}:{}: bad row", path.display(), i + 1))?;
        anyhow::ensure!(
            v.len() == 7,
            "{}:{}: expected 7 columns",
            path.display(),
            i + 1
        );
        rows.push(LogRow {
            step: v[0] as i64,
            loss: v[1],
            simple: v[2],
            xyz: v[3],
            vel: v[4],
            fc: v[5],
            secs: v[6],
        });
    }
    Ok(rows)
}

/// Runs the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    anyhow::ensure!(args.steps > 0, "--steps must be positive");
    anyhow::ensure!(args.batch > 0, "--batch must be positive");
    anyhow::ensure!(
        args.lr.is_none_or(|lr| lr > 0.0 && lr.is_finite()),
        "--lr must be positive"
    );
    anyhow::ensure!(args.save_every > 0, "--save-every must be positive");
    anyhow::ensure!(args.workers > 0, "--workers must be positive");
    anyhow::ensure!(
        args.workers == 1 || args.threads.threads == 1,
        "--workers {} runs one libtorch thread per worker: leave --threads at 1",
        args.workers
    );
    args.threads.apply();
    crate::device::keep_freed_memory();
    let device = args.device.resolve()?;
    let split: Split = args.split.parse().map_err(anyhow::Error::msg)?;

    let mut cfg = if args.resume {
        Config::load(args.out.join(crate::model::CONFIG_FILE))
            .context("--resume: no checkpoint to resume in --out")?
    } else {
        Config::from_name_or_file(&args.config)?
    };
    if let Some(t) = &args.text_encoder {
        cfg.text_encoder = t.clone();
    }
    if let Some(lr) = args.lr {
        cfg.lr = lr;
    }
    let text = load_encoder(&cfg.text_encoder, device)?;
    anyhow::ensure!(
        text.dim() == cfg.text_dim,
        "text encoder {} gives {}-d embeddings but the config has text_dim {}",
        cfg.text_encoder,
        text.dim(),
        cfg.text_dim
    );
    let norm_probe = crate::motion::normalize::Normalizer::from_dir(&args.data)?;
    let skel = Skeleton::for_feature_dim(norm_probe.dim()).with_context(|| {
        format!(
            "{}: no skeleton has {} features",
            args.data.display(),
            norm_probe.dim()
        )
    })?;
    anyhow::ensure!(
        cfg.input_feats() == skel.feature_dim() as i64,
        "config has {} features, the data {}",
        cfg.input_feats(),
        skel.feature_dim()
    );
    let data = Dataset::open(&args.data, split, skel)?;
    anyhow::ensure!(
        !data.is_empty(),
        "{}: no motions of usable length in split {}",
        args.data.display(),
        args.split
    );
    eprintln!(
        "pretrain: {} samples ({} skipped) from {}, device {}",
        data.len(),
        data.skipped,
        args.data.display(),
        crate::device::describe(device)
    );

    // The initial weights come from libtorch's global generator: seeded, so the same --seed gives
    // the same checkpoint in every process.
    tch::manual_seed(args.seed as i64);
    let model = if args.resume {
        Mdm::load(&args.out, device)?
    } else {
        Mdm::new(&cfg, device)?
    };
    let opts = TrainOptions {
        batch: args.batch,
        lr: cfg.lr,
        seed: args.seed,
        micro_batch: args.micro_batch,
        workers: args.workers,
        ..Default::default()
    };
    let mut trainer = Trainer::new(model, text, data.normalizer.clone(), skel, opts)?;
    let mut log = Vec::new();
    if args.resume {
        trainer
            .opt
            .load(&args.out.join(crate::model::OPTIMIZER_FILE))?;
        log = read_log(&args.out.join("log.csv"))?;
        log.retain(|r| r.step <= trainer.step());
        eprintln!("pretrain: resuming at step {}", trainer.step());
    }
    eprintln!("pretrain: {} parameters", trainer.model.num_parameters());
    let tbar = indicatif::ProgressBar::new(0).with_message("embedding captions");
    let n = trainer.warm_text(&data, |done, total| {
        tbar.set_length(total as u64);
        tbar.set_position(done as u64);
    })?;
    tbar.finish_and_clear();
    eprintln!(
        "pretrain: {n} distinct captions embedded with {}",
        trainer.text.name()
    );
    let start_step = trainer.step();
    let t0 = Instant::now();
    let secs0 = log.last().map(|r| r.secs).unwrap_or(0.0);
    let bar = indicatif::ProgressBar::new(args.steps.max(start_step) as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} [{elapsed_precise}<{eta_precise}] {msg}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar.set_position(start_step as u64);
    let mut ema: Option<f64> = None;
    while trainer.step() < args.steps {
        trainer.reseed_for_step(trainer.step());
        let terms = trainer.train_step(&data)?;
        let step = trainer.step();
        ema = Some(ema.map_or(terms.loss, |e| 0.98 * e + 0.02 * terms.loss));
        log.push(LogRow {
            step,
            loss: terms.loss,
            simple: terms.simple,
            xyz: terms.xyz,
            vel: terms.vel,
            fc: terms.fc,
            secs: secs0 + t0.elapsed().as_secs_f64(),
        });
        bar.set_position(step as u64);
        bar.set_message(format!("loss {:.4}", ema.unwrap()));
        if step % args.save_every == 0 || step == args.steps {
            save_checkpoint(
                &args.out,
                &trainer,
                &log,
                &TrainState {
                    step,
                    seed: args.seed,
                    batch: args.batch,
                    lr: cfg.lr,
                    data: args.data.display().to_string(),
                },
            )?;
        }
    }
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

/// Writes the whole checkpoint into `OUT.tmp`, then swaps it into place.
fn save_checkpoint(
    out: &Path,
    tr: &Trainer,
    log: &[LogRow],
    state: &TrainState,
) -> anyhow::Result<()> {
    crate::motion::io::write_dir_atomic(out, |tmp| {
        tr.model.save(tmp)?;
        save_normalizer(&tr.normalizer, tmp)?;
        tr.opt.save(&tmp.join(crate::model::OPTIMIZER_FILE))?;
        std::fs::write(
            tmp.join("train_state.json"),
            serde_json::to_string_pretty(state)?,
        )?;
        let mut csv = String::from(LOG_HEADER);
        csv.push('\n');
        for r in log {
            csv.push_str(&format!(
                "{},{:.6},{:.6},{:.6},{:.6},{:.6},{:.3}\n",
                r.step, r.loss, r.simple, r.xyz, r.vel, r.fc, r.secs
            ));
        }
        std::fs::write(tmp.join("log.csv"), csv)?;
        let losses: Vec<(f64, f64)> = log.iter().map(|r| (r.step as f64, r.loss)).collect();
        crate::cli::plot::loss_curve_png(&losses, &tmp.join("loss.png"))?;
        Ok(())
    })
}
