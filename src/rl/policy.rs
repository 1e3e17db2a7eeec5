//! The reparameterised MDM policy (paper, Sec. 4.1): the MDM's x0 prediction is the mean of an
//! isotropic Gaussian with a fixed standard deviation over the normalised feature frame,
//! `a = mu(x0) + sigma * v`, `v ~ N(0, I)` (Eq. 3).
use tch::{Kind, Tensor};

/// Gaussian policy with fixed `sigma` around the MDM mean.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GaussianPolicy {
    /// Standard deviation in normalised feature units (paper default 0.15).
    pub sigma: f64,
}

impl GaussianPolicy {
    /// A policy with the given fixed standard deviation.
    pub fn new(sigma: f64) -> Self {
        assert!(
            sigma > 0.0 && sigma.is_finite(),
            "sigma must be positive, got {sigma}"
        );
        Self { sigma }
    }

    /// Samples actions `a = mean + sigma * v` (no gradient flows into the sample).
    pub fn sample(&self, mean: &Tensor) -> Tensor {
        let _guard = tch::no_grad_guard();
        mean + mean.randn_like() * self.sigma
    }

    /// Per-frame log-likelihood of `actions` under `N(mean, sigma^2 I)`: the sum over the feature
    /// dimensions of each frame, zero on padded frames.
    ///
    /// `actions`, `mean`: `[B, T, F]`; `mask`: `[B, T]` (1 valid, 0 padding). Returns `[B, T]`.
    pub fn frame_log_prob(&self, actions: &Tensor, mean: &Tensor, mask: &Tensor) -> Tensor {
        let f = actions.size()[2] as f64;
        let z = (actions - mean) / self.sigma;
        let norm = f * (self.sigma.ln() + 0.5 * (2.0 * std::f64::consts::PI).ln());
        let lp = z.square().sum_dim_intlist(-1, false, Kind::Float) * -0.5 - norm;
        lp * mask.to_kind(Kind::Float)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_prob_matches_the_gaussian_density() {
        let p = GaussianPolicy::new(0.15);
        let mean = Tensor::from_slice(&[0.1f32, -0.2, 0.3, 0.0, 0.5, 1.0]).view([1, 2, 3]);
        let a = Tensor::from_slice(&[0.2f32, -0.1, 0.3, 0.1, 0.5, 0.7]).view([1, 2, 3]);
        let mask = Tensor::from_slice(&[1.0f32, 0.0]).view([1, 2]);
        let lp = p.frame_log_prob(&a, &mean, &mask);
        // Hand computation of frame 0: three independent normals.
        let s = 0.15f64;
        let d = [0.1f64, 0.1, 0.0];
        let want: f64 = d
            .iter()
            .map(|x| -0.5 * (x / s).powi(2) - s.ln() - 0.5 * (2.0 * std::f64::consts::PI).ln())
            .sum();
        assert!((lp.double_value(&[0, 0]) - want).abs() < 1e-4, "{lp}");
        assert_eq!(lp.double_value(&[0, 1]), 0.0, "padded frame");
    }

    #[test]
    fn samples_have_the_policy_spread() {
        tch::manual_seed(7);
        let p = GaussianPolicy::new(0.2);
        let mean = Tensor::ones([64, 50, 263], (Kind::Float, tch::Device::Cpu));
        let a = p.sample(&mean);
        let std = (&a - &mean).std(true).double_value(&[]);
        assert!((std - 0.2).abs() < 0.005, "{std}");
        assert!(!a.requires_grad());
    }
}
