//! ReinDiffuse: physically plausible text-to-motion for robots.
//!
//! Layers (dependencies point downwards only):
//! - [`motion`]: the floor. Skeletons (HumanML3D t2m, KIT-ML), the 263/251-d feature layout,
//!   features <-> joints, normalisation, npy io, the dataset reader.
//! - [`model`], [`diffusion`], [`text`], [`synth`], [`render`], [`eval`], [`physics`], [`robot`],
//!   [`rl`]: build on `motion` (and `rl`/`eval` on `model` + `diffusion` + `text`).
//! - [`ros`] and the binaries (`reindiffuse`, `finetune`, `motion_node`, via [`cli`]) on top.
pub mod device;
pub mod motion;

pub mod diffusion;
pub mod eval;
pub mod model;
pub mod physics;
pub mod render;
pub mod rl;
pub mod robot;
pub mod synth;
pub mod text;

pub mod cli;
pub mod ros;
