//! Text -> robot trajectory with the library: the shipped model (`models/default`) samples a
//! motion for a sentence, and the motion is retargeted onto the Unitree G1 at 50 Hz.
//!
//! `cargo run --release --example text_to_trajectory -- "a person walks forward" out/walk`
//! writes `out/walk.npy` (joints `[T, 22, 3]`, the input of the `retarget_file` and `check_file`
//! examples) and `out/walk.g1.json` (the G1 trajectory). Needs `scripts/setup.sh` (libtorch and
//! MiniLM); about 1 s per motion on one CPU thread.
use anyhow::{Context, Result};
use reindiffuse::model::Checkpoint;
use reindiffuse::motion::io::{write_atomic, write_npy};
use reindiffuse::robot::Target;
use std::path::{Path, PathBuf};

/// Seconds of motion asked for (at most 9.8: MDM's 196 frames at 20 fps).
const DURATION_S: f64 = 4.0;
/// Rate of the robot trajectory, Hz (what tracking controllers usually take).
const OUTPUT_RATE_HZ: f64 = 50.0;

fn main() -> Result<()> {
    let mut args = std::env::args().skip(1);
    let text = args
        .next()
        .unwrap_or_else(|| "a person walks forward".into());
    let out = PathBuf::from(args.next().unwrap_or_else(|| "out/walk".into()));
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));

    // The model: one CPU thread (the small model's many tiny ops gain nothing from more).
    reindiffuse::device::set_cpu_threads(1);
    let ck = Checkpoint::load(root.join("models/default"), tch::Device::Cpu)?;
    let frames = (DURATION_S * ck.skeleton.fps as f64).round() as usize;

    // Text -> joint positions (metres, y up): 50 denoising steps, the model's own guidance.
    let (seed, steps) = (1, 50);
    let joints = ck
        .sample_joints(&[text.as_str()], &[frames], seed, steps, ck.guidance(None))?
        .remove(0);

    // Joints -> G1 trajectory: joint-map IK, resampled, position and velocity limits held.
    let g1 = Target::load(None, Some(&root.join("urdf/g1.yaml")))?;
    let traj = g1.retarget(joints.view(), ck.skeleton.fps as f64, Some(OUTPUT_RATE_HZ))?;

    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let joints_path = out.with_extension("npy");
    write_npy(&joints_path, &joints.clone().into_dyn())?;
    let traj_path = out.with_extension("g1.json");
    write_atomic(&traj_path, serde_json::to_string(&traj)?.as_bytes())?;
    println!(
        "{text:?}: {frames} frames -> {} ({} G1 frames at {} Hz, {} joints, IK error mean {:.3} m) \
         and {}",
        traj_path.display(),
        traj.frames.len(),
        traj.fps,
        traj.joint_names.len(),
        traj.fk_error.mean_m,
        joints_path.display()
    );
    Ok(())
}
