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

/// Reads a `[T, J, 3]` joints npy (f32 or f64).
// TODO(merge): swap for `crate::motion::io::read_npy` once it lands in main.
pub(crate) fn read_joints(path: &Path) -> Result<ndarray::Array3<f32>> {
    use ndarray::{ArrayD, Ix3};
    let a: ArrayD<f32> = match ndarray_npy::read_npy::<_, ArrayD<f32>>(path) {
        Ok(a) => a,
        Err(e32) => match ndarray_npy::read_npy::<_, ArrayD<f64>>(path) {
            Ok(a) => a.mapv(|x| x as f32),
            Err(_) => return Err(e32).with_context(|| format!("reading {} (expected a float32/float64 .npy)", path.display())),
        },
    };
    let shape = a.shape().to_vec();
    a.into_dimensionality::<Ix3>()
        .with_context(|| format!("{}: expected joints of shape [T, 22, 3], got {shape:?}", path.display()))
}

/// Loads the humanoid from `--urdf` or the built-in one.
pub(crate) fn humanoid(urdf: &Option<PathBuf>) -> Result<Humanoid> {
    match urdf {
        Some(p) => Humanoid::load(p),
        None => Ok(Humanoid::t2m()),
    }
}

/// Writes `text` to `path` through a temporary file and a rename.
pub(crate) fn write_atomic(path: &Path, text: &str) -> Result<()> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, text).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("renaming {} to {}", tmp.display(), path.display()))
}

/// Runs the subcommand.
pub fn run(args: Args) -> Result<()> {
    let joints = read_joints(&args.joints)?;
    let h = humanoid(&args.urdf)?;
    let traj = retarget(&h, joints.view(), args.fps).with_context(|| format!("retargeting {}", args.joints.display()))?;
    write_atomic(&args.output, &serde_json::to_string(&traj)?)?;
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
