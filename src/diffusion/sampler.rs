//! Few-step samplers of an x0-predicting diffusion on its (respaced) schedule, beside MDM's
//! ancestral chain: DDIM (Song et al. 2021, "Denoising Diffusion Implicit Models", eq. 12) and
//! DPM-Solver++(2M) (Lu et al. 2022, "DPM-Solver++: Fast Solver for Guided Sampling of Diffusion
//! Probabilistic Models", Algorithm 2, data prediction). Both take the model's x0 as it comes
//! (classifier-free guidance is inside the model closure), so guidance works unchanged.
use super::gaussian::GaussianDiffusion;
use super::noise::NoiseRng;
use serde::{Deserialize, Serialize};
use std::ops::ControlFlow;
use tch::{Device, Tensor};

/// How a motion is drawn from the respaced schedule: one model call per step for each.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Sampler {
    /// MDM's `p_sample_loop`: the posterior `q(x_{t-1} | x_t, x0)` with FIXED_SMALL variance,
    /// fresh noise at every step.
    #[default]
    Ancestral,
    /// DDIM with eta = 0: deterministic given the starting noise.
    Ddim,
    /// DPM-Solver++(2M): second-order multistep on the data prediction, deterministic.
    Dpmpp2m,
}

impl Sampler {
    /// Every sampler, in the order tables list them.
    pub const ALL: [Sampler; 3] = [Sampler::Ancestral, Sampler::Ddim, Sampler::Dpmpp2m];

    /// The name used by `--sampler`, config.json and the node's `sampler` parameter.
    pub fn name(self) -> &'static str {
        match self {
            Sampler::Ancestral => "ancestral",
            Sampler::Ddim => "ddim",
            Sampler::Dpmpp2m => "dpmpp2m",
        }
    }
}

impl std::fmt::Display for Sampler {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Sampler {
    type Err = anyhow::Error;
    fn from_str(s: &str) -> anyhow::Result<Self> {
        Sampler::ALL
            .into_iter()
            .find(|m| m.name() == s.trim())
            .ok_or_else(|| anyhow::anyhow!("unknown sampler {s:?}: use ancestral, ddim or dpmpp2m"))
    }
}

impl GaussianDiffusion {
    /// `sigma_t` of DDIM (Song et al. 2021, eq. 16):
    /// `eta sqrt((1 - abar_{t-1}) / (1 - abar_t)) sqrt(1 - abar_t / abar_{t-1})`; at eta = 1 its
    /// square is the posterior variance `beta~_t` of the ancestral chain.
    pub fn ddim_sigma(&self, i: usize, eta: f64) -> f64 {
        let (ac, prev) = (self.alphas_cumprod[i], self.alphas_cumprod_prev[i]);
        eta * ((1.0 - prev) / (1.0 - ac)).sqrt() * (1.0 - ac / prev).sqrt()
    }

    /// One DDIM step from process step `i` to the one before it, in x0 form (Song et al. 2021,
    /// eq. 12, with `eps = (x_t - sqrt(abar_t) x0) / sqrt(1 - abar_t)` from the x0 prediction, as
    /// guided-diffusion's `ddim_sample`):
    /// `x_{t-1} = sqrt(abar_{t-1}) x0 + sqrt(1 - abar_{t-1} - sigma_t^2) eps + sigma_t noise`.
    /// At the last step (`abar_{t-1} = 1`) this is `x0` itself.
    pub fn ddim_step(
        &self,
        pred_x0: &Tensor,
        x_t: &Tensor,
        i: usize,
        eta: f64,
        noise: Option<&Tensor>,
    ) -> Tensor {
        let (ac, prev) = (self.alphas_cumprod[i], self.alphas_cumprod_prev[i]);
        let sigma = self.ddim_sigma(i, eta);
        let eps = (x_t - pred_x0 * ac.sqrt()) / (1.0 - ac).sqrt();
        // 1 - abar_{t-1} - sigma^2 is 0 up to rounding at eta = 1 on the last step.
        let dir = (1.0 - prev - sigma * sigma).max(0.0).sqrt();
        let mean = pred_x0 * prev.sqrt() + eps * dir;
        match noise {
            Some(z) if sigma > 0.0 => mean + z * sigma,
            _ => mean,
        }
    }

    /// DDIM sampling from pure noise (guided-diffusion `ddim_sample_loop`): steps `T-1 .. 0`,
    /// `model(x_t, t_model)` returning the x0 prediction. The starting noise is the ancestral
    /// chain's first draw for the same `rng`; eta > 0 draws one more noise per step but the
    /// last. `on_step` as in [`GaussianDiffusion::p_sample_loop_until`].
    pub fn ddim_sample_loop_until<F, P>(
        &self,
        mut model: F,
        shape: &[i64],
        device: Device,
        rng: &mut NoiseRng,
        eta: f64,
        mut on_step: P,
    ) -> Option<Tensor>
    where
        F: FnMut(&Tensor, &Tensor) -> Tensor,
        P: FnMut(usize) -> ControlFlow<()>,
    {
        self.chain_until(
            &mut model,
            shape,
            device,
            rng,
            &mut on_step,
            |x0, x, _, i, rng| {
                let noise = (eta > 0.0 && i > 0).then(|| rng.randn(shape, device));
                self.ddim_step(&x0, x, i, eta, noise.as_ref())
            },
        )
    }

    /// DPM-Solver++(2M) from pure noise (Lu et al. 2022, Algorithm 2; k-diffusion's
    /// `sample_dpmpp_2m`), on the discrete schedule: `alpha_t = sqrt(abar_t)`,
    /// `sigma_t = sqrt(1 - abar_t)`, `lambda_t = ln(alpha_t / sigma_t)`, `h = lambda_next - lambda_t`;
    /// `x_next = (sigma_next / sigma_t) x - alpha_next (e^{-h} - 1) D` with `D` the x0 prediction
    /// on the first step and `(1 + 1/(2r)) x0_i - 1/(2r) x0_{i-1}`, `r = h_prev / h`, after it.
    /// The last step lands on `abar = 1` (`sigma = 0`), where the update is `x0` itself (first
    /// order there, as the reference's final step).
    pub fn dpmpp2m_sample_loop_until<F, P>(
        &self,
        mut model: F,
        shape: &[i64],
        device: Device,
        rng: &mut NoiseRng,
        mut on_step: P,
    ) -> Option<Tensor>
    where
        F: FnMut(&Tensor, &Tensor) -> Tensor,
        P: FnMut(usize) -> ControlFlow<()>,
    {
        let lambda = |ac: f64| 0.5 * (ac / (1.0 - ac)).ln();
        let mut prev: Option<(Tensor, f64)> = None; // (x0 of the step before, its h)
        self.chain_until(
            &mut model,
            shape,
            device,
            rng,
            &mut on_step,
            |x0, x, _, i, _| {
                let (ac, ac_next) = (self.alphas_cumprod[i], self.alphas_cumprod_prev[i]);
                if ac_next >= 1.0 {
                    prev = None;
                    x0
                } else {
                    let h = lambda(ac_next) - lambda(ac);
                    let d = match &prev {
                        Some((x0_prev, h_prev)) => {
                            let r = h_prev / h;
                            &x0 * (1.0 + 0.5 / r) - x0_prev * (0.5 / r)
                        }
                        None => x0.shallow_clone(),
                    };
                    let (sigma, sigma_next) = ((1.0 - ac).sqrt(), (1.0 - ac_next).sqrt());
                    let next = x * (sigma_next / sigma) - d * (ac_next.sqrt() * (-h).exp_m1());
                    prev = Some((x0, h));
                    next
                }
            },
        )
    }

    /// Sampling from pure noise with `sampler` (see [`Sampler`]); `model`, `rng` and `on_step`
    /// as in [`GaussianDiffusion::p_sample_loop_until`]. All start from the same first noise draw.
    pub fn sample_loop_until<F, P>(
        &self,
        sampler: Sampler,
        model: F,
        shape: &[i64],
        device: Device,
        rng: &mut NoiseRng,
        on_step: P,
    ) -> Option<Tensor>
    where
        F: FnMut(&Tensor, &Tensor) -> Tensor,
        P: FnMut(usize) -> ControlFlow<()>,
    {
        match sampler {
            Sampler::Ancestral => self.p_sample_loop_until(model, shape, device, rng, on_step),
            Sampler::Ddim => self.ddim_sample_loop_until(model, shape, device, rng, 0.0, on_step),
            Sampler::Dpmpp2m => self.dpmpp2m_sample_loop_until(model, shape, device, rng, on_step),
        }
    }
}
