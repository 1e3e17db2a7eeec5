//! ReinDiffuse's robot side, without libtorch or ROS: what a robotics user needs for motions they
//! already have (HumanML3D joints or features, `reindiffuse generate`'s output).
//!
//! Layers (dependencies point downwards only; every edge below is a real `crate::` use):
//! - [`motion`]: the floor. Skeletons (HumanML3D t2m, KIT-ML), the 263/251-d feature layout,
//!   features -> joints on the CPU, feature statistics, npy io and atomic writes.
//! - [`eval`] on `motion`: the paper's joint-based physical metrics and the kinematic classes.
//! - [`robot`] on `motion` + `eval`: URDF, FK, retargeting, joint maps (G1, TALOS), exports
//!   (CSV, pickle, NPZ), the robot's dynamics and the balance filter.
//! - [`physics`] on `motion` + `robot` + `eval`: the rapier ground scene, cross-checked against
//!   the joint signals.
//! - [`render`] on `motion` + `robot` + `eval` (the contact thresholds): stick figures and charts.
//! - [`cli`] on all of them: the `reindiffuse-core` binary's subcommands (`retarget`, `check`,
//!   `metrics`, `joints`, `render`, `robot-data`), which `reindiffuse` offers too.
//!
//! The `reindiffuse` crate (the model, fine-tuning, evaluation, the ROS 2 node) re-exports these
//! modules under the same paths.
pub mod motion;

pub mod eval;
pub mod physics;
pub mod render;
pub mod robot;

pub mod cli;

// The unit tests find the reference data as the integration tests do.
#[cfg(test)]
#[path = "../tests/common/shared.rs"]
pub(crate) mod testing;
