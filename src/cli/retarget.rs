//! `reindiffuse retarget JOINTS.npy [--robot MAP.yaml] -o TRAJ.json [--rate HZ] [--csv OUT.csv]
//! [--npz OUT.npz]`: joint positions to a robot's trajectory (the t2m humanoid by default).
use anyhow::{Context, Result};
use clap::Args as ClapArgs;
use std::path::{Path, PathBuf};

use crate::robot::export::{write_csv, write_npz};
use crate::robot::Target;

/// Arguments of `reindiffuse retarget`.
#[derive(ClapArgs, Debug)]
pub struct Args {
    /// Joint positions, float32/float64 npy of shape [T, 22, 3] (HumanML3D: metres, y up).
    pub joints: PathBuf,
    /// Output trajectory (JSON).
    #[arg(short, long)]
    pub output: PathBuf,
    /// URDF to retarget to (default: the built-in humanoid, identical to urdf/humanoid.urdf).
    #[arg(long, conflicts_with = "robot")]
    pub urdf: Option<PathBuf>,
    /// Joint map of a robot (e.g. urdf/g1.yaml): retarget onto its URDF by IK.
    #[arg(long)]
    pub robot: Option<PathBuf>,
    /// Frames per second of the motion.
    #[arg(long, default_value_t = 20.0)]
    pub fps: f64,
    /// Output rate, Hz (default: the motion's fps), e.g. 50 for tracking policies.
    #[arg(long)]
    pub rate: Option<f64>,
    /// Also write the trajectory as CSV (BeyondMimic layout).
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Also write the trajectory as NPZ (GMR keys: fps, root_pos, root_rot xyzw, dof_pos,
    /// joint_names).
    #[arg(long)]
    pub npz: Option<PathBuf>,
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

/// Runs the subcommand.
pub fn run(args: Args) -> Result<()> {
    let joints = read_joints(&args.joints)?;
    let target = Target::load(args.urdf.as_deref(), args.robot.as_deref())?;
    let traj = target
        .retarget(joints.view(), args.fps, args.rate)
        .with_context(|| format!("retargeting {}", args.joints.display()))?;
    crate::motion::io::write_atomic(&args.output, serde_json::to_string(&traj)?.as_bytes())?;
    if let Some(p) = &args.csv {
        write_csv(&traj, p)?;
    }
    if let Some(p) = &args.npz {
        write_npz(&traj, p)?;
    }
    let e = &traj.fk_error;
    let l = traj
        .limits
        .as_ref()
        .expect("Target::retarget measures the limits");
    println!(
        "{} frames at {} Hz, {} joints of {} -> {}: error mean {:.4} m, max {:.4} m (frame {}, {}), \
         at a limit {:.2}%, outside limits {}, max velocity {:.0}% of its limit ({}), held back {}",
        traj.frames.len(),
        traj.fps,
        traj.joint_names.len(),
        target.robot().name,
        args.output.display(),
        e.mean_m,
        e.max_m,
        e.max_at.0,
        e.max_at.1,
        100.0 * e.clamped_fraction,
        l.position_violations,
        100.0 * l.max_velocity_ratio,
        l.worst_joint,
        l.velocity_limited
    );
    Ok(())
}
