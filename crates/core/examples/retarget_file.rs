//! Retarget a motion file onto the Unitree G1 with the library: joint positions `[T, 22, 3]`
//! (HumanML3D, metres, y up; or sample 0 of `reindiffuse generate`'s batch) to a 50 Hz trajectory,
//! written as JSON and as the LAFAN1 / BeyondMimic CSV.
//!
//! `cargo run --release -p reindiffuse-core --example retarget_file -- out/walk.npy out/walk.g1` (the joints of the
//! `text_to_trajectory` example, or any HumanML3D joints file) writes `out/walk.g1.json` and
//! `out/walk.g1.csv`. The same as `reindiffuse retarget JOINTS --robot urdf/g1.yaml --rate 50`.
use anyhow::{Context, Result};
use reindiffuse_core::motion::io::{read_motion_joints, write_atomic};
use reindiffuse_core::robot::export::write_csv;
use reindiffuse_core::robot::Target;
use std::path::{Path, PathBuf};

/// Frames per second of HumanML3D motions.
const MOTION_FPS: f64 = 20.0;
/// Rate of the robot trajectory, Hz.
const OUTPUT_RATE_HZ: f64 = 50.0;

fn main() -> Result<()> {
    let mut args = std::env::args().skip(1);
    let input = PathBuf::from(
        args.next()
            .context("usage: retarget_file JOINTS.npy [OUT]")?,
    );
    let out = PathBuf::from(args.next().unwrap_or_else(|| "out/retargeted.g1".into()));

    let joints = read_motion_joints(&input, 0)?;
    let map = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../urdf/g1.yaml");
    let g1 = Target::load(None, Some(&map))?;
    let traj = g1
        .retarget(joints.view(), MOTION_FPS, Some(OUTPUT_RATE_HZ))
        .with_context(|| format!("retargeting {}", input.display()))?;

    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let json = out.with_extension("g1.json");
    write_atomic(&json, serde_json::to_string(&traj)?.as_bytes())?;
    let csv = out.with_extension("g1.csv");
    write_csv(&traj, &csv, false)?;

    let limits = traj
        .limits
        .as_ref()
        .context("Target::retarget measures the limits")?;
    println!(
        "{}: {} frames -> {} G1 frames at {} Hz ({} and {}); IK error mean {:.3} m, max {:.3} m; \
         fastest joint at {:.0} % of its velocity limit",
        input.display(),
        joints.dim().0,
        traj.frames.len(),
        traj.fps,
        json.display(),
        csv.display(),
        traj.fk_error.mean_m,
        traj.fk_error.max_m,
        100.0 * limits.max_velocity_ratio
    );
    Ok(())
}
