//! Text-to-motion evaluation: the T2M evaluator (Guo et al. 2022), FID, R-precision, diversity,
//! multimodality, and the paper's Table 1 (`reindiffuse evaluate`).
pub mod npyio;
pub mod stats;
pub mod evaluator;
