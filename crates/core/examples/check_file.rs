//! Check a motion file with the library: the rapier/parry ground-scene check of the motion on
//! the Unitree G1 (penetration, floating, self-intersection, agreement with the joint metrics)
//! and the G1's dynamic feasibility (zero-moment point, contact forces, joint torques) at 50 Hz.
//!
//! `cargo run --release -p reindiffuse-core --example check_file -- out/walk.npy` (the joints of the
//! `text_to_trajectory` example, or any HumanML3D joints file `[T, 22, 3]`). The same as
//! `reindiffuse check JOINTS --robot urdf/g1.yaml`.
use anyhow::{Context, Result};
use reindiffuse_core::motion::io::read_motion_joints;
use reindiffuse_core::physics::{GroundParams, GroundScene};
use reindiffuse_core::robot::dynamics::{DynamicsModel, DynamicsParams};
use reindiffuse_core::robot::Target;
use std::path::{Path, PathBuf};

/// Frames per second of HumanML3D motions.
const MOTION_FPS: f64 = 20.0;
/// Rate of the trajectory the dynamics check differentiates, Hz.
const OUTPUT_RATE_HZ: f64 = 50.0;

fn main() -> Result<()> {
    let input = PathBuf::from(
        std::env::args()
            .nth(1)
            .context("usage: check_file JOINTS.npy")?,
    );
    let joints = read_motion_joints(&input, 0)?;
    let map = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../urdf/g1.yaml");
    let g1 = Target::load(None, Some(&map))?;
    let Target::Mapped(m) = &g1 else {
        anyhow::bail!("{} did not load a joint-mapped robot", map.display())
    };

    // The ground scene: the G1's collision shapes, posed frame by frame, against a flat floor.
    let contacts = GroundScene::new(GroundParams::default())
        .check_mapped(m, &m.retarget(joints.view(), MOTION_FPS)?)
        .with_context(|| format!("ground check of {}", input.display()))?;
    println!(
        "{}: {} frames; deepest ground penetration {:.3} m on {} frames, floating on {}, \
         self-intersecting on {}; agreement with the joint metrics {:.2}",
        input.display(),
        contacts.frames,
        contacts.ground_penetration_max_m,
        contacts.ground_penetration_frames,
        contacts.float_frames,
        contacts.self_intersection_frames,
        contacts.agreement.overall
    );

    // The dynamics of what a robot would be sent: the trajectory at the output rate.
    let traj = g1.retarget(joints.view(), MOTION_FPS, Some(OUTPUT_RATE_HZ))?;
    let s = DynamicsModel::from_map(m)?
        .check(&traj, &DynamicsParams::default())?
        .summary;
    println!(
        "dynamics at {} Hz: {}; ZMP outside the support on {:.1} % of contact frames, residual \
         force over its bound on {:.1} % of frames, largest torque {:.2} of its limit ({})",
        s.rate_hz,
        if s.feasible {
            "feasible"
        } else {
            "not feasible"
        },
        100.0 * s.zmp_outside_fraction,
        100.0 * s.residual_over_fraction,
        s.max_effort_ratio,
        s.max_effort_joint
    );
    Ok(())
}
