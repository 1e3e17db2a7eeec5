//! Evaluation: the paper's metrics.
//! - [`physical`]: skate ratio, float, penetrate, clip (Table 1).
//! - [`kinematic`]: coarse motion classes (walk, jump, wave, ...) from kinematic features.
//! - [`stats`]: FID, R-precision, matching score, diversity, multimodality, confidence intervals.
pub mod data;
pub mod evaluator;
pub mod kinematic;
pub mod physical;
pub mod protocol;
pub mod stats;
pub mod train;
