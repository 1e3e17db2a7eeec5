//! `reindiffuse evaluate --data DIR --evaluator DIR [--model CKPT ...] [--reps 20]`: the paper's
//! Table 1 (Real row from the dataset's test split, one row per model), printed and written as
//! markdown, JSON and a bar chart (PNG).
use crate::device::DeviceSpec;
use crate::eval::{evaluator::Evaluator, protocol};
use crate::model::checkpoint::Checkpoint;
use crate::motion::{
    dataset::{Dataset, Split},
    normalize::{Normalizer, SAME_STATS_TOLERANCE},
    skeleton::Skeleton,
};
use anyhow::{ensure, Context};
use std::path::{Path, PathBuf};
use tch::{Device, Tensor};

/// Arguments of `reindiffuse evaluate`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Dataset folder (HumanML3D layout); its test split is evaluated.
    #[arg(long)]
    pub data: PathBuf,
    /// Evaluator folder (from `train-evaluator` or tools/convert_t2m_evaluator.py).
    #[arg(long)]
    pub evaluator: PathBuf,
    /// MDM checkpoint folder(s), one table row each.
    #[arg(long)]
    pub model: Vec<PathBuf>,
    /// Repetitions (the reference protocol uses 20).
    #[arg(long, default_value_t = 20)]
    pub reps: usize,
    /// Motions generated and embedded per call.
    #[arg(long, default_value_t = 32)]
    pub batch: usize,
    /// Seed of the first repetition.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output stem: writes STEM.md, STEM.json and STEM.png.
    #[arg(long, default_value = "evaluation")]
    pub out: PathBuf,
    /// Denoising steps of the MDM sampler (the trained schedule respaced) [default: each
    /// model's `sample_steps`, 50 when its config.json has none].
    #[arg(long)]
    pub steps: Option<usize>,
    /// ancestral, ddim or dpmpp2m [default: each model's `sampler`, ancestral when its
    /// config.json has none].
    #[arg(long)]
    pub sampler: Option<crate::diffusion::Sampler>,
    /// Classifier-free guidance scale of the MDM sampler.
    #[arg(long, default_value_t = 2.5)]
    pub guidance: f64,
    /// Also measure the real-vs-real FID floor: the motions of this other split (`val`, `train`;
    /// disjoint from the test split) against the test motions' statistics, as a row
    /// `Real (SPLIT vs test)`. The Real row compares the test motions with themselves.
    #[arg(long)]
    pub real_floor: Option<Split>,
    /// Multimodality: generations per caption (0 skips multimodality).
    #[arg(long, default_value_t = 10)]
    pub mm_generations: usize,
    /// Multimodality: captions per repetition (MDM's mm_num_samples).
    #[arg(long, default_value_t = 100)]
    pub mm_texts: usize,
    /// Evaluate a model whose Mean/Std differ from the dataset's (normally a model trained on
    /// another dataset: an error).
    #[arg(long)]
    pub allow_stats_mismatch: bool,
    /// auto, cpu, cuda or cuda:N.
    #[arg(long, default_value = "auto")]
    pub device: DeviceSpec,
    /// libtorch CPU threads.
    #[command(flatten)]
    pub threads: super::ThreadsArg,
}

/// An MDM checkpoint as a [`protocol::MotionGenerator`]: guided sampling, then the model's own
/// Mean/Std undone so the protocol sees dataset-space features. Each call uses the next seed, so
/// repeated captions (multimodality) get different noise.
pub struct MdmGenerator {
    /// The table row's name.
    pub name: String,
    /// The model sampled from.
    pub checkpoint: Checkpoint,
    /// Denoising steps.
    pub steps: usize,
    /// The sampler.
    pub method: crate::diffusion::Sampler,
    /// Classifier-free guidance scale.
    pub guidance: f64,
    /// Seed of the next call's noise.
    pub seed: u64,
}

impl protocol::MotionGenerator for MdmGenerator {
    fn name(&self) -> String {
        self.name.clone()
    }
    fn generate(&mut self, texts: &[String], lengths: &[usize]) -> anyhow::Result<Tensor> {
        let refs: Vec<&str> = texts.iter().map(String::as_str).collect();
        let x = self.checkpoint.sampler_with(self.method).sample(
            &refs,
            lengths,
            self.seed,
            self.steps,
            self.guidance,
        )?;
        self.seed = self.seed.wrapping_add(1);
        Ok(self
            .checkpoint
            .normalizer
            .denormalize(&x.to_device(Device::Cpu)))
    }
}

/// Largest |a - b| between two statistics vectors.
/// Loads a checkpoint and checks it against the dataset: same skeleton and feature size, and
/// (unless allowed) the same Mean/Std.
pub fn load_generator(
    path: &Path,
    ds: &Dataset,
    a: &Args,
    device: Device,
) -> anyhow::Result<MdmGenerator> {
    let ck = Checkpoint::load(path, device)
        .with_context(|| format!("loading model {}", path.display()))?;
    let (fm, fd) = (ck.normalizer.dim(), ds.normalizer.dim());
    ensure!(
        fm == fd,
        "model {} generates {fm}-d features ({} skeleton) but dataset {} has {fd}-d ({} skeleton)",
        path.display(),
        ck.skeleton.name,
        ds.root.display(),
        ds.skeleton.name
    );
    ensure!(
        ck.skeleton.num_joints() == ds.skeleton.num_joints(),
        "model {} uses the {} skeleton ({} joints), dataset {} the {} ({} joints)",
        path.display(),
        ck.skeleton.name,
        ck.skeleton.num_joints(),
        ds.root.display(),
        ds.skeleton.name,
        ds.skeleton.num_joints()
    );
    let (dm, dsd) = ck.normalizer.max_abs_diff(&ds.normalizer);
    if dm > SAME_STATS_TOLERANCE || dsd > SAME_STATS_TOLERANCE {
        let msg = format!(
            "model {} was trained with other Mean/Std than dataset {} (max |diff| mean {dm:.3e}, std {dsd:.3e})",
            path.display(),
            ds.root.display()
        );
        ensure!(
            a.allow_stats_mismatch,
            "{msg}: is it a model of another dataset? (--allow-stats-mismatch evaluates it anyway)"
        );
        eprintln!("warning: {msg}");
    }
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| path.display().to_string());
    Ok(MdmGenerator {
        name,
        steps: ck.sampling_steps(a.steps),
        method: ck.sampling_method(a.sampler),
        checkpoint: ck,
        guidance: a.guidance,
        seed: a.seed,
    })
}

/// Runs the protocol and writes the table.
pub fn run(a: Args) -> anyhow::Result<()> {
    ensure!(a.reps > 0, "--reps must be at least 1");
    a.threads.apply();
    let device = a.device.resolve()?;
    let norm = Normalizer::from_dir(&a.data)?;
    let skel = Skeleton::for_feature_dim(norm.dim()).with_context(|| {
        format!(
            "{}: Mean.npy has {} features, neither HumanML3D (263) nor KIT (251)",
            a.data.display(),
            norm.dim()
        )
    })?;
    let ds = Dataset::open(&a.data, Split::Test, skel)?;
    let ev = Evaluator::load(&a.evaluator, device)?;
    ev.check_features(
        &format!("dataset {} (Mean.npy)", a.data.display()),
        norm.dim() as i64,
    )?;
    ensure!(a.steps != Some(0), "--steps must be at least 1");
    ensure!(a.guidance.is_finite(), "--guidance must be a finite number");
    ensure!(
        a.mm_generations != 1,
        "--mm-generations must be 0 (skip) or at least 2"
    );
    ensure!(
        ev.config.dim_pose as usize == ds.skeleton.feature_dim(),
        "evaluator {} reads {}-d features, the dataset's {} skeleton has {}",
        a.evaluator.display(),
        ev.config.dim_pose,
        ds.skeleton.name,
        ds.skeleton.feature_dim()
    );
    // Every model is loaded (and checked) before any time is spent evaluating.
    let mut gens = a
        .model
        .iter()
        .map(|m| load_generator(m, &ds, &a, device))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let opts = protocol::ProtocolOptions {
        reps: a.reps,
        batch: a.batch,
        seed: a.seed,
        mm_texts: a.mm_texts,
        mm_generations: a.mm_generations,
        mm_times: crate::eval::stats::MULTIMODALITY_TIMES.min(a.mm_generations),
        ..Default::default()
    };
    let rows_total = 1 + usize::from(a.real_floor.is_some()) + a.model.len();
    let pb = indicatif::ProgressBar::new((rows_total * a.reps) as u64);
    pb.set_style(
        indicatif::ProgressStyle::with_template(
            "evaluate [{bar:30}] {pos}/{len} repetitions ({eta})",
        )
        .unwrap(),
    );
    let real = protocol::real_stats(&ev, &ds, &opts)?;
    let mut rows = vec![protocol::evaluate_row(&ev, &ds, &real, None, &opts, &pb)?];
    if let Some(split) = a.real_floor {
        ensure!(
            !matches!(split, Split::Test | Split::All),
            "--real-floor {split:?} overlaps the test split: use val or train"
        );
        let other = Dataset::open(&a.data, split, skel)?;
        let mut row = protocol::evaluate_row(&ev, &other, &real, None, &opts, &pb)?;
        row.name = format!(
            "Real ({} vs test, {} motions)",
            split.file_name().trim_end_matches(".txt"),
            other.len()
        );
        rows.push(row);
    }
    for g in gens.iter_mut() {
        rows.push(protocol::evaluate_row(
            &ev,
            &ds,
            &real,
            Some(g as &mut dyn protocol::MotionGenerator),
            &opts,
            &pb,
        )?);
    }
    pb.finish_and_clear();
    let sampling: Vec<_> = gens
        .iter()
        .map(|g| serde_json::json!({"model": g.name, "sampler": g.method, "steps": g.steps}))
        .collect();
    let md = protocol::markdown_table(&rows);
    print!("{md}");
    let json = serde_json::json!({
        "data": a.data, "evaluator": a.evaluator, "test_motions": ds.len(), "options": opts, "rows": rows,
        "models": a.model, "sampling": sampling, "guidance": a.guidance,
    });
    let stem = a.out.to_string_lossy().to_string();
    crate::motion::io::write_atomic(std::path::Path::new(&format!("{stem}.md")), md.as_bytes())?;
    crate::motion::io::write_atomic(
        std::path::Path::new(&format!("{stem}.json")),
        serde_json::to_string_pretty(&json)?.as_bytes(),
    )?;
    let chart_rows: Vec<super::chart::ChartRow> = rows.iter().map(Into::into).collect();
    let name = a.out.file_name().unwrap_or_default().to_string_lossy();
    super::chart::table_png(
        &chart_rows,
        &super::chart::default_title(&name, Some(a.guidance)),
        Path::new(&format!("{stem}.png")),
    )?;
    for r in &rows {
        eprintln!(
            "{}: sampling {:.2} s, embedding {:.2} s, metrics {:.2} s over {} repetition(s)",
            r.name, r.timing.sampling_s, r.timing.embedding_s, r.timing.metrics_s, r.reps
        );
    }
    eprintln!("wrote {stem}.md, {stem}.json and {stem}.png");
    Ok(())
}
