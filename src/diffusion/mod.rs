//! Gaussian diffusion with x0 prediction (MDM `diffusion/gaussian_diffusion.py`, `respace.py`):
//! cosine schedule, FIXED_SMALL posterior variance, `q_sample`, `q_posterior`, ancestral
//! `p_sample_loop` and the deterministic DDIM / DPM-Solver++(2M) ([`Sampler`]), respacing (e.g.
//! 1000 trained steps sampled in 50), the masked L_simple loss.
mod gaussian;
mod noise;
mod sampler;
pub mod schedule;

pub use gaussian::{masked_l2, GaussianDiffusion};
pub use noise::NoiseRng;
pub use sampler::Sampler;
pub use schedule::{cosine_betas, space_timesteps};
