//! Robots: URDF trees with forward kinematics ([`Robot`]), the project's t2m humanoid (its URDF
//! generated from the skeleton, retargeted analytically: [`Humanoid`], [`retarget()`]), and any
//! humanoid URDF through a joint map (the Unitree G1, TALOS: [`JointMap`], IK in [`ik`]), with
//! output rates, velocity limits ([`timing`]) and tracking-pipeline files ([`export`]);
//! [`Target`] is the one entry point for both kinds. [`dynamics`] checks on the URDF inertias
//! whether the robot can physically do a trajectory.
//!
//! ```no_run
//! use reindiffuse_core::robot::{Humanoid, retarget};
//! let h = Humanoid::load("urdf/humanoid.urdf")?;
//! # let joints = ndarray::Array3::<f32>::zeros((1, 22, 3));
//! let traj = retarget(&h, joints.view(), 20.0)?;
//! println!("FK error {:.4} m", traj.fk_error.mean_m);
//! let g1 = reindiffuse_core::robot::Target::load(None, Some("urdf/g1.yaml".as_ref()))?;
//! let traj = g1.retarget(joints.view(), 20.0, Some(50.0))?; // 50 Hz, within the URDF's limits
//! # anyhow::Ok(())
//! ```
pub mod assets;
pub mod balance;
pub mod design;
pub mod dynamics;
pub mod export;
pub mod humanoid;
pub mod ik;
pub mod joint_map;
pub mod mesh;
pub mod model;
pub mod retarget;
pub mod target;
pub mod timing;
pub mod urdf_gen;

pub use humanoid::Humanoid;
pub use joint_map::JointMap;
pub use model::{Inertial, JointKind, MeshFiles, Robot, Shape};
pub use retarget::{retarget, FkError, RootPose, TrajFrame, Trajectory};
pub use target::Target;
pub use timing::LimitReport;
pub use urdf_gen::generate_urdf;

/// Path of the committed URDF, relative to the crate root.
pub const URDF_PATH: &str = "urdf/humanoid.urdf";
