//! `reindiffuse retarget JOINTS.npy -o TRAJ.json`: joint positions to the humanoid's trajectory.
use anyhow::{Context, Result};
use clap::Args as ClapArgs;
use std::path::{Path, PathBuf};

use crate::robot::{retarget, Humanoid};

/// Arguments of `reindiffuse retarget`.
#[derive(ClapArgs, Debug)]
pub struct Args {
    /// Joint positions, float32/float64 npy of shape [T, 22, 3] (HumanML3D: metres, y up).
    pub joints: PathBuf,
    /// Output trajectory (JSON).
    #[arg(short, long)]
    pub output: PathBuf,
    /// URDF to retarget to (default: the built-in humanoid, identical to urdf/humanoid.urdf).
    #[arg(long)]
    pub urdf: Option<PathBuf>,
    /// Frames per second of the motion.
    #[arg(long, default_value_t = 20.0)]
    pub fps: f64,
}

/// Reads a `[T, J, 3]` joints npy (f32 or f64) through `motion::io`.
pub(crate) fn read_joints(path: &Path) -> Result<ndarray::Array3<f32>> {
    let a = crate::motion::io::read_npy(path)?;
    let shape = a.shape().to_vec();
    a.into_dimensionality::<ndarray::Ix3>().with_context(|| {
        format!(
            "{}: expected joints of shape [T, 22, 3], got {shape:?}",
            path.display()
        )
    })
}

/// Loads the humanoid from `--urdf` or the built-in one.
pub(crate) fn humanoid(urdf: &Option<PathBuf>) -> Result<Humanoid> {
    match urdf {
        Some(p) => Humanoid::load(p),
        None => Ok(Humanoid::t2m()),
    }
}

/// Runs the subcommand.
pub fn run(args: Args) -> Result<()> {
    let joints = read_joints(&args.joints)?;
    let h = humanoid(&args.urdf)?;
    let traj = retarget(&h, joints.view(), args.fps)
        .with_context(|| format!("retargeting {}", args.joints.display()))?;
    crate::motion::io::write_atomic(&args.output, serde_json::to_string(&traj)?.as_bytes())?;
    let e = &traj.fk_error;
    println!(
        "{} frames, {} joints -> {}: FK error mean {:.4} m, max {:.4} m (frame {}, {}), clamped {:.2}%",
        traj.frames.len(),
        traj.joint_names.len(),
        args.output.display(),
        e.mean_m,
        e.max_m,
        e.max_at.0,
        e.max_at.1,
        100.0 * e.clamped_fraction
    );
    Ok(())
}
