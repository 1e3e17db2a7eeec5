//! `reindiffuse retarget JOINTS.npy [--index K] [--robot MAP.yaml [--balance]] -o TRAJ.json
//! [--rate HZ] [--csv OUT.csv [--csv-header]] [--gmr OUT.pkl] [--npz OUT.npz]`: joint positions
//! (one motion, or sample K of `generate`'s batch) to a robot's trajectory (the t2m humanoid by
//! default), optionally through the balance filter (`robot::balance`), and the files tracking
//! pipelines load (`robot::export`).
use anyhow::{Context, Result};
use clap::Args as ClapArgs;
use std::path::PathBuf;

use crate::robot::balance::{BalanceFilter, BalanceParams, BalanceSummary};
use crate::robot::export::{
    csv_rate_note, csv_sidecar_path, gmr_rate_note, write_csv, write_gmr_pickle, write_npz,
};
use crate::robot::Target;

/// Arguments of `reindiffuse retarget`.
#[derive(ClapArgs, Debug)]
pub struct Args {
    /// Joint positions, float32/float64 npy of shape [T, 22, 3] or `generate`'s batch
    /// [N, T, 22, 3] (HumanML3D: metres, y up).
    pub joints: PathBuf,
    /// Which sample of a [N, T, 22, 3] batch to retarget (0-based).
    #[arg(long, default_value_t = 0)]
    pub index: usize,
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
    /// Also write the trajectory as a headerless CSV in the Unitree LAFAN1 / BeyondMimic layout
    /// (root x y z, root quaternion x y z w, joints in URDF order), with a JSON sidecar F.json
    /// giving its rate (BeyondMimic: csv_to_npz.py --input_fps RATE).
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Put a header row naming the columns in the CSV (BeyondMimic's np.loadtxt cannot read it).
    #[arg(long, requires = "csv")]
    pub csv_header: bool,
    /// Also write GMR's robot motion pickle (fps, root_pos, root_rot xyzw, dof_pos,
    /// local_body_pos, link_body_list), as GMR's load_robot_motion reads it.
    #[arg(long)]
    pub gmr: Option<PathBuf>,
    /// Run the balance filter (a joint-mapped robot only): smooth the output and shift the
    /// pelvis's horizontal path so the ZMP stays in the support polygon; prints the dynamics
    /// check before and after.
    #[arg(long, requires = "robot")]
    pub balance: bool,
    /// Re-targeting passes of the balance filter.
    #[arg(long, default_value_t = BalanceParams::default().passes, requires = "balance")]
    pub balance_passes: usize,
    /// Also write the project's NPZ (GMR-like keys fps, root_pos, root_rot xyzw, dof_pos,
    /// joint_names; not GMR's format: that is --gmr).
    #[arg(long)]
    pub npz: Option<PathBuf>,
}

/// Runs the subcommand.
pub fn run(args: Args) -> Result<()> {
    let joints = crate::motion::io::read_motion_joints(&args.joints, args.index)?;
    let target = Target::load(args.urdf.as_deref(), args.robot.as_deref())?;
    let traj = if args.balance {
        let filter = BalanceFilter::new(target.clone())?;
        let params = BalanceParams {
            passes: args.balance_passes,
            ..BalanceParams::default()
        };
        let (traj, r) = filter
            .retarget(
                joints.view(),
                args.fps,
                args.rate.unwrap_or(args.fps),
                &params,
            )
            .with_context(|| format!("balancing {}", args.joints.display()))?;
        let line = |what: &str, s: &BalanceSummary| {
            println!(
                "balance {what}: ZMP within 2 cm of the support on {:.1} % of {} contact frames \
                 (outside p95 {:.3} m), bodies max {:.3} m / mean {:.3} m from their targets, \
                 {} flight frames (residual {:.2} m g)",
                100.0 * s.zmp_balanced_fraction,
                s.contact_frames,
                s.zmp_outside_p95_m,
                s.tracking_max_m,
                s.tracking_mean_m,
                s.flight_frames,
                s.flight_residual_mean
            )
        };
        line("before", &r.before);
        line("smoothed", &r.smoothed);
        line("after", &r.after);
        println!(
            "balance: kept pass {} of {}, pelvis moved up to {:.3} m, a planted foot up to {:.3} m, \
             the body in flight up to {:.3} m vertically",
            r.pass, params.passes, r.max_pelvis_shift_m, r.max_foot_offset_m, r.max_flight_lift_m
        );
        traj
    } else {
        target
            .retarget(joints.view(), args.fps, args.rate)
            .with_context(|| format!("retargeting {}", args.joints.display()))?
    };
    crate::motion::io::write_atomic(&args.output, serde_json::to_string(&traj)?.as_bytes())?;
    // Each file named with what its consumer must be told: the rate.
    if let Some(p) = &args.csv {
        write_csv(&traj, p, args.csv_header)?;
        let (note, warning) = csv_rate_note(traj.fps);
        println!("wrote {} ({note})", p.display());
        println!(
            "wrote {} (the CSV's rate and columns)",
            csv_sidecar_path(p).display()
        );
        if let Some(w) = warning {
            eprintln!("warning: {w}");
        }
    }
    if let Some(p) = &args.gmr {
        write_gmr_pickle(&traj, p)?;
        println!("wrote {} ({})", p.display(), gmr_rate_note(traj.fps));
    }
    if let Some(p) = &args.npz {
        write_npz(&traj, p)?;
        println!(
            "wrote {} (the project's NPZ, fps {})",
            p.display(),
            traj.fps
        );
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
