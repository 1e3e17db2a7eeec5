//! `reindiffuse chart TABLE.json -o TABLE.png`: the figure of a metric table (paper Table 1's
//! columns, one bar panel each, 95 % intervals as whiskers) from `reindiffuse evaluate`'s JSON or
//! `tools/pool_seeds.py`'s pooled one; `evaluate` draws its own as STEM.png.
use crate::eval::{protocol, stats::MeanCi};
use crate::render::plot::{bars_png, Bar, Panel};
use anyhow::{ensure, Context};
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Arguments of `reindiffuse chart`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// A table as JSON: `evaluate`'s STEM.json or `tools/pool_seeds.py`'s OUT.json (its `rows`,
    /// each with `name`, `reps` and `fid`, `r_precision` (top 1-3), `skate_ratio`, `float_m`,
    /// `penetrate_m`, `clip_m` as `{mean, ci95}`).
    pub table: PathBuf,
    /// The PNG to write.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Title over the panels (default: the file's name, guidance and interval).
    #[arg(long)]
    pub title: Option<String>,
}

/// The columns of a table row the chart shows (an `evaluate` row has more; they are ignored).
#[derive(Debug, Clone, Deserialize)]
pub struct ChartRow {
    /// The row's label (the bar's series name).
    pub name: String,
    /// Values the mean and interval are over (repetitions, or seeds x repetitions).
    #[serde(default)]
    pub reps: usize,
    /// FID against the real test motions.
    pub fid: MeanCi,
    /// R-precision top-1, top-2, top-3.
    pub r_precision: [MeanCi; 3],
    /// Foot skate ratio.
    pub skate_ratio: MeanCi,
    /// Floating, metres (summed over frames).
    pub float_m: MeanCi,
    /// Ground penetration, metres (summed over frames).
    pub penetrate_m: MeanCi,
    /// Ground clipping, metres (summed over frames).
    pub clip_m: MeanCi,
}

impl From<&protocol::Row> for ChartRow {
    fn from(r: &protocol::Row) -> Self {
        Self {
            name: r.name.clone(),
            reps: r.reps,
            fid: r.fid,
            r_precision: r.r_precision,
            skate_ratio: r.skate_ratio,
            float_m: r.float_m,
            penetrate_m: r.penetrate_m,
            clip_m: r.clip_m,
        }
    }
}

#[derive(Deserialize)]
struct Table {
    rows: Vec<ChartRow>,
    #[serde(default)]
    guidance: Option<f64>,
}

/// A metric's column of a row.
type Column = fn(&ChartRow) -> MeanCi;

/// The panels' metrics, as the paper's Table 1 orders them (arrows: which way is better).
const METRICS: [(&str, Column); 6] = [
    ("FID ↓", |r| r.fid),
    ("R-precision, top 3 ↑", |r| r.r_precision[2]),
    ("Skate ratio ↓", |r| r.skate_ratio),
    ("Float, m per motion ↓", |r| r.float_m),
    ("Penetrate, m per motion ↓", |r| r.penetrate_m),
    ("Clip, m per motion ↓", |r| r.clip_m),
];

/// Draws `rows` as one bar panel per metric, a bar per row (the legend names each with its N).
pub fn table_png(rows: &[ChartRow], title: &str, path: &Path) -> anyhow::Result<()> {
    ensure!(!rows.is_empty(), "the table has no rows to draw");
    let series: Vec<String> = rows
        .iter()
        .map(|r| match r.reps {
            0 => r.name.clone(),
            n => format!("{} (N = {n})", r.name),
        })
        .collect();
    let panels: Vec<Panel> = METRICS
        .iter()
        .map(|(title, value)| Panel {
            title: title.to_string(),
            bars: rows
                .iter()
                .map(|r| {
                    let m = value(r);
                    Bar {
                        mean: m.mean,
                        ci95: m.ci95,
                    }
                })
                .collect(),
        })
        .collect();
    bars_png(title, &series, &panels, path)
}

/// The default title: what the table is and what the whiskers are.
pub fn default_title(name: &str, guidance: Option<f64>) -> String {
    match guidance {
        Some(g) => format!("{name}: guidance {g}, mean and 95 % interval"),
        None => format!("{name}: mean and 95 % interval"),
    }
}

/// Reads the table and writes its chart.
pub fn run(a: Args) -> anyhow::Result<()> {
    let text = std::fs::read_to_string(&a.table)
        .with_context(|| format!("reading {}", a.table.display()))?;
    let table: Table = serde_json::from_str(&text).with_context(|| {
        format!(
            "{}: not a table of `evaluate` or tools/pool_seeds.py (rows with name, fid, \
             r_precision, skate_ratio, float_m, penetrate_m, clip_m)",
            a.table.display()
        )
    })?;
    let name = a.table.file_stem().unwrap_or_default().to_string_lossy();
    let title = a
        .title
        .unwrap_or_else(|| default_title(&name, table.guidance));
    table_png(&table.rows, &title, &a.output)?;
    eprintln!("wrote {}", a.output.display());
    Ok(())
}
