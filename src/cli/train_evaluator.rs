//! `reindiffuse train-evaluator --data DIR --out DIR`: trains the T2M text-motion matching
//! evaluator on a HumanML3D-layout dataset (see [`crate::eval::train`]).
use crate::device::DeviceSpec;
use crate::eval::{evaluator::WordVectorsSpec, train};
use std::path::PathBuf;

/// Arguments of `reindiffuse train-evaluator`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Dataset folder (HumanML3D layout: new_joint_vecs/, texts/, train.txt, test.txt, Mean.npy, Std.npy).
    #[arg(long)]
    pub data: PathBuf,
    /// Output evaluator folder (config.json, model.safetensors, mean.npy, std.npy, train_report.json).
    #[arg(long)]
    pub out: PathBuf,
    /// Contrastive training steps.
    #[arg(long, default_value_t = 2000)]
    pub steps: usize,
    /// Movement-autoencoder pre-training steps (0: skip).
    #[arg(long, default_value_t = 500)]
    pub ae_steps: usize,
    /// Pairs per contrastive batch.
    #[arg(long, default_value_t = 32)]
    pub batch_size: usize,
    /// Adam learning rate of the contrastive stage.
    #[arg(long, default_value_t = 1e-4)]
    pub lr: f64,
    /// Learning rate of the autoencoder stage.
    #[arg(long, default_value_t = 1e-4)]
    pub ae_lr: f64,
    /// Contrastive margin of negative pairs.
    #[arg(long, default_value_t = 10.0)]
    pub margin: f64,
    /// Validate and checkpoint every N steps.
    #[arg(long, default_value_t = 200)]
    pub eval_every: usize,
    /// Network sizes: reference (512-d) or small (128-d, CPU-friendly).
    #[arg(long, value_enum, default_value_t = train::Size::Reference)]
    pub size: train::Size,
    /// GloVe folder (`<prefix>_data.npy`, `<prefix>_idx.json`) instead of the MiniLM token table.
    #[arg(long)]
    pub glove: Option<PathBuf>,
    /// File prefix of the GloVe files in `--glove`.
    #[arg(long, default_value = "our_vab")]
    pub glove_prefix: String,
    /// MiniLM folder (default: `text::default_minilm_dir`, $REINDIFFUSE_MINILM or .deps/minilm).
    #[arg(long)]
    pub minilm: Option<PathBuf>,
    /// Seed of the initial weights and batches.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// auto, cpu, cuda or cuda:N.
    #[arg(long, default_value = "auto")]
    pub device: DeviceSpec,
    /// libtorch CPU threads.
    #[command(flatten)]
    pub threads: super::ThreadsArg,
}

/// Trains, writes the evaluator folder and prints the held-out retrieval report.
pub fn run(a: Args) -> anyhow::Result<()> {
    let kernels = crate::device::cap_cpu_kernels_for_training();
    let words = match (&a.glove, &a.minilm) {
        (Some(_), Some(_)) => anyhow::bail!("give --glove or --minilm, not both"),
        (Some(g), None) => WordVectorsSpec::Glove {
            dir: std::fs::canonicalize(g)?,
            prefix: a.glove_prefix.clone(),
        },
        (None, m) => WordVectorsSpec::MiniLm {
            dir: m.as_ref().map(std::fs::canonicalize).transpose()?,
        },
    };
    a.threads.apply();
    let device = a.device.resolve()?;
    eprintln!(
        "training the evaluator on {} ({}, {kernels})",
        a.data.display(),
        crate::device::describe(device)
    );
    let opts = train::TrainOptions {
        steps: a.steps,
        ae_steps: a.ae_steps,
        batch_size: a.batch_size,
        lr: a.lr,
        ae_lr: a.ae_lr,
        margin: a.margin,
        eval_every: a.eval_every,
        seed: a.seed,
        config: None,
        size: a.size,
        words,
        device,
        progress: true,
    };
    let r = train::train(&a.data, &a.out, &opts)?;
    let [r1, r2, r3] = r.test.r_precision;
    println!(
        "held-out retrieval on {} test pairs: R-precision top-1 {r1:.3}, top-2 {r2:.3}, top-3 {r3:.3}, matching score {:.3}",
        r.test_pairs, r.test.matching_score
    );
    println!(
        "trained {} AE + {} contrastive steps in {:.1} s; best val loss {:.4} at step {}; wrote {}",
        r.ae_steps,
        r.steps,
        r.wall_s,
        r.best_val_loss,
        r.best_step,
        a.out.display()
    );
    Ok(())
}
