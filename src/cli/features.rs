//! `reindiffuse features JOINTS.npy -o FEATS.npy`: joint positions -> HumanML3D features
//! (`process_file`). The output has one frame fewer than the input.
use crate::motion::io::{read_motion, write_npy, MotionData};
use crate::motion::process::joints_to_features;
use anyhow::{bail, Context, Result};
use std::path::PathBuf;

/// Arguments of `reindiffuse features`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Joints [T, 22, 3] (t2m) or [T, 21, 3] (KIT), metres, y up, T >= 2.
    pub input: PathBuf,
    /// Output features [T-1, 263] / [T-1, 251], un-normalised.
    #[arg(short, long)]
    pub output: PathBuf,
}

/// Runs the subcommand.
pub fn run(args: Args) -> Result<()> {
    let motion = read_motion(&args.input)?;
    let MotionData::Joints(joints) = &motion.data else {
        bail!(
            "{}: holds features, expected joints [T, 22, 3] or [T, 21, 3]",
            args.input.display()
        );
    };
    let feats = joints_to_features(joints, motion.skeleton)
        .with_context(|| args.input.display().to_string())?;
    write_npy(&args.output, &feats.into_dyn())
}
