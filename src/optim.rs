//! The optimiser every training run here uses: pre-training ([`crate::model::Trainer`]),
//! fine-tuning ([`crate::rl`]) and the evaluator ([`crate::eval::train`]). [`AdamW`] is PyTorch's
//! `torch.optim.AdamW` update (with weight decay 0, `torch.optim.Adam`'s), its moments saved for
//! `--resume`; [`clip_grad_norm`] is `torch.nn.utils.clip_grad_norm_`.
use anyhow::Context;
use std::collections::HashMap;
use std::path::Path;
use tch::{nn, Kind, Tensor};

/// AdamW with decoupled weight decay (PyTorch `torch.optim.AdamW` update), whose moments can be
/// saved (`m.NAME`, `v.NAME`, `step` in a safetensors file) for `--resume`.
pub struct AdamW {
    /// Learning rate.
    pub lr: f64,
    /// `(beta1, beta2)`.
    pub betas: (f64, f64),
    /// Denominator epsilon.
    pub eps: f64,
    /// Decoupled weight decay.
    pub weight_decay: f64,
    /// Updates taken so far.
    pub step: i64,
    params: Vec<(String, Tensor, Tensor, Tensor)>, // name, param, m, v
}

impl AdamW {
    /// Moments for every trainable variable of `vs`.
    pub fn new(vs: &nn::VarStore, lr: f64, weight_decay: f64) -> Self {
        let mut vars: Vec<(String, Tensor)> = vs
            .variables()
            .into_iter()
            .filter(|(_, t)| t.requires_grad())
            .collect();
        vars.sort_by(|a, b| a.0.cmp(&b.0));
        let params = vars.into_iter().map(|(n, p)| {
            let (m, v) = (p.zeros_like(), p.zeros_like());
            (n, p, m, v)
        });
        AdamW {
            lr,
            betas: (0.9, 0.999),
            eps: 1e-8,
            weight_decay,
            step: 0,
            params: params.collect(),
        }
    }

    /// Zeroes the parameters' gradients.
    pub fn zero_grad(&mut self) {
        for (_, p, _, _) in &mut self.params {
            let mut g = p.grad();
            if g.defined() {
                let _ = g.zero_();
            }
        }
    }

    /// The optimised parameters (shallow handles), in the order [`AdamW::step_with`] takes
    /// their gradients.
    pub fn parameters(&self) -> Vec<Tensor> {
        self.params
            .iter()
            .map(|(_, p, _, _)| p.shallow_clone())
            .collect()
    }

    /// One update from the accumulated gradients.
    pub fn step(&mut self) {
        let grads: Vec<Tensor> = self.params.iter().map(|(_, p, _, _)| p.grad()).collect();
        self.step_with(&grads);
    }

    /// One update from explicit gradients, one per [`AdamW::parameters`] (undefined: skipped).
    pub fn step_with(&mut self, grads: &[Tensor]) {
        assert_eq!(grads.len(), self.params.len(), "one gradient per parameter");
        self.step += 1;
        let (b1, b2) = self.betas;
        let bc1 = 1.0 - b1.powi(self.step as i32);
        let bc2 = 1.0 - b2.powi(self.step as i32);
        let step_size = self.lr / bc1;
        tch::no_grad(|| {
            for ((_, p, m, v), g) in self.params.iter_mut().zip(grads) {
                if !g.defined() {
                    continue;
                }
                if self.weight_decay != 0.0 {
                    let _ = p.g_mul_scalar_(1.0 - self.lr * self.weight_decay);
                }
                let _ = m.g_mul_scalar_(b1).g_add_(&(g * (1.0 - b1)));
                let _ = v.g_mul_scalar_(b2).g_add_(&(g.square() * (1.0 - b2)));
                let denom = (v.sqrt() / bc2.sqrt()) + self.eps;
                let _ = p.g_sub_(&(&*m / denom * step_size));
            }
        });
    }

    /// Writes the moments and the step count.
    pub fn save(&self, path: &Path) -> anyhow::Result<()> {
        let mut named: Vec<(String, Tensor)> = Vec::new();
        for (n, _, m, v) in &self.params {
            named.push((format!("m.{n}"), m.shallow_clone()));
            named.push((format!("v.{n}"), v.shallow_clone()));
        }
        named.push(("step".into(), Tensor::from_slice(&[self.step])));
        Tensor::write_safetensors(&named, path)
            .with_context(|| format!("writing {}", path.display()))
    }

    /// Restores the moments and the step count written by [`AdamW::save`].
    pub fn load(&mut self, path: &Path) -> anyhow::Result<()> {
        let t: HashMap<String, Tensor> = Tensor::read_safetensors(path)
            .with_context(|| format!("reading optimizer state {}", path.display()))?
            .into_iter()
            .collect();
        tch::no_grad(|| -> anyhow::Result<()> {
            for (n, _, m, v) in &mut self.params {
                let sm = t
                    .get(&format!("m.{n}"))
                    .with_context(|| format!("{}: no m.{n}", path.display()))?;
                let sv = t
                    .get(&format!("v.{n}"))
                    .with_context(|| format!("{}: no v.{n}", path.display()))?;
                m.copy_(sm);
                v.copy_(sv);
            }
            Ok(())
        })?;
        self.step = t
            .get("step")
            .with_context(|| format!("{}: no step", path.display()))?
            .int64_value(&[0]);
        Ok(())
    }
}

/// Scales all gradients of `vs` so that their global L2 norm is at most `max_norm`.
pub fn clip_grad_norm(vs: &tch::nn::VarStore, max_norm: f64) {
    tch::no_grad(|| {
        let grads: Vec<Tensor> = vs
            .trainable_variables()
            .iter()
            .map(|p| p.grad())
            .filter(|g| g.defined())
            .collect();
        if grads.is_empty() {
            return;
        }
        let total = grads
            .iter()
            .map(|g| g.square().sum(Kind::Float))
            .fold(Tensor::from(0f32), |a, b| a + b)
            .sqrt()
            .double_value(&[]);
        if total > max_norm {
            let scale = max_norm / (total + 1e-6);
            for mut g in grads {
                let _ = g.g_mul_scalar_(scale);
            }
        }
    });
}
