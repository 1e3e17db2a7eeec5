//! `reindiffuse check JOINTS.npy [--json] [--frames]`: the rapier/parry ground-scene check of a
//! motion, cross-validated against the joint-based metrics; with `--robot MAP.yaml` also the
//! dynamic feasibility on the robot's inertias (`robot::dynamics`) at `--rate` Hz.
use anyhow::{Context, Result};
use clap::Args as ClapArgs;
use std::path::PathBuf;

use crate::motion::io::read_motion_joints;
use crate::physics::{ContactReport, GroundParams, GroundScene};
use crate::robot::dynamics::{DynamicsModel, DynamicsParams, DynamicsReport, DEFAULT_FRICTION_MU};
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
    /// Output rate of the robot trajectory the dynamics check differentiates (with --robot), Hz.
    #[arg(long, default_value_t = 50.0)]
    pub rate: f64,
    /// Sole-floor friction coefficient of the dynamics check's friction cones (with --robot).
    #[arg(long, default_value_t = DEFAULT_FRICTION_MU)]
    pub friction_mu: f64,
}

/// `--json` output: the ground-scene report's fields, plus `dynamics` with --robot.
#[derive(serde::Serialize)]
struct Output<'a> {
    #[serde(flatten)]
    contacts: &'a ContactReport,
    #[serde(skip_serializing_if = "Option::is_none")]
    dynamics: Option<&'a DynamicsReport>,
}

/// Runs the subcommand.
pub fn run(args: Args) -> Result<()> {
    let joints = read_motion_joints(&args.joints, args.index)?;
    let mut scene = GroundScene::new(GroundParams {
        height_m: args.ground_height,
        friction: args.friction,
    });
    let target = Target::load(args.urdf.as_deref(), args.robot.as_deref())?;
    let mut r: ContactReport = match &target {
        Target::Humanoid(h) => scene.check_joints(h, joints.view(), args.fps),
        Target::Mapped(m) => m
            .retarget(joints.view(), args.fps)
            .and_then(|traj| scene.check_mapped(m, &traj)),
    }
    .with_context(|| format!("checking {}", args.joints.display()))?;
    if !args.frames {
        r.per_frame.clear();
    }
    // The dynamics on the trajectory a robot would be sent: retargeted, resampled to the output
    // rate, within the velocity limits.
    let mut dynamics = match &target {
        Target::Mapped(m) => {
            let model = DynamicsModel::from_map(m)?;
            let traj = target
                .retarget(joints.view(), args.fps, Some(args.rate))
                .with_context(|| {
                    format!("retargeting {} at {} Hz", args.joints.display(), args.rate)
                })?;
            let params = DynamicsParams {
                friction_mu: args.friction_mu,
                ground_height_m: args.ground_height as f64,
                ..DynamicsParams::default()
            };
            Some(
                model
                    .check(&traj, &params)
                    .with_context(|| format!("dynamics of {}", args.joints.display()))?,
            )
        }
        Target::Humanoid(_) => None,
    };
    if let (Some(d), false) = (&mut dynamics, args.frames) {
        d.per_frame.clear();
    }
    if args.json {
        let out = Output {
            contacts: &r,
            dynamics: dynamics.as_ref(),
        };
        println!("{}", serde_json::to_string_pretty(&out)?);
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
    if let Some(d) = &dynamics {
        print_dynamics(d);
    }
    Ok(())
}

/// The dynamics summary (and frames, when kept) as text.
fn print_dynamics(d: &DynamicsReport) {
    let s = &d.summary;
    let t = &s.thresholds;
    println!(
        "dynamics                     {} frames at {} Hz, mass {:.2} kg, mu {}: {}",
        s.frames,
        s.rate_hz,
        s.mass_kg,
        s.friction_mu,
        if s.feasible {
            "feasible"
        } else {
            "NOT feasible"
        }
    );
    println!(
        "  contact / flight frames    {} / {}",
        s.contact_frames, s.flight_frames
    );
    println!(
        "  residual force / m g       contact mean {:.3} p95 {:.3} max {:.3}; flight mean {:.3} max {:.3}; {:.1}% of frames over {}",
        s.residual_contact.mean, s.residual_contact.p95, s.residual_contact.max,
        s.residual_flight.mean, s.residual_flight.max,
        100.0 * s.residual_over_fraction, t.max_residual_fraction
    );
    println!(
        "  residual moment / m g L    contact mean {:.3} p95 {:.3} max {:.3} (L = {:.3} m)",
        s.residual_moment_contact.mean,
        s.residual_moment_contact.p95,
        s.residual_moment_contact.max,
        s.leg_length_m
    );
    println!(
        "  ZMP outside support, m     mean {:.3} p95 {:.3} max {:.3}; {:.1}% of contact frames over {}",
        s.zmp_outside_m.mean, s.zmp_outside_m.p95, s.zmp_outside_m.max,
        100.0 * s.zmp_outside_fraction, t.max_zmp_outside_m
    );
    println!(
        "  torque / effort limit      max {:.2} ({}, frame {}); {:.1}% of frames over {}",
        s.max_effort_ratio,
        s.max_effort_joint,
        s.max_effort_frame,
        100.0 * s.effort_over_fraction,
        t.max_effort_ratio
    );
    for f in &d.per_frame {
        println!(
            "dyn frame {:4}: feet {}/{} residual {:.3} moment {:.3} zmp {} outside {} effort {:.2} {}",
            f.frame, f.feet_in_contact[0] as u8, f.feet_in_contact[1] as u8,
            f.residual_force_fraction, f.residual_moment_fraction,
            f.zmp_m.map(|z| format!("[{:.3}, {:.3}]", z[0], z[1])).unwrap_or_else(|| "-".into()),
            f.zmp_outside_m.map(|z| format!("{z:.3}")).unwrap_or_else(|| "-".into()),
            f.effort_ratio, f.effort_joint
        );
    }
}
