//! Motion representation on the CPU: the floor every other module builds on.
//!
//! - [`skeleton`]: the t2m (HumanML3D) and KIT-ML skeletons.
//! - [`features`]: the 263/251-d feature layout as named ranges.
//! - [`recover`]: features -> joints (`recover_from_ric`) for one motion.
//! - [`stats`]: a dataset's Mean/Std, to read normalised feature files.
//! - [`io`]: `.npy` read/write, motion files, atomic file and folder writes.
//! - [`side`]: which side of the body ([`side::Side`], the `[left, right]` indices).
pub mod features;
pub mod io;
pub mod recover;
pub mod side;
pub mod skeleton;
pub mod stats;
