//! Motion representation: the floor every other module builds on. The CPU part lives in
//! `reindiffuse_core::motion` and is re-exported here under the same paths.
//!
//! - [`skeleton`]: the t2m (HumanML3D) and KIT-ML skeletons.
//! - [`features`]: the 263/251-d feature layout as named ranges.
//! - [`quaternion`]: quaternion algebra on tensors.
//! - [`recover`]: features -> joints (`recover_from_ric`), batched and differentiable.
//! - [`process`]: joints -> features (`process_file`).
//! - [`normalize`]: Mean/Std normalisation on tensors; [`stats`]: the same statistics on the CPU.
//! - [`padding`]: padding/masking to at most 196 frames.
//! - [`dataset`]: the HumanML3D / KIT-ML reader; [`batch`]: random padded training batches.
//! - [`io`]: `.npy` read/write; [`side`]: which side of the body.
pub use reindiffuse_core::motion::{features, io, side, skeleton, stats};

pub mod batch;
pub mod dataset;
pub mod normalize;
pub mod padding;
pub mod process;
pub mod quaternion;
pub mod recover;
