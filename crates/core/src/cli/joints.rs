//! `reindiffuse joints FEATURES.npy -o JOINTS.npy [--mean M --std S]`: features -> joint
//! positions (`recover_from_ric`).
use crate::motion::io::{read_motion, write_npy, MotionData};
use crate::motion::stats::FeatureStats;
use anyhow::{bail, Result};
use std::path::PathBuf;

/// Arguments of `reindiffuse joints`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Features [T, 263] (t2m) or [T, 251] (KIT).
    pub input: PathBuf,
    /// Output joints [T, J, 3], metres, y up.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Mean.npy when the features are normalised (with --std).
    #[arg(long, requires = "std")]
    pub mean: Option<PathBuf>,
    /// Std.npy when the features are normalised (with --mean).
    #[arg(long, requires = "mean")]
    pub std: Option<PathBuf>,
}

/// Runs the subcommand.
pub fn run(args: Args) -> Result<()> {
    let norm = match (&args.mean, &args.std) {
        (Some(m), Some(s)) => Some(FeatureStats::load(m, s)?),
        _ => None,
    };
    let motion = read_motion(&args.input)?;
    if let MotionData::Joints(j) = &motion.data {
        bail!(
            "{}: holds joints {:?}, expected features [T, 263] or [T, 251]",
            args.input.display(),
            j.shape()
        );
    }
    let joints = motion.into_joints(norm.as_ref())?;
    write_npy(&args.output, &joints.into_dyn())
}
