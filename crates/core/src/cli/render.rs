//! `reindiffuse render`: a stick-figure GIF or PNG of a joints file.
use crate::motion::io::read_npy;
use crate::render::{render_gif, render_png, RenderOptions};
use anyhow::{bail, ensure, Context, Result};
use ndarray::{Axis, Ix3};
use std::path::PathBuf;

/// Render joint positions ([T, J, 3] or [N, T, J, 3] .npy) as a stick figure.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Joints file (.npy, metres, y up).
    pub joints: PathBuf,
    /// Output image: .gif (animation) or .png (strip of frames).
    #[arg(short, long)]
    pub out: PathBuf,
    /// Which motion of an [N, T, J, 3] file.
    #[arg(long)]
    pub index: Option<usize>,
    /// Image size in pixels (square).
    #[arg(long, default_value_t = 240)]
    pub size: u32,
    /// Render every n-th frame (GIF).
    #[arg(long, default_value_t = 2)]
    pub step: usize,
    /// PNG: a single frame instead of a strip.
    #[arg(long)]
    pub frame: Option<usize>,
    /// Camera azimuth in degrees relative to the figure's initial facing.
    #[arg(long, default_value_t = 35.0)]
    pub azimuth: f32,
}

/// Runs `render`.
pub fn run(args: Args) -> Result<()> {
    let arr = read_npy(&args.joints)?;
    let arr = match (arr.ndim(), args.index) {
        (3, None) => arr,
        (3, Some(_)) => bail!(
            "{}: --index needs an [N, T, J, 3] file",
            args.joints.display()
        ),
        (4, Some(i)) => {
            let n = arr.shape()[0];
            ensure!(
                i < n,
                "{}: --index {i} out of range ({n} motions)",
                args.joints.display()
            );
            arr.index_axis(Axis(0), i).to_owned()
        }
        (4, None) => bail!(
            "{}: has {} motions, pick one with --index",
            args.joints.display(),
            arr.shape()[0]
        ),
        (d, _) => bail!(
            "{}: expected [T, J, 3] or [N, T, J, 3], got {d} dimensions",
            args.joints.display()
        ),
    };
    let j = arr
        .into_dimensionality::<Ix3>()
        .with_context(|| format!("{}: not a [T, J, 3] array", args.joints.display()))?;
    ensure!(
        args.size >= 32 && args.size <= 2048,
        "--size must be within 32..2048"
    );
    let opts = RenderOptions {
        width: args.size,
        height: args.size,
        frame_step: args.step.max(1),
        azimuth_deg: args.azimuth,
        ..RenderOptions::default()
    };
    let ext = args
        .out
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase());
    match ext.as_deref() {
        Some("gif") => render_gif(j.view(), &args.out, &opts),
        Some("png") => render_png(j.view(), &args.out, &opts, args.frame),
        _ => bail!("{}: output must end in .gif or .png", args.out.display()),
    }
    .with_context(|| format!("rendering {}", args.joints.display()))
}
