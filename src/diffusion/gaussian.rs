//! The diffusion process itself (MDM `GaussianDiffusion` with `model_mean_type=START_X`,
//! `model_var_type=FIXED_SMALL`, `rescale_timesteps=False`; respacing as `SpacedDiffusion`).
use super::noise::NoiseRng;
use super::schedule::{cosine_betas, space_timesteps};
use std::collections::BTreeSet;
use std::ops::ControlFlow;
use tch::{Device, Kind, Tensor};

/// Schedule quantities of a (possibly respaced) diffusion, in f64 as the reference keeps them.
#[derive(Debug, Clone)]
pub struct GaussianDiffusion {
    /// `beta_t`.
    pub betas: Vec<f64>,
    /// `prod_{s<=t} (1 - beta_s)`.
    pub alphas_cumprod: Vec<f64>,
    /// `alphas_cumprod` shifted right with a leading 1.
    pub alphas_cumprod_prev: Vec<f64>,
    /// `sqrt(alphas_cumprod)`.
    pub sqrt_alphas_cumprod: Vec<f64>,
    /// `sqrt(1 - alphas_cumprod)`.
    pub sqrt_one_minus_alphas_cumprod: Vec<f64>,
    /// `beta_t (1 - abar_{t-1}) / (1 - abar_t)` (FIXED_SMALL variance).
    pub posterior_variance: Vec<f64>,
    /// `log(posterior_variance)` with entry 0 replaced by entry 1 (it is 0 there).
    pub posterior_log_variance_clipped: Vec<f64>,
    /// Coefficient of x0 in the posterior mean.
    pub posterior_mean_coef1: Vec<f64>,
    /// Coefficient of x_t in the posterior mean.
    pub posterior_mean_coef2: Vec<f64>,
    /// For each step of this process, the timestep of the trained process the model sees.
    pub timestep_map: Vec<i64>,
}

impl GaussianDiffusion {
    /// A process with the given betas; `timestep_map` is the identity.
    pub fn from_betas(betas: Vec<f64>) -> Self {
        let map = (0..betas.len() as i64).collect();
        Self::from_betas_and_map(betas, map)
    }

    fn from_betas_and_map(betas: Vec<f64>, timestep_map: Vec<i64>) -> Self {
        let n = betas.len();
        assert!(n > 0, "empty beta schedule");
        let mut ac = Vec::with_capacity(n);
        let mut acc = 1.0f64;
        for b in &betas {
            acc *= 1.0 - b;
            ac.push(acc);
        }
        let mut prev = vec![1.0];
        prev.extend_from_slice(&ac[..n - 1]);
        let pv: Vec<f64> = (0..n)
            .map(|i| betas[i] * (1.0 - prev[i]) / (1.0 - ac[i]))
            .collect();
        let mut plv: Vec<f64> = pv.iter().map(|v| v.ln()).collect();
        plv[0] = if n > 1 { pv[1].ln() } else { pv[0].ln() };
        GaussianDiffusion {
            sqrt_alphas_cumprod: ac.iter().map(|a| a.sqrt()).collect(),
            sqrt_one_minus_alphas_cumprod: ac.iter().map(|a| (1.0 - a).sqrt()).collect(),
            posterior_mean_coef1: (0..n)
                .map(|i| betas[i] * prev[i].sqrt() / (1.0 - ac[i]))
                .collect(),
            posterior_mean_coef2: (0..n)
                .map(|i| (1.0 - prev[i]) * (1.0 - betas[i]).sqrt() / (1.0 - ac[i]))
                .collect(),
            posterior_variance: pv,
            posterior_log_variance_clipped: plv,
            alphas_cumprod: ac,
            alphas_cumprod_prev: prev,
            betas,
            timestep_map,
        }
    }

    /// The cosine schedule with `num_steps` steps.
    pub fn cosine(num_steps: usize) -> Self {
        Self::from_betas(cosine_betas(num_steps))
    }

    /// `self` respaced to the kept timesteps (`SpacedDiffusion`): the new betas make the kept
    /// `alphas_cumprod` identical to the base ones.
    pub fn respaced(&self, keep: &BTreeSet<usize>) -> anyhow::Result<Self> {
        anyhow::ensure!(!keep.is_empty(), "no timesteps to keep");
        let mut last = 1.0f64;
        let mut betas = Vec::new();
        let mut map = Vec::new();
        for (i, &ac) in self.alphas_cumprod.iter().enumerate() {
            if keep.contains(&i) {
                betas.push(1.0 - ac / last);
                last = ac;
                map.push(self.timestep_map[i]);
            }
        }
        anyhow::ensure!(
            map.len() == keep.len(),
            "kept timesteps beyond the {} of the process",
            self.num_steps()
        );
        Ok(Self::from_betas_and_map(betas, map))
    }

    /// Cosine schedule of `trained_steps` steps, sampled with `sample_steps` evenly spaced steps
    /// (`space_timesteps(trained, str(sample_steps))`); the plain process when they are equal;
    /// one step keeps the last timestep (see the body).
    pub fn cosine_respaced(trained_steps: usize, sample_steps: usize) -> anyhow::Result<Self> {
        anyhow::ensure!(
            sample_steps > 0,
            "the number of sampling steps must be positive"
        );
        anyhow::ensure!(
            sample_steps <= trained_steps,
            "cannot sample with {sample_steps} steps a model trained with {trained_steps}"
        );
        let base = Self::cosine(trained_steps);
        if sample_steps == trained_steps {
            return Ok(base);
        }
        // `space_timesteps(T, "1")` keeps timestep 0 alone: a one-step chain would start from
        // pure noise at the cleanest timestep. One step starts at the noisiest, T-1, as every
        // longer spacing does (2 or more sections keep both 0 and T-1).
        if sample_steps == 1 {
            return base.respaced(&BTreeSet::from([trained_steps - 1]));
        }
        base.respaced(&space_timesteps(trained_steps, &sample_steps.to_string())?)
    }

    /// Number of steps of this process.
    pub fn num_steps(&self) -> usize {
        self.betas.len()
    }

    /// `arr[t]` for each sample, as float32 broadcastable to `like` ([B, 1, 1, ...]) —
    /// `_extract_into_tensor` (gathered in f64, then cast).
    fn extract(arr: &[f64], t: &Tensor, like: &Tensor) -> Tensor {
        let b = t.size()[0];
        let mut shape = vec![b];
        shape.extend(std::iter::repeat_n(1, like.dim() - 1));
        Tensor::from_slice(arr)
            .to_device(t.device())
            .index_select(0, t)
            .to_kind(like.kind())
            .view(shape.as_slice())
    }

    /// The model-facing timesteps of process steps `t` (`_WrappedModel`: `timestep_map[t]`).
    pub fn model_timesteps(&self, t: &Tensor) -> Tensor {
        Tensor::from_slice(&self.timestep_map)
            .to_device(t.device())
            .index_select(0, t)
    }

    /// `x_t = sqrt(abar_t) x0 + sqrt(1 - abar_t) noise`.
    pub fn q_sample(&self, x0: &Tensor, t: &Tensor, noise: &Tensor) -> Tensor {
        Self::extract(&self.sqrt_alphas_cumprod, t, x0) * x0
            + Self::extract(&self.sqrt_one_minus_alphas_cumprod, t, x0) * noise
    }

    /// Posterior `q(x_{t-1} | x_t, x0)`: (mean, variance, clipped log variance).
    pub fn q_posterior(&self, x0: &Tensor, x_t: &Tensor, t: &Tensor) -> (Tensor, Tensor, Tensor) {
        let mean = Self::extract(&self.posterior_mean_coef1, t, x_t) * x0
            + Self::extract(&self.posterior_mean_coef2, t, x_t) * x_t;
        let var = Self::extract(&self.posterior_variance, t, x_t).expand_as(x_t);
        let logvar = Self::extract(&self.posterior_log_variance_clipped, t, x_t).expand_as(x_t);
        (mean, var, logvar)
    }

    /// One ancestral step given the model's x0 prediction (`p_sample` with FIXED_SMALL variance,
    /// no clipping): `mean + [t > 0] exp(logvar / 2) noise`.
    pub fn p_sample(&self, pred_x0: &Tensor, x_t: &Tensor, t: &Tensor, noise: &Tensor) -> Tensor {
        let (mean, _var, logvar) = self.q_posterior(pred_x0, x_t, t);
        let b = t.size()[0];
        let mut shape = vec![b];
        shape.extend(std::iter::repeat_n(1, x_t.dim() - 1));
        let nonzero = t.ne(0).to_kind(x_t.kind()).view(shape.as_slice());
        mean + nonzero * (logvar * 0.5).exp() * noise
    }

    /// Ancestral sampling from pure noise (`p_sample_loop`): steps `T-1 .. 0`; `model(x_t, t_model)`
    /// returns the x0 prediction, `t_model` being the trained-process timesteps. `on_step` is called
    /// after each step (progress bars).
    pub fn p_sample_loop<F, P>(
        &self,
        model: F,
        shape: &[i64],
        device: Device,
        rng: &mut NoiseRng,
        mut on_step: P,
    ) -> Tensor
    where
        F: FnMut(&Tensor, &Tensor) -> Tensor,
        P: FnMut(usize),
    {
        self.p_sample_loop_until(model, shape, device, rng, |i| {
            on_step(i);
            ControlFlow::Continue(())
        })
        .expect("never stopped")
    }

    /// [`GaussianDiffusion::p_sample_loop`] that `on_step` can stop: it is called after each
    /// step with the steps done, and `ControlFlow::Break` ends the loop there (`None`; a
    /// cancelled goal then costs at most the step in progress).
    pub fn p_sample_loop_until<F, P>(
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
        self.chain_until(
            &mut model,
            shape,
            device,
            rng,
            &mut on_step,
            |x0, x, t, i, rng| {
                let noise = if i > 0 {
                    rng.randn(shape, device)
                } else {
                    x.zeros_like()
                };
                self.p_sample(&x0, x, t, &noise)
            },
        )
    }

    /// The chain every sampler walks: pure noise (the first draw of `rng`), then for the steps
    /// `i = T-1 .. 0` the model's x0 prediction at `t` (the tensor of `i`) and
    /// `step(x0, x_t, t, i, rng)` for `x_{t-1}`;
    /// `on_step` after each step as in [`Self::p_sample_loop_until`].
    pub(crate) fn chain_until<F, P, S>(
        &self,
        model: &mut F,
        shape: &[i64],
        device: Device,
        rng: &mut NoiseRng,
        on_step: &mut P,
        mut step: S,
    ) -> Option<Tensor>
    where
        F: FnMut(&Tensor, &Tensor) -> Tensor,
        P: FnMut(usize) -> ControlFlow<()>,
        S: FnMut(Tensor, &Tensor, &Tensor, usize, &mut NoiseRng) -> Tensor,
    {
        let b = shape[0];
        let mut x = rng.randn(shape, device);
        for i in (0..self.num_steps()).rev() {
            let t = Tensor::full([b], i as i64, (Kind::Int64, device));
            let x0 = model(&x, &self.model_timesteps(&t));
            x = step(x0, &x, &t, i, rng);
            if on_step(self.num_steps() - i).is_break() {
                return None;
            }
        }
        Some(x)
    }
}

/// Masked mean squared error per sample (MDM `masked_l2`): `a`, `b` [B, T, F], `mask` [B, T]
/// (bool or 0/1); the squared error summed over valid frames and divided by `valid * F`. Returns `[B]`.
pub fn masked_l2(a: &Tensor, b: &Tensor, mask: &Tensor) -> Tensor {
    let f = a.size()[2] as f64;
    let m = mask.to_kind(a.kind());
    let se = (a - b).square().sum_dim_intlist(2, false, a.kind()); // [B, T]
    let num = (se * &m).sum_dim_intlist(1, false, a.kind());
    let den = m.sum_dim_intlist(1, false, a.kind()).clamp_min(1.0) * f;
    num / den
}
