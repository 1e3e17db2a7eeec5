//! ReinDiffuse fine-tuning (paper, Sec. 4): the reparameterised Gaussian policy, frame-wise
//! physical rewards, and the PPO objective with importance sampling between a frozen
//! pretrained policy and the RL policy.
pub mod config;
pub mod policy;
pub mod ppo;
pub mod rewards;
