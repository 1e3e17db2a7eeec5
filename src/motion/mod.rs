//! Motion representation: the floor every other module builds on.
//!
//! - [`skeleton`]: the t2m (HumanML3D) and KIT-ML skeletons.
//! - [`features`]: the 263/251-d feature layout as named ranges.
//! - [`quaternion`]: quaternion algebra on tensors.
//! - [`recover`]: features -> joints (`recover_from_ric`), batched and differentiable.
//! - [`process`]: joints -> features (`process_file`).
//! - [`normalize`]: Mean/Std normalisation.
//! - [`padding`]: padding/masking to at most 196 frames.
//! - [`dataset`]: the HumanML3D / KIT-ML reader; [`batch`]: random padded training batches.
//! - [`io`]: `.npy` read/write.
pub mod batch;
pub mod dataset;
pub mod features;
pub mod io;
pub mod normalize;
pub mod padding;
pub mod process;
pub mod quaternion;
pub mod recover;
pub mod skeleton;
