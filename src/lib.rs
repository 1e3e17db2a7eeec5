//! ReinDiffuse: physically plausible text-to-motion for robots.
//!
//! The robot side (motion on the CPU, joint metrics, [`robot`], [`physics`], [`render`]) is the
//! `reindiffuse-core` crate, re-exported here under the same paths; this crate adds the model and
//! everything on it. Layers (dependencies point downwards only; docs/architecture.md draws every
//! edge and `tools/check_layers.py` checks them):
//! - [`motion`]: the floor (the core's, plus tensors: features <-> joints, normalisation, the
//!   dataset reader). [`device`] (CPU/CUDA choice) and [`diffusion`] (schedules, samplers) stand
//!   beside it, on nothing; [`text`] (MiniLM, CLIP) and [`optim`] (the one optimiser, AdamW, and
//!   gradient clipping) too.
//! - [`eval`] on `motion` + `text` (the evaluator's word vectors) + `optim`; [`synth`] on `motion` +
//!   `eval` (the corpus's quality bar).
//! - [`model`] on `motion` + `diffusion` + `text` + `optim` + `render` (training charts); [`rl`]
//!   on `model` + `diffusion` + `text` + `eval` + `motion` + `optim` + `render`.
//! - [`pipeline`] (text goal -> candidates -> retarget -> check -> gate -> choice, no ROS) on
//!   `model`, `robot`, `physics`, `eval`, `synth`, `text`, `motion`, `device`.
//! - [`ros`] (the node, on `pipeline` and below) and the binaries (`reindiffuse`, `finetune`,
//!   `motion_node`, via [`cli`]) on top.
pub mod device;
pub mod motion;

pub mod diffusion;
pub mod eval;
pub mod model;
pub mod optim;
pub mod rl;
pub mod synth;
pub mod text;

pub use reindiffuse_core::{physics, render, robot};

pub mod pipeline;

pub mod cli;
pub mod ros;
