//! Motion representation: the floor every other module builds on.
//!
//! - [`skeleton`]: the t2m (HumanML3D) and KIT-ML skeletons.
//! - [`features`]: the 263/251-d feature layout as named ranges.
//! - [`quaternion`]: quaternion algebra on tensors.
//! - [`recover`]: features -> joints (`recover_from_ric`), batched and differentiable.
//! - [`normalize`]: Mean/Std normalisation.
//! - [`io`]: `.npy` read/write.
pub mod features;
pub mod io;
pub mod normalize;
pub mod quaternion;
pub mod recover;
pub mod skeleton;
