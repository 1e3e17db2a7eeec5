//! Training the evaluator (T2M `train_tex_mot_match.py` / `TextMotionMatchTrainer`, after the
//! movement autoencoder of `train_decomp_v3.py` / `DecompTrainerV3`).
//!
//! Stage 1 pre-trains the movement encoder as an autoencoder with [`MovementConvDecoder`]
//! (L1 reconstruction of the features minus the foot contacts, plus 0.001 x L1 sparsity and
//! 0.001 x L1 smoothness of the snippet latents). Stage 2 freezes it and trains the text and motion
//! encoders with the contrastive margin loss (`ContrastiveLoss`, margin 10): positive pairs pulled
//! together (`d^2`), negatives made by shifting the batch's motions by a random offset pushed
//! beyond the margin (`max(0, margin - d)^2`). Adam (lr 1e-4; `optim::AdamW` without weight
//! decay), gradient norm clipped at 0.5.
//! The folder keeps the weights with the lowest validation loss (`finest`), like the reference.
use super::data::{motion_batch, pairs, Pair};
use super::evaluator::{Config, Evaluator, MovementConvDecoder, WordVectors, WordVectorsSpec};
use super::stats::{self, Retrieval};
use crate::motion::{
    dataset::{Dataset, Split},
    normalize::Normalizer,
    skeleton::Skeleton,
};
use crate::optim::{clip_grad_norm, AdamW};
use anyhow::{Context, Result};
use rand::{rngs::StdRng, Rng, SeedableRng};
use serde::{Deserialize, Serialize};
use std::path::Path;
use tch::{nn, Device, Kind, Tensor};

/// Evaluator sizes for training.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Serialize, Deserialize)]
pub enum Size {
    /// The reference sizes (512-d embeddings, 1024-d motion GRU).
    Reference,
    /// A CPU-friendly evaluator: 128-d embeddings, 256-d motion GRU.
    Small,
}

impl Size {
    /// The evaluator config for features of `dim_pose` and word vectors of `dim_word`.
    pub fn config(self, dim_pose: i64, dim_word: i64, words: WordVectorsSpec) -> Config {
        let base = Config {
            dim_pose,
            dim_word,
            word_vectors: words,
            ..Config::default()
        };
        match self {
            Size::Reference => base,
            Size::Small => Config {
                dim_movement_enc_hidden: 128,
                dim_movement_latent: 128,
                dim_text_hidden: 128,
                dim_motion_hidden: 256,
                dim_coemb_hidden: 128,
                ..base
            },
        }
    }
}

/// Options of [`train`].
#[derive(Debug, Clone)]
pub struct TrainOptions {
    /// Contrastive steps (stage 2).
    pub steps: usize,
    /// Autoencoder steps (stage 1); 0 leaves the movement encoder at its random initialisation.
    pub ae_steps: usize,
    /// Pairs per batch (both stages).
    pub batch_size: usize,
    /// Adam learning rate of stage 2.
    pub lr: f64,
    /// Adam learning rate of stage 1.
    pub ae_lr: f64,
    /// Contrastive margin of the negative pairs.
    pub margin: f64,
    /// Validation, checkpoint and log every this many steps.
    pub eval_every: usize,
    /// Seed of the initial weights, pairs and batches.
    pub seed: u64,
    /// Overrides the sizes chosen by `size` (tests use tiny ones).
    pub config: Option<Config>,
    /// The network sizes (unless `config` is given).
    pub size: Size,
    /// The word vectors of the text encoder.
    pub words: WordVectorsSpec,
    /// Where it trains.
    pub device: Device,
    /// Show progress bars.
    pub progress: bool,
}

impl Default for TrainOptions {
    fn default() -> Self {
        TrainOptions {
            steps: 2000,
            ae_steps: 500,
            batch_size: 32,
            lr: 1e-4,
            ae_lr: 1e-4,
            margin: 10.0,
            eval_every: 200,
            seed: 0,
            config: None,
            size: Size::Reference,
            words: WordVectorsSpec::default(),
            device: Device::Cpu,
            progress: true,
        }
    }
}

/// What training reports (also written to `OUT/train_report.json`).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TrainReport {
    /// (caption, motion) pairs trained on.
    pub train_pairs: usize,
    /// (caption, motion) pairs of the retrieval test.
    pub test_pairs: usize,
    /// Stage-1 steps run.
    pub ae_steps: usize,
    /// Stage-2 steps run.
    pub steps: usize,
    /// Last stage-1 L1 reconstruction loss (NaN without stage 1).
    pub final_ae_loss: f64,
    /// Last stage-2 contrastive loss.
    pub final_loss: f64,
    /// Lowest validation loss (the saved weights'); the training loss when there is no val split.
    pub best_val_loss: f64,
    /// Step of `best_val_loss`.
    pub best_step: usize,
    /// Held-out retrieval of the saved evaluator on the test split (batches of 32).
    pub test: Retrieval,
    /// Wall-clock seconds of the whole run.
    pub wall_s: f64,
}

/// Distances `|a - b + 1e-6|` row by row (`F.pairwise_distance`).
fn pairwise_distance(a: &Tensor, b: &Tensor) -> Tensor {
    (a - b + 1e-6)
        .square()
        .sum_dim_intlist(-1, false, Kind::Float)
        .sqrt()
}

/// The reference loss on one batch: `(positive, negative)` terms of `ContrastiveLoss`.
pub fn contrastive_loss(
    text: &Tensor,
    motion: &Tensor,
    margin: f64,
    shift: i64,
) -> (Tensor, Tensor) {
    let pos = pairwise_distance(text, motion).square().mean(Kind::Float);
    let b = motion.size()[0];
    let idx = Tensor::arange(b, (Kind::Int64, motion.device()))
        .g_add_scalar(shift)
        .remainder(b);
    let neg_d = pairwise_distance(text, &motion.index_select(0, &idx));
    let neg = (margin - neg_d).clamp_min(0.0).square().mean(Kind::Float);
    (pos, neg)
}

fn sample_batch<'a>(all: &'a [Pair], b: usize, rng: &mut StdRng) -> Vec<&'a Pair> {
    (0..b)
        .map(|_| &all[rng.random_range(0..all.len())])
        .collect()
}

fn open_split(data: &Path, split: Split, skel: &'static Skeleton) -> Result<Dataset> {
    Dataset::open(data, split, skel)
        .with_context(|| format!("opening the {split:?} split of {}", data.display()))
}

/// Trains an evaluator on the dataset at `data` and writes it to `out`.
pub fn train(data: &Path, out: &Path, opts: &TrainOptions) -> Result<TrainReport> {
    let t0 = std::time::Instant::now();
    let norm = Normalizer::from_dir(data)?;
    let skel = Skeleton::for_feature_dim(norm.dim()).with_context(|| {
        format!(
            "{}: Mean.npy has {} features, neither HumanML3D (263) nor KIT (251)",
            data.display(),
            norm.dim()
        )
    })?;
    let train_ds = open_split(data, Split::Train, skel)?;
    let test_ds = open_split(data, Split::Test, skel)?;
    let val_ds = if data.join("val.txt").exists() {
        Some(open_split(data, Split::Val, skel)?)
    } else {
        None
    };

    let words = WordVectors::load(&opts.words, out)?;
    let config = match &opts.config {
        Some(c) => Config {
            dim_pose: norm.dim() as i64,
            word_vectors: opts.words.clone(),
            ..c.clone()
        },
        None => opts
            .size
            .config(norm.dim() as i64, words.dim() as i64, opts.words.clone()),
    };
    tch::manual_seed(opts.seed as i64);
    let mut rng = StdRng::seed_from_u64(opts.seed);
    let ev = Evaluator::new(
        config.clone(),
        norm.mean.shallow_clone(),
        norm.std.shallow_clone(),
        words,
        opts.device,
    )?;
    let unit = config.unit_length as usize;
    let train_pairs = pairs(&train_ds, unit, &mut rng, true)?;
    let b = opts.batch_size.min(train_pairs.len()).max(2);

    // Stage 1: movement autoencoder on fixed windows.
    let final_ae_loss = train_movement_autoencoder(&ev, &config, &train_pairs, b, opts, &mut rng)?;
    // Freeze the movement encoder for stage 2 (the reference detaches its output).
    for (name, t) in ev.vs.variables() {
        if name.starts_with("movement_encoder.") {
            let _ = t.set_requires_grad(false);
        }
    }

    // Stage 2: contrastive matching, keeping the weights of the best validation loss.
    let val_pairs = match &val_ds {
        Some(v) => Some(pairs(
            v,
            unit,
            &mut StdRng::seed_from_u64(opts.seed ^ 0x5eed),
            false,
        )?),
        None => None,
    };
    let Matching {
        best,
        best_step,
        final_loss,
        log,
    } = train_matching(
        &ev,
        &train_pairs,
        val_pairs.as_deref(),
        b,
        out,
        opts,
        &mut rng,
    )?;

    // Held-out retrieval with the saved (finest) weights, read back from disk.
    let finest = Evaluator::load(out, opts.device)?;
    let test_pairs = pairs(
        &test_ds,
        unit,
        &mut StdRng::seed_from_u64(opts.seed ^ 0x7e57),
        false,
    )?;
    let (t, m) = super::data::embed_pairs(&finest, &test_pairs, 64)?;
    let test = stats::retrieval(t.view(), m.view())?;
    let report = TrainReport {
        train_pairs: train_pairs.len(),
        test_pairs: test_pairs.len(),
        ae_steps: opts.ae_steps,
        steps: opts.steps,
        final_ae_loss,
        final_loss,
        best_val_loss: best,
        best_step,
        test,
        wall_s: t0.elapsed().as_secs_f64(),
    };
    let json = serde_json::json!({"report": &report, "log": log});
    crate::motion::io::write_atomic(
        out.join("train_report.json"),
        serde_json::to_string_pretty(&json)?.as_bytes(),
    )?;
    Ok(report)
}

/// Stage 1 of [`train`]: the movement autoencoder (the evaluator's movement encoder and a
/// convolutional decoder) on fixed windows of the training pairs (the shortest training length,
/// capped at 64 frames, rounded to the unit), L1 reconstruction plus small sparsity and
/// smoothness terms, as the T2M reference's `train_decomp_v3`. Returns the last L1 loss (NaN
/// with no steps). The decoder is built even then: its initialisation draws from libtorch's
/// seeded stream, which the later stages continue.
fn train_movement_autoencoder(
    ev: &Evaluator,
    config: &Config,
    train_pairs: &[Pair],
    b: usize,
    opts: &TrainOptions,
    rng: &mut StdRng,
) -> Result<f64> {
    let dec_vs = nn::VarStore::new(opts.device);
    let decoder = MovementConvDecoder::new(
        dec_vs.root() / "movement_decoder",
        config.dim_movement_latent,
        config.dim_movement_enc_hidden,
        config.dim_pose - 4,
    );
    let window = (train_pairs
        .iter()
        .map(|p| p.len)
        .min()
        .unwrap_or(config.unit_length as usize)
        .min(64)
        / config.unit_length as usize)
        * config.unit_length as usize;
    let mut final_ae_loss = f64::NAN;
    if opts.ae_steps > 0 {
        let mut opt_enc = AdamW::new(&ev.vs, opts.ae_lr, 0.0);
        let mut opt_dec = AdamW::new(&dec_vs, opts.ae_lr, 0.0);
        let pb = progress_bar(opts.ae_steps, "autoencoder", opts.progress);
        let f = config.dim_pose - 4;
        for step in 0..opts.ae_steps {
            let mut batch: Vec<Pair> = sample_batch(train_pairs, b, rng)
                .into_iter()
                .cloned()
                .collect();
            for p in batch.iter_mut() {
                p.start += rng.random_range(0..=(p.len - window));
                p.len = window;
            }
            let refs: Vec<&Pair> = batch.iter().collect();
            let (m, _) = motion_batch(ev, &refs);
            let x = m.narrow(-1, 0, f);
            let z = ev.nets.movement_encoder.forward_t(&x, true);
            let recon = decoder.forward(&z);
            let rec = (recon - &x).abs().mean(Kind::Float);
            let sparsity = z.abs().mean(Kind::Float);
            let smooth = (z.narrow(1, 1, z.size()[1] - 1) - z.narrow(1, 0, z.size()[1] - 1))
                .abs()
                .mean(Kind::Float);
            let loss: Tensor = &rec + 0.001 * sparsity + 0.001 * smooth;
            opt_enc.zero_grad();
            opt_dec.zero_grad();
            loss.backward();
            opt_enc.step();
            opt_dec.step();
            final_ae_loss = rec.double_value(&[]);
            pb.inc(1);
            if step % 10 == 0 {
                pb.set_message(format!("L1 {final_ae_loss:.4}"));
            }
        }
        pb.finish_and_clear();
    }
    Ok(final_ae_loss)
}

/// What stage 2 of [`train`] ended with.
struct Matching {
    best: f64,
    best_step: usize,
    final_loss: f64,
    /// `{step, train_loss, val_loss}` at each evaluation.
    log: Vec<serde_json::Value>,
}

/// Stage 2 of [`train`]: contrastive matching of text and motion embeddings (the T2M
/// reference's `train_tex_mot_match`), saving the evaluator to `out` whenever the validation
/// loss (the training loss without a val split) is the best so far.
fn train_matching(
    ev: &Evaluator,
    train_pairs: &[Pair],
    val_pairs: Option<&[Pair]>,
    b: usize,
    out: &Path,
    opts: &TrainOptions,
    rng: &mut StdRng,
) -> Result<Matching> {
    let mut opt = AdamW::new(&ev.vs, opts.lr, 0.0);
    let pb = progress_bar(opts.steps, "contrastive", opts.progress);
    let (mut best, mut best_step, mut final_loss) = (f64::INFINITY, 0usize, f64::NAN);
    let mut log = Vec::new();
    let mut saved = false;
    for step in 1..=opts.steps {
        let batch = sample_batch(train_pairs, b, rng);
        let toks: Vec<Vec<String>> = batch.iter().map(|p| p.tokens.clone()).collect();
        let tb = ev.text_batch(&toks);
        let (m, lens) = motion_batch(ev, &batch);
        let motion_emb = ev.motion_embeddings_t(&m, &lens, false);
        let text_emb = ev.text_embeddings_t(&tb);
        // Shift in 1..b (the reference draws 0..b-1; a zero shift would make the "negatives"
        // the positives themselves).
        let shift = rng.random_range(1..b) as i64;
        let (pos, neg) = contrastive_loss(&text_emb, &motion_emb, opts.margin, shift);
        let loss = &pos + &neg;
        opt.zero_grad();
        loss.backward();
        clip_grad_norm(&ev.vs, 0.5);
        opt.step();
        final_loss = loss.double_value(&[]);
        pb.inc(1);
        if step % 10 == 0 {
            pb.set_message(format!(
                "loss {final_loss:.3} (pos {:.3} neg {:.3})",
                pos.double_value(&[]),
                neg.double_value(&[])
            ));
        }
        if step % opts.eval_every.max(1) == 0 || step == opts.steps {
            let val = match val_pairs {
                Some(vp) => validation_loss(ev, vp, b, opts.margin)?,
                None => final_loss,
            };
            log.push(serde_json::json!({"step": step, "train_loss": final_loss, "val_loss": val}));
            if val < best || !saved {
                best = val;
                best_step = step;
                ev.save(out)?;
                saved = true;
            }
        }
    }
    pb.finish_and_clear();
    if !saved {
        ev.save(out)?;
    }

    Ok(Matching {
        best,
        best_step,
        final_loss,
        log,
    })
}

/// A stage's progress bar over `n` steps, hidden unless `show`.
fn progress_bar(n: usize, what: &str, show: bool) -> indicatif::ProgressBar {
    let pb = if show {
        indicatif::ProgressBar::new(n as u64)
    } else {
        indicatif::ProgressBar::hidden()
    };
    pb.set_style(
        indicatif::ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} {msg} ({eta})")
            .expect("a valid progress template")
            .progress_chars("=> "),
    );
    pb.set_prefix(what.to_string());
    pb
}

/// Mean contrastive loss over the validation pairs (shift 1, no grad).
fn validation_loss(ev: &Evaluator, vp: &[Pair], b: usize, margin: f64) -> Result<f64> {
    let mut total = 0.0;
    let mut n = 0;
    for chunk in vp.chunks(b) {
        if chunk.len() < 2 {
            continue;
        }
        let refs: Vec<&Pair> = chunk.iter().collect();
        let toks: Vec<Vec<String>> = chunk.iter().map(|p| p.tokens.clone()).collect();
        let (m, lens) = motion_batch(ev, &refs);
        let l = tch::no_grad(|| {
            let (p, q) = contrastive_loss(
                &ev.text_embeddings(&toks),
                &ev.motion_embeddings(&m, &lens),
                margin,
                1,
            );
            (p + q).double_value(&[])
        });
        total += l;
        n += 1;
    }
    Ok(if n == 0 {
        f64::INFINITY
    } else {
        total / n as f64
    })
}
