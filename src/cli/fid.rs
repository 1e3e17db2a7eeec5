//! `reindiffuse fid A.npy B.npy`: the Frechet distance between two `[N, D]` embedding sets.
use crate::{eval::stats, motion::io::read_matrix};
use std::path::PathBuf;

/// Arguments of `reindiffuse fid`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// First embedding set, `[N1, D]` .npy (f32 or f64).
    pub a: PathBuf,
    /// Second embedding set, `[N2, D]` .npy.
    pub b: PathBuf,
}

/// Prints the FID between the two sets.
pub fn run(args: Args) -> anyhow::Result<()> {
    let a = read_matrix(&args.a)?;
    let b = read_matrix(&args.b)?;
    anyhow::ensure!(
        a.ncols() == b.ncols(),
        "{} has {} columns but {} has {}",
        args.a.display(),
        a.ncols(),
        args.b.display(),
        b.ncols()
    );
    println!("{}", stats::fid(a.view(), b.view())?);
    Ok(())
}
