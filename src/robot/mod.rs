//! The humanoid robot: its URDF (generated from the t2m skeleton), forward kinematics, and the
//! retargeting of HumanML3D joint positions to its joint angles.
//!
//! ```no_run
//! use reindiffuse::robot::{Humanoid, retarget};
//! let h = Humanoid::load("urdf/humanoid.urdf")?;
//! # let joints = ndarray::Array3::<f32>::zeros((1, 22, 3));
//! let traj = retarget(&h, joints.view(), 20.0)?;
//! println!("FK error {:.4} m", traj.fk_error.mean_m);
//! # anyhow::Ok(())
//! ```
pub mod assets;
pub mod design;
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
pub use model::{JointKind, MeshFiles, Robot, Shape};
pub use retarget::{retarget, FkError, RootPose, TrajFrame, Trajectory};
pub use target::Target;
pub use timing::LimitReport;
pub use urdf_gen::generate_urdf;

/// Path of the committed URDF, relative to the crate root.
pub const URDF_PATH: &str = "urdf/humanoid.urdf";
