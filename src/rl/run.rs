//! A fine-tuning run (the `finetune` binary): the loop around [`ReinDiffuse::train_step`], the
//! periodic physical evaluation, the checkpoint folder, its logs, and exact resume. The binary
//! only parses flags into a [`FinetuneSpec`] and a [`FinetuneConfig`] and shows progress.
//!
//! The folder is self-contained (loadable by `reindiffuse generate`): the RL policy's model
//! files, `Mean.npy` / `Std.npy`, the optimizer state, [`super::trainer::STATE_FILE`] (and the
//! behaviour policy when it is refreshed), [`LOG_FILE`] (one [`StepStats`] row per step),
//! [`EVAL_FILE`] and the curves [`REWARD_PLOT_FILE`], [`L_SIMPLE_PLOT_FILE`]. It is written whole
//! into a temporary folder and swapped into place: a crash, a NaN or Ctrl-C keeps the last good
//! checkpoint.
use super::config::FinetuneConfig;
use super::trainer::{ReinDiffuse, StepStats};
use crate::eval::physical::PhysicalMetrics;
use crate::model::run_log::{columns, read_log, write_log, LogRow, LOG_FILE};
use crate::motion::dataset::{Dataset, Split};
use crate::motion::io::{recover_dir, write_dir_atomic};
use crate::motion::normalize::SAME_STATS_TOLERANCE;
use crate::motion::padding::MAX_FRAMES;
use crate::render::plot::{curve_png, Chart};
use anyhow::{ensure, Context};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

/// The periodic evaluation's log: one [`EvalRow`] per evaluation.
pub const EVAL_FILE: &str = "eval.csv";
/// The RL policy's total reward per step (PPO: of the behaviour policy's actions).
pub const REWARD_PLOT_FILE: &str = "reward.png";
/// `L_simple` per step.
pub const L_SIMPLE_PLOT_FILE: &str = "l_simple.png";
/// Seed of the periodic evaluation's noise: the same in every evaluation, so they compare.
pub const EVAL_SEED: u64 = 1234;

/// What a fine-tuning run is asked to do besides its [`FinetuneConfig`] (the flags of
/// `finetune`).
#[derive(Debug, Clone)]
pub struct FinetuneSpec {
    /// The pretrained checkpoint: the frozen behaviour policy and the RL policy's start.
    pub pretrained: PathBuf,
    /// Dataset folder in the HumanML3D layout, with the pretrained model's Mean/Std.
    pub data: PathBuf,
    /// Dataset split to train on.
    pub split: Split,
    /// Checkpoint folder.
    pub out: PathBuf,
    /// Continue the run in `out` exactly (optimizer, step, random stream).
    pub resume: bool,
    /// A checkpoint every this many steps (and at the end).
    pub save_every: u64,
    /// The physical metrics of generated motions every this many steps (0: never), on the
    /// first `eval_num` captions of the val split (else the training split), sampled with
    /// `eval_steps` steps at guidance `eval_guidance`.
    pub eval_every: u64,
    /// See `eval_every`.
    pub eval_num: usize,
    /// See `eval_every`.
    pub eval_steps: usize,
    /// See `eval_every`.
    pub eval_guidance: f64,
}

/// One row of [`EVAL_FILE`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EvalRow {
    /// The step evaluated after.
    pub step: u64,
    /// The generated motions' physical metrics.
    pub metrics: PhysicalMetrics,
}

impl LogRow for EvalRow {
    const COLUMNS: &'static [&'static str] =
        &["step", "skate_ratio", "float_m", "penetrate_m", "clip_m"];

    fn step(&self) -> u64 {
        self.step
    }

    fn values(&self) -> Vec<f64> {
        let m = &self.metrics;
        vec![
            self.step as f64,
            m.skate_ratio,
            m.float_m,
            m.penetrate_m,
            m.clip_m,
        ]
    }

    fn from_values(v: &[f64]) -> anyhow::Result<Self> {
        let [step, skate_ratio, float_m, penetrate_m, clip_m] = columns::<5>(v)?;
        let metrics = PhysicalMetrics {
            skate_ratio,
            float_m,
            penetrate_m,
            clip_m,
        };
        Ok(EvalRow {
            step: step as u64,
            metrics,
        })
    }
}

impl LogRow for StepStats {
    const COLUMNS: &'static [&'static str] = &StepStats::COLUMNS;

    fn step(&self) -> u64 {
        self.step
    }

    fn values(&self) -> Vec<f64> {
        StepStats::values(self).to_vec()
    }

    /// Also the 14- and 15-column logs of earlier versions (missing columns read as 0).
    fn from_values(v: &[f64]) -> anyhow::Result<Self> {
        ensure!(
            matches!(v.len(), 14 | 15) || v.len() == StepStats::COLUMNS.len(),
            "expected {} columns, got {}",
            StepStats::COLUMNS.len(),
            v.len()
        );
        Ok(StepStats::from_values(v))
    }
}

/// A fine-tuning run: the ReinDiffuse state, its data, logs and evaluation captions.
pub struct FinetuneRun {
    /// What the run was asked for.
    pub spec: FinetuneSpec,
    /// Policies, optimizer and schedule.
    pub rd: ReinDiffuse,
    /// The training split.
    pub data: Dataset,
    /// Every step's stats so far (over resumes).
    pub log: Vec<StepStats>,
    /// Every periodic evaluation so far.
    pub evals: Vec<EvalRow>,
    /// `(caption, frames)` of the periodic evaluation.
    pub eval_prompts: Vec<(String, usize)>,
}

impl FinetuneRun {
    /// A new run (`out` must be absent or empty) or, with `spec.resume`, the one saved in
    /// `out`, continued exactly with `cfg`. The data must carry the pretrained model's Mean/Std.
    pub fn open(
        spec: FinetuneSpec,
        cfg: FinetuneConfig,
        device: tch::Device,
    ) -> anyhow::Result<Self> {
        ensure!(spec.save_every > 0, "--save-every must be positive");
        let rd = if spec.resume {
            let dir = recover_dir(&spec.out)
                .with_context(|| format!("--resume: no checkpoint at {}", spec.out.display()))?;
            ReinDiffuse::resume(&dir, &spec.pretrained, cfg, device)?
        } else {
            ensure!(
                !spec.out.exists() || std::fs::read_dir(&spec.out)?.next().is_none(),
                "{} exists and is not empty: pass --resume to continue it, or choose another --out",
                spec.out.display()
            );
            ReinDiffuse::new(&spec.pretrained, cfg, device)?
        };
        let data = Dataset::open(&spec.data, spec.split, rd.rl.skeleton)?;
        ensure!(
            !data.is_empty(),
            "{}: no motions of usable length in {}",
            spec.data.display(),
            spec.split.file_name()
        );
        check_statistics(&data, &rd)?;
        let eval_prompts = eval_prompts(&spec.data, &data, spec.eval_num, &rd)?;
        let (log, evals) = if spec.resume {
            (
                read_log(&spec.out.join(LOG_FILE), rd.step)?,
                read_log(&spec.out.join(EVAL_FILE), rd.step)?,
            )
        } else {
            (Vec::new(), Vec::new())
        };
        Ok(FinetuneRun {
            spec,
            rd,
            data,
            log,
            evals,
            eval_prompts,
        })
    }

    /// Steps taken so far.
    pub fn step(&self) -> u64 {
        self.rd.step
    }

    /// Trains to the config's `steps`: evaluates at step 0 of a new run and every `eval_every`
    /// steps, saves every `save_every` steps and at the end (also when `stop` is raised, which
    /// is checked between steps). `on_step` sees each step's statistics, `on_eval` each
    /// evaluation. A failing step returns its error with the last good checkpoint intact.
    pub fn train(
        &mut self,
        stop: &AtomicBool,
        mut on_step: impl FnMut(&StepStats),
        mut on_eval: impl FnMut(&EvalRow),
    ) -> anyhow::Result<()> {
        let every = self.spec.eval_every;
        if self.step() == 0 && every > 0 && self.evals.is_empty() {
            self.evaluate(&mut on_eval)?;
        }
        let t0 = std::time::Instant::now();
        let secs0 = self.log.last().map_or(0.0, |s| s.secs);
        while self.step() < self.rd.cfg.steps && !stop.load(Ordering::SeqCst) {
            let s = self.rd.train_step(&self.data).map_err(|e| {
                e.context(format!(
                    "training stopped; the last good checkpoint in {} is intact (resume with --resume)",
                    self.spec.out.display()
                ))
            })?;
            let s = StepStats {
                secs: secs0 + t0.elapsed().as_secs_f64(),
                ..s
            };
            self.log.push(s);
            on_step(&s);
            if every > 0 && s.step.is_multiple_of(every) {
                self.evaluate(&mut on_eval)?;
            }
            if s.step.is_multiple_of(self.spec.save_every) {
                self.save()?;
            }
        }
        self.save()
    }

    /// The four physical metrics of plain-x0 samples of the evaluation captions (fixed seed
    /// [`EVAL_SEED`]), appended to the evaluation log. Nothing without captions.
    fn evaluate(&mut self, on_eval: &mut impl FnMut(&EvalRow)) -> anyhow::Result<()> {
        if self.eval_prompts.is_empty() {
            return Ok(());
        }
        let texts: Vec<&str> = self.eval_prompts.iter().map(|p| p.0.as_str()).collect();
        let lengths: Vec<usize> = self.eval_prompts.iter().map(|p| p.1).collect();
        let (steps, guidance) = (self.spec.eval_steps, self.spec.eval_guidance);
        let metrics = self
            .rd
            .evaluate_physics(&texts, &lengths, EVAL_SEED, steps, guidance)?;
        let row = EvalRow {
            step: self.step(),
            metrics,
        };
        self.evals.push(row);
        on_eval(&row);
        Ok(())
    }

    /// Writes the whole checkpoint folder (module doc).
    pub fn save(&self) -> anyhow::Result<()> {
        write_dir_atomic(&self.spec.out, |tmp| {
            self.rd.save(tmp, &self.spec.pretrained)?;
            write_log(&tmp.join(LOG_FILE), &self.log)?;
            write_log(&tmp.join(EVAL_FILE), &self.evals)?;
            let series = |f: fn(&StepStats) -> f64| {
                self.log
                    .iter()
                    .map(|s| (s.step as f64, f(s)))
                    .collect::<Vec<_>>()
            };
            let reward = Chart {
                title: "ReinDiffuse fine-tuning: total reward per frame",
                x_label: "fine-tuning step",
                y_label: "sum of the 4 rewards (max 4)",
                log_y: false,
            };
            curve_png(
                &series(|s| s.reward_total),
                &reward,
                &tmp.join(REWARD_PLOT_FILE),
            )?;
            let simple = Chart {
                title: "ReinDiffuse fine-tuning: L_simple on data",
                x_label: "fine-tuning step",
                y_label: "L_simple (masked MSE of x0)",
                log_y: true,
            };
            curve_png(
                &series(|s| s.l_simple),
                &simple,
                &tmp.join(L_SIMPLE_PLOT_FILE),
            )
        })
    }
}

/// The model and the dataset must share the feature statistics the model was trained with.
fn check_statistics(data: &Dataset, rd: &ReinDiffuse) -> anyhow::Result<()> {
    let (dm, ds) = data.normalizer.max_abs_diff(&rd.rl.normalizer);
    let diff = dm.max(ds);
    ensure!(
        diff < SAME_STATS_TOLERANCE,
        "{}: Mean/Std differ from the checkpoint's (max diff {diff:.3e}): fine-tune on the data the model was pretrained with",
        data.root.display()
    );
    Ok(())
}

/// `(caption, frames)` pairs for the periodic evaluation: the val split if present, else the
/// training data.
fn eval_prompts(
    root: &Path,
    data: &Dataset,
    n: usize,
    rd: &ReinDiffuse,
) -> anyhow::Result<Vec<(String, usize)>> {
    let val = Dataset::open(root, Split::Val, rd.rl.skeleton)
        .ok()
        .filter(|d| !d.is_empty());
    let src = val.as_ref().unwrap_or(data);
    Ok(src
        .samples
        .iter()
        .take(n)
        .map(|s| (s.captions[0].text.clone(), s.len().min(MAX_FRAMES)))
        .collect())
}
