//! A pre-training run (`reindiffuse pretrain`): the loop around [`Trainer::train_step`], the
//! checkpoint folder it writes, its log, and exact resume. The CLI only parses flags into a
//! [`PretrainSpec`] and shows progress.
//!
//! The folder: the model (`model.safetensors`, `config.json`), `Mean.npy` / `Std.npy`, the
//! optimizer state ([`super::OPTIMIZER_FILE`]), [`TRAIN_STATE_FILE`], [`LOG_FILE`] and
//! [`LOSS_PLOT_FILE`], written whole into a temporary folder and swapped into place, so a crash
//! mid-save keeps the last good checkpoint.
use super::checkpoint::save_normalizer;
use super::run_log::{columns, read_log, write_log, LogRow, LOG_FILE};
use super::{Config, LossTerms, Mdm, TrainOptions, Trainer, CONFIG_FILE, OPTIMIZER_FILE};
use crate::motion::dataset::{Dataset, Split};
use crate::motion::normalize::Normalizer;
use crate::motion::skeleton::Skeleton;
use crate::render::plot::{curve_png, Chart};
use crate::text::load_encoder;
use anyhow::{ensure, Context};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use std::time::Instant;

/// The run's settings and position: `train_state.json`.
pub const TRAIN_STATE_FILE: &str = "train_state.json";
/// The loss curve of [`LOG_FILE`].
pub const LOSS_PLOT_FILE: &str = "loss.png";

/// What a pre-training run is asked to do (the flags of `reindiffuse pretrain`).
#[derive(Debug, Clone)]
pub struct PretrainSpec {
    /// Dataset folder in the HumanML3D layout.
    pub data: PathBuf,
    /// Checkpoint folder.
    pub out: PathBuf,
    /// Architecture: a preset name or a config.json path (a resumed run keeps its own).
    pub config: String,
    /// Text encoder spec overriding the config's.
    pub text_encoder: Option<String>,
    /// Learning rate overriding the config's.
    pub lr: Option<f64>,
    /// The step to reach.
    pub steps: u64,
    /// Motions per step, per micro-batch, and worker threads ([`TrainOptions`]).
    pub batch: usize,
    /// Motions per micro-batch (gradients accumulate over a step's micro-batches).
    pub micro_batch: usize,
    /// Worker threads.
    pub workers: usize,
    /// Dataset split to train on.
    pub split: Split,
    /// A checkpoint every this many steps (and at the end).
    pub save_every: u64,
    /// Seed of the initial weights, batches, timesteps and noise.
    pub seed: u64,
    /// Continue the run in `out` exactly.
    pub resume: bool,
}

/// `train_state.json`.
#[derive(Debug, Serialize, Deserialize)]
struct TrainState {
    step: u64,
    seed: u64,
    batch: usize,
    lr: f64,
    data: String,
}

/// One row of a pre-training log: the step's losses ([`LossTerms`]) and the run's wall-clock
/// seconds when it ended (over resumes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PretrainRow {
    /// The step.
    pub step: u64,
    /// Its losses.
    pub terms: LossTerms,
    /// Wall-clock seconds of the run when it ended.
    pub secs: f64,
}

impl LogRow for PretrainRow {
    const COLUMNS: &'static [&'static str] = &[
        "step",
        "loss",
        "l_simple",
        "l_xyz",
        "l_vel",
        "l_fc",
        "elapsed_s",
    ];

    fn step(&self) -> u64 {
        self.step
    }

    fn values(&self) -> Vec<f64> {
        let t = &self.terms;
        vec![
            self.step as f64,
            t.loss,
            t.simple,
            t.xyz,
            t.vel,
            t.fc,
            self.secs,
        ]
    }

    fn from_values(v: &[f64]) -> anyhow::Result<Self> {
        let [step, loss, simple, xyz, vel, fc, secs] = columns::<7>(v)?;
        let terms = LossTerms {
            loss,
            simple,
            xyz,
            vel,
            fc,
        };
        Ok(PretrainRow {
            step: step as u64,
            terms,
            secs,
        })
    }
}

/// A pre-training run: trainer, data, log.
pub struct PretrainRun {
    /// What the run was asked for.
    pub spec: PretrainSpec,
    /// Model, optimizer and schedule.
    pub trainer: Trainer,
    /// The training split.
    pub data: Dataset,
    /// Every step's row so far (over resumes).
    pub log: Vec<PretrainRow>,
}

impl PretrainRun {
    /// A new run (its `out` must not hold a checkpoint) or, with `spec.resume`, the one saved in
    /// `out`, continued exactly (weights, optimizer moments, step; the random stream is a
    /// function of seed and step).
    pub fn open(spec: PretrainSpec, device: tch::Device) -> anyhow::Result<Self> {
        ensure!(spec.steps > 0, "--steps must be positive");
        ensure!(spec.batch > 0, "--batch must be positive");
        ensure!(
            spec.lr.is_none_or(|lr| lr > 0.0 && lr.is_finite()),
            "--lr must be positive"
        );
        ensure!(spec.save_every > 0, "--save-every must be positive");
        ensure!(spec.workers > 0, "--workers must be positive");
        let mut cfg = if spec.resume {
            Config::load(spec.out.join(CONFIG_FILE))
                .context("--resume: no checkpoint to resume in --out")?
        } else {
            ensure!(
                !spec.out.join(CONFIG_FILE).exists(),
                "{} holds a checkpoint: pass --resume to continue it, or choose another --out",
                spec.out.display()
            );
            Config::from_name_or_file(&spec.config)?
        };
        if let Some(t) = &spec.text_encoder {
            cfg.text_encoder = t.clone();
        }
        if let Some(lr) = spec.lr {
            cfg.lr = lr;
        }
        let text = load_encoder(&cfg.text_encoder, device)?;
        ensure!(
            text.dim() == cfg.text_dim,
            "text encoder {} gives {}-d embeddings but the config has text_dim {}",
            cfg.text_encoder,
            text.dim(),
            cfg.text_dim
        );
        let probe = Normalizer::from_dir(&spec.data)?;
        let skel = Skeleton::for_feature_dim(probe.dim()).with_context(|| {
            format!(
                "{}: no skeleton has {} features",
                spec.data.display(),
                probe.dim()
            )
        })?;
        ensure!(
            cfg.input_feats() == skel.feature_dim() as i64,
            "config has {} features, the data {}",
            cfg.input_feats(),
            skel.feature_dim()
        );
        let data = Dataset::open(&spec.data, spec.split, skel)?;
        ensure!(
            !data.is_empty(),
            "{}: no motions of usable length in {}",
            spec.data.display(),
            spec.split.file_name()
        );
        // The initial weights come from libtorch's global generator: seeded, so the same seed
        // gives the same checkpoint in every process.
        tch::manual_seed(spec.seed as i64);
        let model = if spec.resume {
            Mdm::load(&spec.out, device)?
        } else {
            Mdm::new(&cfg, device)?
        };
        let opts = TrainOptions {
            batch: spec.batch,
            lr: cfg.lr,
            seed: spec.seed,
            micro_batch: spec.micro_batch,
            workers: spec.workers,
            ..Default::default()
        };
        let mut trainer = Trainer::new(model, text, data.normalizer.clone(), skel, opts)?;
        let mut log = Vec::new();
        if spec.resume {
            trainer.opt.load(&spec.out.join(OPTIMIZER_FILE))?;
            log = read_log(&spec.out.join(LOG_FILE), trainer.step())?;
        }
        Ok(PretrainRun {
            spec,
            trainer,
            data,
            log,
        })
    }

    /// Steps taken so far.
    pub fn step(&self) -> u64 {
        self.trainer.step()
    }

    /// Embeds every caption of the data once (the text encoder is frozen); `on_chunk(done,
    /// total)` reports progress. Returns the number of distinct captions.
    pub fn embed_captions(&self, on_chunk: impl FnMut(usize, usize)) -> anyhow::Result<usize> {
        self.trainer.warm_text(&self.data, on_chunk)
    }

    /// Trains to `spec.steps`, saving every `spec.save_every` steps and at the end; `on_step`
    /// sees each step's row as it is logged. A failing step returns its error with the last
    /// saved checkpoint intact.
    pub fn train(&mut self, mut on_step: impl FnMut(&PretrainRow)) -> anyhow::Result<()> {
        let t0 = Instant::now();
        let secs0 = self.log.last().map_or(0.0, |r| r.secs);
        while self.step() < self.spec.steps {
            self.trainer.reseed_for_step(self.step());
            let terms = self.trainer.train_step(&self.data)?;
            let row = PretrainRow {
                step: self.step(),
                terms,
                secs: secs0 + t0.elapsed().as_secs_f64(),
            };
            self.log.push(row);
            on_step(&row);
            if row.step.is_multiple_of(self.spec.save_every) || row.step == self.spec.steps {
                self.save()?;
            }
        }
        Ok(())
    }

    /// Writes the whole checkpoint folder (module doc).
    pub fn save(&self) -> anyhow::Result<()> {
        let tr = &self.trainer;
        let state = TrainState {
            step: self.step(),
            seed: self.spec.seed,
            batch: self.spec.batch,
            lr: tr.opts.lr,
            data: self.spec.data.display().to_string(),
        };
        crate::motion::io::write_dir_atomic(&self.spec.out, |tmp| {
            tr.model.save(tmp)?;
            save_normalizer(&tr.normalizer, tmp)?;
            tr.opt.save(&tmp.join(OPTIMIZER_FILE))?;
            std::fs::write(
                tmp.join(TRAIN_STATE_FILE),
                serde_json::to_string_pretty(&state)?,
            )?;
            write_log(&tmp.join(LOG_FILE), &self.log)?;
            let losses: Vec<(f64, f64)> = self
                .log
                .iter()
                .map(|r| (r.step as f64, r.terms.loss))
                .collect();
            let chart = Chart {
                title: "MDM pre-training loss",
                x_label: "optimisation step",
                y_label: "loss (L_simple + geometric terms)",
                log_y: true,
            };
            curve_png(&losses, &chart, &tmp.join(LOSS_PLOT_FILE))
        })
    }
}
