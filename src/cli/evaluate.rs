//! `reindiffuse evaluate --data DIR --evaluator DIR [--model CKPT ...] [--reps 20]`: the paper's
//! Table 1 (Real row from the dataset's test split, one row per model), printed and written as
//! markdown and JSON.
use crate::device::DeviceSpec;
use crate::eval::{evaluator::Evaluator, protocol};
use crate::motion::{
    dataset::{Dataset, Split},
    normalize::Normalizer,
    skeleton::Skeleton,
};
use anyhow::{bail, ensure, Context};
use std::path::PathBuf;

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
    #[arg(long, default_value_t = 32)]
    pub batch: usize,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output stem: writes STEM.md and STEM.json.
    #[arg(long, default_value = "evaluation")]
    pub out: PathBuf,
    #[arg(long, default_value = "auto")]
    pub device: DeviceSpec,
}

/// Runs the protocol and writes the table.
pub fn run(a: Args) -> anyhow::Result<()> {
    ensure!(a.reps > 0, "--reps must be at least 1");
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
    if !a.model.is_empty() {
        // The seam is protocol::MotionGenerator; the MDM sampler needs crate::text (the frozen
        // text encoder), which is not on main yet.
        bail!(
            "--model: the MDM sampler is not wired into `evaluate` yet (needs the text encoder on main); \
             run without --model for the Real row, or implement eval::protocol::MotionGenerator"
        );
    }
    let opts = protocol::ProtocolOptions {
        reps: a.reps,
        batch: a.batch,
        seed: a.seed,
        ..Default::default()
    };
    let rows_total = 1 + a.model.len();
    let pb = indicatif::ProgressBar::new((rows_total * a.reps) as u64);
    pb.set_style(
        indicatif::ProgressStyle::with_template(
            "evaluate [{bar:30}] {pos}/{len} repetitions ({eta})",
        )
        .unwrap(),
    );
    let real = protocol::real_stats(&ev, &ds, &opts)?;
    let rows = vec![protocol::evaluate_row(&ev, &ds, &real, None, &opts, &pb)?];
    pb.finish_and_clear();
    let md = protocol::markdown_table(&rows);
    print!("{md}");
    let json = serde_json::json!({
        "data": a.data, "evaluator": a.evaluator, "test_motions": ds.len(), "options": opts, "rows": rows,
    });
    let stem = a.out.to_string_lossy().to_string();
    crate::motion::io::write_atomic(
        std::path::Path::new(&format!("{stem}.md")),
        md.as_bytes(),
    )?;
    crate::motion::io::write_atomic(
        std::path::Path::new(&format!("{stem}.json")),
        serde_json::to_string_pretty(&json)?.as_bytes(),
    )?;
    for r in &rows {
        eprintln!(
            "{}: sampling {:.2} s, embedding {:.2} s, metrics {:.2} s over {} repetition(s)",
            r.name, r.timing.sampling_s, r.timing.embedding_s, r.timing.metrics_s, r.reps
        );
    }
    eprintln!("wrote {stem}.md and {stem}.json");
    Ok(())
}
