//! ReinDiffuse fine-tuning (paper, Sec. 4): the reparameterised Gaussian policy, frame-wise
//! physical rewards, and the PPO objective with importance sampling between a frozen
//! pretrained policy and the RL policy; and, side by side, the same rewards back-propagated
//! through the sampler's last step (`reward_grad`).
pub mod config;
pub mod policy;
pub mod ppo;
pub mod reward_grad;
pub mod rewards;
pub mod run;
pub mod trainer;
