//! Evaluation: the paper's metrics.
//! - [`physical`]: skate ratio, float, penetrate, clip (Table 1).
pub mod physical;
