//! `reindiffuse check JOINTS.npy [--json] [--frames]`: the rapier/parry ground-scene check of a
//! motion, cross-validated against the joint-based metrics.
use anyhow::{Context, Result};
use clap::Args as ClapArgs;
use std::path::PathBuf;

use crate::motion::io::read_motion_joints;
use crate::physics::{ContactReport, GroundParams, GroundScene};
use crate::robot::Target;

/// Arguments of `reindiffuse check`.
#[derive(ClapArgs, Debug)]
pub struct Args {
    /// Joint positions, npy [T, 22, 3] or `generate`'s batch [N, T, 22, 3] (HumanML3D: metres,
    /// y up).
    pub joints: PathBuf,
    /// Which sample of a [N, T, 22, 3] batch to check (0-based).
    #[arg(long, default_value_t = 0)]
    pub index: usize,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
    /// Include per-frame results.
    #[arg(long)]
    pub frames: bool,
    /// URDF (default: the built-in humanoid).
    #[arg(long, conflicts_with = "robot")]
    pub urdf: Option<PathBuf>,
    /// Joint map of a robot (e.g. urdf/g1.yaml): retarget onto it and check its own collision
    /// geometry (STL hulls).
    #[arg(long)]
    pub robot: Option<PathBuf>,
    /// Ground height, metres.
    #[arg(long, default_value_t = 0.0)]
    pub ground_height: f32,
    /// Ground friction coefficient.
    #[arg(long, default_value_t = 0.8)]
    pub friction: f32,
    /// Frames per second.
    #[arg(long, default_value_t = 20.0)]
    pub fps: f64,
}

/// Runs the subcommand.
pub fn run(args: Args) -> Result<()> {
    let joints = read_motion_joints(&args.joints, args.index)?;
    let mut scene = GroundScene::new(GroundParams {
        height_m: args.ground_height,
        friction: args.friction,
    });
    let mut r: ContactReport = match Target::load(args.urdf.as_deref(), args.robot.as_deref())? {
        Target::Humanoid(h) => scene.check_joints(&h, joints.view(), args.fps),
        Target::Mapped(m) => m
            .retarget(joints.view(), args.fps)
            .and_then(|traj| scene.check_mapped(&m, &traj)),
    }
    .with_context(|| format!("checking {}", args.joints.display()))?;
    if !args.frames {
        r.per_frame.clear();
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
        return Ok(());
    }
    println!("{}: {} frames", args.joints.display(), r.frames);
    println!(
        "ground_penetration_max_m     {:.4}",
        r.ground_penetration_max_m
    );
    println!(
        "ground_penetration_frames    {}",
        r.ground_penetration_frames
    );
    println!("float_frames                 {}", r.float_frames);
    println!(
        "foot_foot_penetration_max_m  {:.4}",
        r.foot_foot_penetration_max_m
    );
    println!(
        "self_intersection_frames     {}",
        r.self_intersection_frames
    );
    let a = &r.agreement;
    println!(
        "agreement                    {:.3} (contact {:.3}, penetration {:.3}, float {:.3}, clipping {:.3}, depth correlation {})",
        a.overall, a.contact, a.penetration, a.float, a.clipping,
        a.depth_correlation.map(|c| format!("{c:.3}")).unwrap_or_else(|| "n/a".into())
    );
    println!("disagreeing frames           {}", a.disagreements.len());
    for f in &r.per_frame {
        println!(
            "frame {:4}: feet pen {:.4}/{:.4} clr {:.4}/{:.4} contact {}/{} lowest {:.4} (joints {:.4}) foot-foot {:.4} self {}",
            f.frame, f.feet[0].penetration_m, f.feet[1].penetration_m, f.feet[0].clearance_m, f.feet[1].clearance_m,
            f.feet[0].contact as u8, f.feet[1].contact as u8, f.lowest_m, f.joints.lowest_m, f.foot_foot_penetration_m,
            f.self_intersections.iter().map(|s| format!("{}~{}:{:.3}", s.a, s.b, s.depth_m)).collect::<Vec<_>>().join(",")
        );
    }
    Ok(())
}
