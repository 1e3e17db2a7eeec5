//! `reindiffuse metrics FILE_OR_DIR... [--mean M --std S] [--format json|table]`: the four
//! physical metrics of motion files (joints or features), one JSON object per motion, then the
//! mean over the set.
use crate::eval::physical::{physical_metrics, PhysicalMetrics};
use crate::motion::{io::read_motion, stats::FeatureStats};
use anyhow::{bail, Context, Result};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Output layout.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// One JSON object per line: each motion, then `{"mean": {...}, "motions": N}`.
    Json,
    /// The paper's table columns, one row per motion and a mean row.
    Table,
}

/// Arguments of `reindiffuse metrics`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Motion `.npy` files: joints `[T, 22, 3]` / `[T, 21, 3]` or features `[T, 263]` / `[T, 251]`; a folder
    /// stands for the `.npy` files in it.
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
    /// Mean.npy of normalised feature files (with --std); joint files ignore it.
    #[arg(long, requires = "std")]
    pub mean: Option<PathBuf>,
    /// Std.npy of normalised feature files (with --mean).
    #[arg(long, requires = "mean")]
    pub std: Option<PathBuf>,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Json)]
    pub format: Format,
}

/// Expands folders into their `.npy` files (sorted).
pub fn expand_inputs(inputs: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    for p in inputs {
        if p.is_dir() {
            let mut found: Vec<PathBuf> = std::fs::read_dir(p)
                .with_context(|| format!("{}: cannot list the folder", p.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| f.is_file() && f.extension().is_some_and(|e| e == "npy"))
                .collect();
            if found.is_empty() {
                bail!("{}: folder has no .npy files", p.display());
            }
            found.sort();
            files.extend(found);
        } else {
            files.push(p.clone());
        }
    }
    Ok(files)
}

/// One motion's JSON line (fields in this order).
#[derive(Serialize)]
struct Row<'a> {
    file: &'a str,
    frames: usize,
    #[serde(flatten)]
    metrics: PhysicalMetrics,
}

/// The final JSON line.
#[derive(Serialize)]
struct MeanRow {
    mean: PhysicalMetrics,
    motions: usize,
}

fn metrics_of(path: &Path, norm: Option<&FeatureStats>) -> Result<(usize, PhysicalMetrics)> {
    let motion = read_motion(path)?;
    let skel = motion.skeleton;
    let frames = motion.frames();
    let joints = motion.into_joints(norm)?;
    Ok((frames, physical_metrics(joints.view(), skel)))
}

/// Runs the subcommand.
pub fn run(args: Args) -> Result<()> {
    let norm = match (&args.mean, &args.std) {
        (Some(m), Some(s)) => Some(FeatureStats::load(m, s)?),
        _ => None,
    };
    let files = expand_inputs(&args.inputs)?;
    let (mut ok, mut failed) = (Vec::new(), 0usize);
    let width = files
        .iter()
        .map(|f| f.display().to_string().len())
        .max()
        .unwrap_or(0)
        .max(20);
    if args.format == Format::Table {
        println!(
            "{:<width$} {:>6} {:>12} {:>10} {:>14} {:>9}",
            "Motion", "Frames", "Skate ratio", "Float (m)", "Penetrate (m)", "Clip (m)"
        );
    }
    for f in &files {
        match metrics_of(f, norm.as_ref()) {
            Ok((frames, metrics)) => {
                let file = f.display().to_string();
                match args.format {
                    Format::Json => println!(
                        "{}",
                        serde_json::to_string(&Row {
                            file: &file,
                            frames,
                            metrics
                        })?
                    ),
                    Format::Table => println!("{}", row(&file, width, Some(frames), &metrics)),
                }
                ok.push(metrics);
            }
            Err(e) => {
                eprintln!("error: {e:#}");
                failed += 1;
            }
        }
    }
    let mean = PhysicalMetrics::mean(&ok);
    match args.format {
        Format::Json => println!(
            "{}",
            serde_json::to_string(&MeanRow {
                mean,
                motions: ok.len()
            })?
        ),
        Format::Table => println!(
            "{}",
            row(&format!("Mean ({} motions)", ok.len()), width, None, &mean)
        ),
    }
    if failed > 0 {
        bail!(
            "{failed} of {} motion file(s) could not be read (see above)",
            files.len()
        );
    }
    Ok(())
}

fn row(name: &str, width: usize, frames: Option<usize>, m: &PhysicalMetrics) -> String {
    let frames = frames.map_or(String::new(), |f| f.to_string());
    format!(
        "{name:<width$} {frames:>6} {:>12.4} {:>10.4} {:>14.4} {:>9.4}",
        m.skate_ratio, m.float_m, m.penetrate_m, m.clip_m
    )
}
