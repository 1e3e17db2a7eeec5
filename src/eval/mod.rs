//! Evaluation: the paper's metrics (the joint-based ones, [`physical`] and [`kinematic`], live
//! in `reindiffuse_core::eval` and are re-exported here).
//! - [`physical`]: skate ratio, float, penetrate, clip (Table 1).
//! - [`kinematic`]: coarse motion classes (walk, jump, wave, ...) from kinematic features.
//! - [`coverage`]: whether a prompt is near the training captions and its family is shown.
//! - [`stats`]: FID, R-precision, matching score, diversity, multimodality, confidence intervals.
pub use reindiffuse_core::eval::{kinematic, physical};

pub mod coverage;
pub mod data;
pub mod evaluator;
pub mod protocol;
pub mod stats;
pub mod train;
