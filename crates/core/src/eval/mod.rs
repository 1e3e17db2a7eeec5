//! The joint-based measures of a motion.
//! - [`physical`]: skate ratio, float, penetrate, clip (the paper's Table 1).
//! - [`kinematic`]: coarse motion classes (walk, jump, wave, ...) from kinematic features.
pub mod kinematic;
pub mod physical;
