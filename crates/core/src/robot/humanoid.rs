//! The t2m humanoid: a [`Robot`] whose links include one per t2m skeleton joint (the project's
//! generated `urdf/humanoid.urdf`), so FK gives skeleton positions directly.

use anyhow::{bail, Context, Result};
use nalgebra::Isometry3;
use std::path::Path;

use super::model::{MeshFiles, Robot};
use crate::motion::skeleton::{Skeleton, T2M};

/// A humanoid robot: a URDF tree whose links include one per skeleton joint.
#[derive(Debug, Clone)]
pub struct Humanoid {
    /// The kinematic tree (its fields and FK are reachable through `Deref`).
    pub robot: Robot,
    /// Link index per skeleton joint (the link named after it).
    pub skeleton_links: Vec<usize>,
    /// The skeleton the humanoid follows.
    pub skeleton: &'static Skeleton,
}

impl std::ops::Deref for Humanoid {
    type Target = Robot;
    fn deref(&self) -> &Robot {
        &self.robot
    }
}

impl Humanoid {
    /// The project's humanoid (`urdf/humanoid.urdf`), generated in memory from the t2m skeleton.
    pub fn t2m() -> Self {
        Self::from_urdf_str(&super::urdf_gen::generate_urdf(&T2M))
            .expect("the generated URDF is valid (tested)")
    }

    /// Loads a URDF file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let robot = Robot::load(path, Default::default())?;
        Self::from_robot(robot).with_context(|| format!("loading URDF {}", path.display()))
    }

    /// Parses URDF text; the tree must have a link per t2m joint, rooted at `pelvis`.
    pub fn from_urdf_str(text: &str) -> Result<Self> {
        Self::from_robot(Robot::from_urdf_str(text, &MeshFiles::default())?)
    }

    fn from_robot(robot: Robot) -> Result<Self> {
        let skeleton = &T2M;
        let mut skeleton_links = Vec::new();
        for n in skeleton.joint_names {
            match robot.link_index(n) {
                Some(i) => skeleton_links.push(i),
                None => bail!("URDF has no link named after skeleton joint {n}"),
            }
        }
        if skeleton_links[0] != 0 {
            bail!(
                "the root link must be `pelvis`, found `{}`",
                robot.links[0].name
            );
        }
        Ok(Humanoid {
            robot,
            skeleton_links,
            skeleton,
        })
    }

    /// World positions of the skeleton's joints (the links named after them) from FK poses.
    pub fn skeleton_positions(&self, poses: &[Isometry3<f64>]) -> Vec<[f64; 3]> {
        self.skeleton_links
            .iter()
            .map(|&i| {
                let t = poses[i].translation.vector;
                [t.x, t.y, t.z]
            })
            .collect()
    }
}
