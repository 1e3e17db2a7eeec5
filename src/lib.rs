//! ReinDiffuse: physically plausible text-to-motion for robots.
//!
//! Layers (dependencies point downwards only; every edge below is a real `crate::` use):
//! - [`motion`]: the floor. Skeletons (HumanML3D t2m, KIT-ML), the 263/251-d feature layout,
//!   features <-> joints, normalisation, npy io, the dataset reader. [`device`] (CPU/CUDA
//!   choice) and [`diffusion`] (schedules, q_sample / p_sample) stand beside it, on nothing.
//! - On `motion` only: [`text`] (MiniLM, CLIP), [`render`], [`robot`].
//! - [`eval`] on `motion` + `text` (the evaluator's word vectors); [`synth`] on `motion` +
//!   `eval` (the corpus's quality bar); [`physics`] on `motion` + `robot` + `eval` (the joint
//!   signals it cross-validates).
//! - [`model`] on `motion` + `diffusion` + `text` + `render` (training charts); [`rl`] on
//!   `model` + `diffusion` + `text` + `eval` + `motion` + `render`.
//! - [`ros`] (on `model`, `physics`, `robot`, `eval`, `motion`, `device`) and the binaries
//!   (`reindiffuse`, `finetune`, `motion_node`, via [`cli`]) on top.
pub mod device;
pub mod motion;

pub mod diffusion;
pub mod eval;
pub mod model;
pub mod rl;
pub mod synth;
pub mod text;

pub use reindiffuse_core::{physics, render, robot};

pub mod cli;
pub mod ros;
