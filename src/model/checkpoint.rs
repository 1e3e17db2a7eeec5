//! A self-contained checkpoint folder: `model.safetensors` + `config.json` (with the text encoder's
//! name) + `Mean.npy`/`Std.npy`, plus `optimizer.safetensors` and `train_state.json` when written by
//! training. [`Checkpoint`] loads the lot and samples motions from text ([`Sampler`]).
use super::{Config, Mdm};
use crate::diffusion::{self, GaussianDiffusion, NoiseRng};
use crate::motion::{normalize::Normalizer, skeleton::Skeleton};
use crate::text::{load_encoder, CachedEncoder, TextEncoder};
use anyhow::Context;
use std::ops::ControlFlow;
use std::path::Path;
use tch::{Device, Kind, Tensor};

/// Normalisation statistics inside a checkpoint.
pub const MEAN_FILE: &str = "Mean.npy";
/// See [`MEAN_FILE`].
pub const STD_FILE: &str = "Std.npy";

/// Model, statistics and text encoder of a checkpoint folder.
pub struct Checkpoint {
    /// The denoiser.
    pub model: Mdm,
    /// The statistics the model was trained with.
    pub normalizer: Normalizer,
    /// The text encoder named in `config.json`, cached per text.
    pub text: CachedEncoder,
    /// The skeleton of the feature layout (from the feature count).
    pub skeleton: &'static Skeleton,
}

impl Checkpoint {
    /// Loads `dir` onto `device`; the text encoder is `config.text_encoder` (`minilm`, `clip`, or a
    /// `kind:DIR` spec; see [`crate::text::load_encoder`]).
    pub fn load(dir: impl AsRef<Path>, device: Device) -> anyhow::Result<Self> {
        let dir = dir.as_ref();
        anyhow::ensure!(
            dir.is_dir(),
            "checkpoint folder {} does not exist",
            dir.display()
        );
        let model = Mdm::load(dir, device)?;
        let normalizer = Normalizer::load(dir.join(MEAN_FILE), dir.join(STD_FILE))
            .with_context(|| format!("checkpoint {} lacks its Mean/Std", dir.display()))?;
        let text = load_encoder(&model.config().text_encoder, device)?;
        Self::from_parts(model, normalizer, text)
    }

    /// Assembles a checkpoint from its parts, checking they agree.
    pub fn from_parts(
        model: Mdm,
        normalizer: Normalizer,
        text: Box<dyn TextEncoder>,
    ) -> anyhow::Result<Self> {
        let cfg = model.config();
        anyhow::ensure!(
            normalizer.dim() as i64 == cfg.input_feats(),
            "Mean/Std have {} features, the model {}",
            normalizer.dim(),
            cfg.input_feats()
        );
        anyhow::ensure!(
            text.dim() == cfg.text_dim,
            "text encoder {} gives {}-d embeddings, the model expects {}",
            text.name(),
            text.dim(),
            cfg.text_dim
        );
        let skeleton = Skeleton::for_feature_dim(normalizer.dim())
            .with_context(|| format!("no skeleton has {} features", normalizer.dim()))?;
        Ok(Checkpoint {
            model,
            normalizer,
            text: CachedEncoder::new(text),
            skeleton,
        })
    }

    /// The guidance scale to sample with: the caller's, else the model's `guidance_param`.
    pub fn guidance(&self, requested: Option<f64>) -> f64 {
        requested.unwrap_or(self.model.config().guidance_param)
    }

    /// The sampling method to use: the caller's, else the model's `sampler`.
    pub fn sampling_method(&self, requested: Option<diffusion::Sampler>) -> diffusion::Sampler {
        requested.unwrap_or(self.model.config().sampler)
    }

    /// The sampling steps to use: the caller's, else the model's `sample_steps` (at most its
    /// `diffusion_steps`).
    pub fn sampling_steps(&self, requested: Option<usize>) -> usize {
        requested.unwrap_or(self.model.config().default_steps())
    }

    /// A sampler over this checkpoint with the model's own method (`sampler` in config.json).
    pub fn sampler(&self) -> Sampler<'_> {
        self.sampler_with(self.model.config().sampler)
    }

    /// A sampler over this checkpoint with `method`.
    pub fn sampler_with(&self, method: diffusion::Sampler) -> Sampler<'_> {
        Sampler {
            model: &self.model,
            text: &self.text,
            method,
        }
    }

    /// Generates one motion per `(text, length)` and returns its joints `[length, J, 3]`
    /// (metres, y up) on the CPU: sampling (the model's method, `steps` steps), de-normalisation
    /// and features -> joints in one call.
    pub fn sample_joints(
        &self,
        texts: &[&str],
        lengths: &[usize],
        seed: u64,
        steps: usize,
        guidance: f64,
    ) -> anyhow::Result<Vec<ndarray::Array3<f32>>> {
        let method = self.model.config().sampler;
        self.sample_joints_with(method, texts, lengths, seed, steps, guidance)
    }

    /// [`Checkpoint::sample_joints`] with the sampling method `method`.
    pub fn sample_joints_with(
        &self,
        method: diffusion::Sampler,
        texts: &[&str],
        lengths: &[usize],
        seed: u64,
        steps: usize,
        guidance: f64,
    ) -> anyhow::Result<Vec<ndarray::Array3<f32>>> {
        let x = self
            .sampler_with(method)
            .sample(texts, lengths, seed, steps, guidance)?;
        let feats = self.normalizer.denormalize(&x.to_device(Device::Cpu));
        let joints =
            tch::no_grad(|| crate::motion::recover::recover_from_ric(&feats, self.skeleton));
        lengths
            .iter()
            .enumerate()
            .map(|(i, &len)| {
                let j = joints
                    .get(i as i64)
                    .narrow(0, 0, len as i64)
                    .to_kind(Kind::Float)
                    .contiguous();
                let v: Vec<f32> = Vec::try_from(j.flatten(0, -1))?;
                Ok(ndarray::Array3::from_shape_vec(
                    (len, self.skeleton.num_joints(), 3),
                    v,
                )?)
            })
            .collect()
    }
}

/// Writes `Mean.npy`/`Std.npy` of `norm` into `dir`.
pub fn save_normalizer(norm: &Normalizer, dir: &Path) -> anyhow::Result<()> {
    for (t, name) in [(&norm.mean, MEAN_FILE), (&norm.std, STD_FILE)] {
        let v: Vec<f32> = Vec::try_from(t.to_kind(Kind::Float).to_device(Device::Cpu))?;
        let a = ndarray::Array1::from(v).into_dyn();
        crate::motion::io::write_npy(dir.join(name), &a)?;
    }
    Ok(())
}

/// Text-to-motion sampling: classifier-free guided sampling of the x0-predicting MDM with one of
/// the [`diffusion::Sampler`] methods (MDM's ancestral chain, DDIM, DPM-Solver++(2M)).
pub struct Sampler<'a> {
    /// The denoiser.
    pub model: &'a Mdm,
    /// The text encoder matching the model's `text_dim`.
    pub text: &'a dyn TextEncoder,
    /// How the chain is run.
    pub method: diffusion::Sampler,
}

impl Sampler<'_> {
    /// Samples one motion per text: normalised features `[N, max(lengths), F]` (frames past a
    /// motion's length are padding). `steps` respaces the trained schedule (MDM samples 1000-step
    /// models in 50 or 1000 steps), one model call (conditioned and unconditioned as one batch)
    /// per step whatever the method; `guidance` is the CFG scale (1 = conditioned only).
    pub fn sample(
        &self,
        texts: &[&str],
        lengths: &[usize],
        seed: u64,
        steps: usize,
        guidance: f64,
    ) -> anyhow::Result<Tensor> {
        self.sample_with_progress(texts, lengths, seed, steps, guidance, |_| {})
    }

    /// [`Sampler::sample`] with a callback after each denoising step.
    pub fn sample_with_progress(
        &self,
        texts: &[&str],
        lengths: &[usize],
        seed: u64,
        steps: usize,
        guidance: f64,
        mut on_step: impl FnMut(usize),
    ) -> anyhow::Result<Tensor> {
        let x = self.sample_until(texts, lengths, seed, steps, guidance, |i| {
            on_step(i);
            ControlFlow::Continue(())
        })?;
        Ok(x.expect("never stopped"))
    }

    /// [`Sampler::sample`] that `on_step` (called after each denoising step with the steps
    /// done) can stop with `ControlFlow::Break`: `Ok(None)` then, after that step.
    pub fn sample_until(
        &self,
        texts: &[&str],
        lengths: &[usize],
        seed: u64,
        steps: usize,
        guidance: f64,
        on_step: impl FnMut(usize) -> ControlFlow<()>,
    ) -> anyhow::Result<Option<Tensor>> {
        anyhow::ensure!(!texts.is_empty(), "no texts to sample");
        anyhow::ensure!(
            texts.len() == lengths.len(),
            "{} texts but {} lengths",
            texts.len(),
            lengths.len()
        );
        anyhow::ensure!(
            lengths.iter().all(|&l| l > 0),
            "motion lengths must be positive"
        );
        let cfg: &Config = self.model.config();
        let diffusion = GaussianDiffusion::cosine_respaced(cfg.diffusion_steps, steps)?;
        let device = self.model.device();
        let emb = self.text.encode(texts)?.to_device(device);
        let t_max = *lengths.iter().max().unwrap() as i64;
        let mask = crate::motion::padding::length_mask(lengths, t_max as usize, device);
        let n = texts.len() as i64;
        let mut rng = NoiseRng::new(seed);
        let out = tch::no_grad(|| {
            diffusion.sample_loop_until(
                self.method,
                |x, t| {
                    self.model
                        .forward_cfg_btf(x, t, &emb, guidance, Some(&mask))
                },
                &[n, t_max, cfg.input_feats()],
                device,
                &mut rng,
                on_step,
            )
        });
        let Some(out) = out else { return Ok(None) };
        // Zero the padding so callers see clean tails.
        Ok(Some(out * mask.unsqueeze(-1).to_kind(Kind::Float)))
    }
}
