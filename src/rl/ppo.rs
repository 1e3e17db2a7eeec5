//! The ReinDiffuse objective (paper, Sec. 4.4, Eq. 8): PPO's clipped surrogate over per-frame
//! probability ratios between the RL policy and the behaviour (pretrained) policy, plus
//! `lambda * L_simple`.
use tch::{Kind, Tensor};

/// Diagnostics of one PPO loss evaluation (all over valid frames).
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct PpoStats {
    /// Fraction of frames whose ratio left `[1 - gamma, 1 + gamma]`.
    pub clip_fraction: f64,
    /// `E[(r - 1) - log r]`, a non-negative estimate of KL(behaviour || RL).
    pub approx_kl: f64,
    /// Mean importance ratio `pi_RL / pi_behaviour` over valid frames.
    pub ratio_mean: f64,
    /// Smallest importance ratio.
    pub ratio_min: f64,
    /// Largest importance ratio.
    pub ratio_max: f64,
}

/// `L_PPO = -E[min(r_i R_i, clip(r_i, 1-gamma, 1+gamma) R_i)]` with `r_i = exp(logp_rl - logp_b)`.
///
/// Returned negated (a loss to minimise), averaged over valid frames. `logp_rl` carries the
/// gradient; `logp_behaviour` and `reward` are constants. All `[B, T]`; `mask` 1 on valid frames.
pub fn ppo_clip_loss(
    logp_rl: &Tensor,
    logp_behaviour: &Tensor,
    reward: &Tensor,
    mask: &Tensor,
    gamma: f64,
) -> (Tensor, PpoStats) {
    let mask = mask.to_kind(Kind::Float);
    let n = mask.sum(Kind::Float).clamp_min(1.0);
    let log_ratio = logp_rl - logp_behaviour.detach();
    let ratio = log_ratio.exp();
    let reward = reward.detach();
    let unclipped = &ratio * &reward;
    let clipped = ratio.clamp(1.0 - gamma, 1.0 + gamma) * &reward;
    let surrogate = unclipped.minimum(&clipped);
    let loss = -(surrogate * &mask).sum(Kind::Float) / &n;

    let stats = tch::no_grad(|| {
        let r = ratio.detach();
        let valid = mask.gt(0.5);
        let rv = r.masked_select(&valid);
        let outside = (&r - 1.0).abs().gt(gamma).to_kind(Kind::Float) * &mask;
        let lr = log_ratio.detach();
        let kl = ((&r - 1.0) - &lr) * &mask;
        let count = n.double_value(&[]);
        PpoStats {
            clip_fraction: outside.sum(Kind::Float).double_value(&[]) / count,
            approx_kl: kl.sum(Kind::Float).double_value(&[]) / count,
            ratio_mean: if rv.numel() > 0 {
                rv.mean(Kind::Float).double_value(&[])
            } else {
                1.0
            },
            ratio_min: if rv.numel() > 0 {
                rv.min().double_value(&[])
            } else {
                1.0
            },
            ratio_max: if rv.numel() > 0 {
                rv.max().double_value(&[])
            } else {
                1.0
            },
        }
    });
    (loss, stats)
}

/// Per-batch reward normalisation (an advantage `(R - mean) / std` over valid frames): optional,
/// off by default to stay with the paper, which uses raw rewards.
pub fn normalise_rewards(reward: &Tensor, mask: &Tensor) -> Tensor {
    let mask = mask.to_kind(Kind::Float);
    let n = mask.sum(Kind::Float).clamp_min(1.0);
    let mean = (reward * &mask).sum(Kind::Float) / &n;
    let var = ((reward - &mean).square() * &mask).sum(Kind::Float) / &n;
    (reward - mean) / (var.sqrt() + 1e-6) * mask
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t(v: &[f32]) -> Tensor {
        Tensor::from_slice(v).view([1, v.len() as i64])
    }

    #[test]
    fn clipped_surrogate_matches_a_hand_computation() {
        // Ratios 1.5 (clipped to 1.2), 0.5 (clipped to 0.8), 1.0, and a padded frame.
        let lp_b = t(&[0.0, 0.0, 0.0, 0.0]);
        let lp_rl = t(&[1.5f32.ln(), 0.5f32.ln(), 0.0, 3.0]).set_requires_grad(true);
        let reward = t(&[2.0, 1.0, 0.5, 9.0]);
        let mask = t(&[1.0, 1.0, 1.0, 0.0]);
        let (loss, stats) = ppo_clip_loss(&lp_rl, &lp_b, &reward, &mask, 0.2);
        // min(1.5*2, 1.2*2) = 2.4; min(0.5*1, 0.8*1) = 0.5; min(0.5, 0.5) = 0.5.
        let want = -(2.4 + 0.5 + 0.5) / 3.0;
        assert!((loss.double_value(&[]) - want).abs() < 1e-6, "{loss}");
        assert!((stats.clip_fraction - 2.0 / 3.0).abs() < 1e-9);
        assert!((stats.ratio_max - 1.5).abs() < 1e-6 && (stats.ratio_min - 0.5).abs() < 1e-6);
        // Gradient flows only through the unclipped branch that is the minimum: frame 1
        // (d/dlogp of r*R = r*R = 0.5) and frame 2 (0.5); frame 0 is clipped, frame 3 padded.
        loss.backward();
        let g = lp_rl.grad();
        let g: Vec<f32> = Vec::try_from(g.view([-1])).unwrap();
        let want = [0.0, -0.5 / 3.0, -0.5 / 3.0, 0.0];
        for (a, b) in g.iter().zip(want) {
            assert!((*a as f64 - b).abs() < 1e-6, "{g:?}");
        }
    }

    #[test]
    fn equal_policies_give_unit_ratio_and_zero_kl() {
        let lp = Tensor::randn([4, 10], (Kind::Float, tch::Device::Cpu));
        let mask = Tensor::ones([4, 10], (Kind::Float, tch::Device::Cpu));
        let reward = Tensor::rand([4, 10], (Kind::Float, tch::Device::Cpu));
        let (loss, s) = ppo_clip_loss(&lp, &lp, &reward, &mask, 0.2);
        assert!((s.ratio_mean - 1.0).abs() < 1e-6 && s.approx_kl.abs() < 1e-7);
        assert_eq!(s.clip_fraction, 0.0);
        let want = -reward.mean(Kind::Float).double_value(&[]);
        assert!((loss.double_value(&[]) - want).abs() < 1e-6);
    }

    #[test]
    fn normalised_rewards_are_standardised_on_valid_frames() {
        let r = t(&[1.0, 2.0, 3.0, 100.0]);
        let m = t(&[1.0, 1.0, 1.0, 0.0]);
        let a = normalise_rewards(&r, &m);
        let v: Vec<f32> = Vec::try_from(a.view([-1])).unwrap();
        assert!(
            v[0] < 0.0 && v[1].abs() < 1e-5 && v[2] > 0.0 && v[3] == 0.0,
            "{v:?}"
        );
        assert!((v[2] - 1.2247).abs() < 1e-3);
    }
}
