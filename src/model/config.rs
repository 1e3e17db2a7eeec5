//! MDM architecture sizes, stored as `config.json` next to `model.safetensors`.
use anyhow::Context;
use serde::{Deserialize, Serialize};
use std::path::Path;

use crate::diffusion::Sampler;

/// MDM's sampling steps (`respace` to 50) for configs that name none.
pub const DEFAULT_SAMPLE_STEPS: usize = 50;

/// Sizes and training options of an MDM `trans_enc` model (MDM `model/mdm.py` constructor arguments,
/// plus the loss weights of `diffusion/gaussian_diffusion.py` `training_losses`).
///
/// Unknown JSON keys (e.g. the fixture's `notes`) are ignored so configs written by the reference
/// tooling load unchanged; missing keys take the official HumanML3D values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Config {
    /// Width of the transformer (`latent_dim`, 512 in the official HumanML3D model).
    pub latent_dim: i64,
    /// Hidden width of the feed-forward block (`ff_size`).
    pub ff_size: i64,
    /// Number of post-norm encoder layers.
    pub num_layers: i64,
    /// Attention heads per layer.
    pub num_heads: i64,
    /// Width of the text embedding fed to `embed_text` (`clip_dim`: 512 for CLIP, 384 for MiniLM);
    /// with `text_queries`, the width of the whole token vector (`text_tokens` x token width).
    pub text_dim: i64,
    /// Learned queries that attention-pool the encoder's token features into as many extra
    /// transformer tokens (0: one pooled sentence embedding added to the timestep token, as MDM).
    /// Needs a token encoder (`minilm-tokens`).
    pub text_queries: i64,
    /// Token slots of the text vector when `text_queries` > 0 (`text::bert::TOKEN_SLOTS`).
    pub text_tokens: i64,
    /// Dropout of the positional encoding and the encoder layers.
    pub dropout: f64,
    /// Dropout of the attention weights (PyTorch `nn.MultiheadAttention(dropout=...)`; the
    /// reference uses `dropout`). Any value above 0 forces libtorch's unfused "math" attention
    /// (scores materialised, ~6x slower forward + backward on the CPU), so `small` sets 0.
    pub attention_dropout: f64,
    /// Feed-forward activation; only `gelu` (PyTorch's exact erf GELU) is supported.
    pub activation: String,
    /// Architecture; only `trans_enc` is implemented.
    pub arch: String,
    /// Feature rows of the `[bs, njoints, nfeats, T]` input (263 for HumanML3D `hml_vec`).
    pub njoints: i64,
    /// Feature columns of the input (1 for `hml_vec`).
    pub nfeats: i64,
    /// Probability that training drops the text condition (classifier-free guidance).
    pub cond_mask_prob: f64,
    /// Length of the sinusoidal table (PyTorch reference: 5000).
    pub max_len: i64,
    /// Mask padded frames out of attention (newer MDM `--mask_frames`). The official
    /// HumanML3D checkpoint was trained without it, so the `mdm` preset leaves it off.
    pub mask_frames: bool,
    /// Number of diffusion steps the model is trained with.
    pub diffusion_steps: usize,
    /// Name of the text encoder whose embeddings the model was trained on (`minilm`, `clip`).
    pub text_encoder: String,
    /// AdamW learning rate of pre-training (MDM: 1e-4; `pretrain --lr` overrides it).
    pub lr: f64,
    /// Weight of the joint-position loss (MDM `lambda_rcxyz`).
    pub lambda_rcxyz: f64,
    /// Weight of the joint-velocity loss (MDM `lambda_vel`).
    pub lambda_vel: f64,
    /// Weight of the foot-contact loss (MDM `lambda_fc`).
    pub lambda_fc: f64,
    /// Classifier-free guidance scale this model samples with when the caller names none (MDM's
    /// `guidance_param`, 2.5). A sampling setting of the trained model, like MDM's own default:
    /// CFG's `u + s (c - u)` extrapolates the root velocity too, so a small model can overshoot
    /// its captions' speeds at 2.5 (models/README.md measures the shipped model's choice).
    pub guidance_param: f64,
    /// The sampler this model samples with when the caller names none (`ancestral`, MDM's
    /// chain, unless the model card measured a few-step one at its quality; docs/results.md
    /// "Quality against sampling steps").
    pub sampler: Sampler,
    /// Sampling steps (the trained schedule respaced) when the caller names none (MDM's 50; a
    /// model trained with fewer `diffusion_steps` samples with all of them, [`Config::default_steps`]).
    pub sample_steps: usize,
}

impl Default for Config {
    fn default() -> Self {
        Self::mdm()
    }
}

impl Config {
    /// `small` conditioned on MiniLM's token features through 4 learned attention-pooling
    /// queries (`text_queries`): the side words ("left", "right") that mean pooling blurs keep
    /// their own features (docs/text.md).
    pub fn small_tokens() -> Self {
        let slots = crate::text::bert::TOKEN_SLOTS;
        Config {
            text_dim: slots * 384,
            text_tokens: slots,
            text_queries: 4,
            text_encoder: "minilm-tokens".into(),
            ..Self::small()
        }
    }

    /// Width of one text token fed to `embed_text` (the whole vector without `text_queries`).
    pub fn text_token_dim(&self) -> i64 {
        if self.text_queries > 0 {
            self.text_dim / self.text_tokens
        } else {
            self.text_dim
        }
    }

    /// The official HumanML3D MDM (trans_enc, latent 512, 8 layers, 4 heads, ff 1024, CLIP 512).
    pub fn mdm() -> Self {
        Config {
            latent_dim: 512,
            ff_size: 1024,
            num_layers: 8,
            num_heads: 4,
            text_dim: 512,
            text_queries: 0,
            text_tokens: 0,
            dropout: 0.1,
            attention_dropout: 0.1,
            activation: "gelu".into(),
            arch: "trans_enc".into(),
            njoints: 263,
            nfeats: 1,
            cond_mask_prob: 0.1,
            max_len: 5000,
            mask_frames: false,
            diffusion_steps: 1000,
            text_encoder: "clip".into(),
            lr: 1e-4,
            lambda_rcxyz: 0.0,
            lambda_vel: 0.0,
            lambda_fc: 0.0,
            guidance_param: 2.5,
            sampler: Sampler::Ancestral,
            sample_steps: DEFAULT_SAMPLE_STEPS,
        }
    }

    /// A CPU-trainable model on MiniLM text embeddings: latent 64, 3 layers, ff 128, 4 heads,
    /// 100 diffusion steps, padded frames masked out of attention, no attention dropout (keeps
    /// libtorch's fused attention kernel), lr 5e-4 (about 0.17 M parameters; ~10 GFLOP per
    /// batch-64 step on the synthetic corpus, 0.2-0.45 s on the shared 2-core CPU: 4000 steps in
    /// ~30 min; measurements in docs/benchmarks-mdm.md).
    pub fn small() -> Self {
        Config {
            latent_dim: 64,
            ff_size: 128,
            num_layers: 3,
            text_dim: 384,
            attention_dropout: 0.0,
            mask_frames: true,
            diffusion_steps: 100,
            text_encoder: "minilm".into(),
            lr: 5e-4,
            ..Self::mdm()
        }
    }

    /// A preset by name (`small`, `small-tokens`, `mdm`) or a JSON file path.
    pub fn from_name_or_file(s: &str) -> anyhow::Result<Self> {
        match s {
            "small" => Ok(Self::small()),
            "small-tokens" => Ok(Self::small_tokens()),
            "mdm" => Ok(Self::mdm()),
            path => Self::load(path),
        }
    }

    /// Reads a `config.json`.
    pub fn load(path: impl AsRef<Path>) -> anyhow::Result<Self> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("reading MDM config {}", path.display()))?;
        let cfg: Config = serde_json::from_str(&text)
            .with_context(|| format!("parsing MDM config {}", path.display()))?;
        cfg.validate()
            .with_context(|| format!("invalid MDM config {}", path.display()))?;
        Ok(cfg)
    }

    /// Writes this config as pretty JSON (atomically: temp file then rename).
    pub fn save(&self, path: impl AsRef<Path>) -> anyhow::Result<()> {
        let path = path.as_ref();
        let tmp = path.with_extension("json.tmp");
        std::fs::write(&tmp, serde_json::to_string_pretty(self)?)
            .with_context(|| format!("writing {}", tmp.display()))?;
        std::fs::rename(&tmp, path).with_context(|| format!("renaming to {}", path.display()))?;
        Ok(())
    }

    /// Whether `other` describes the same network (everything but the sampling defaults
    /// `guidance_param`, `sampler`, `sample_steps`): a fine-tuned model and its pretrained start
    /// may differ only there.
    pub fn same_network(&self, other: &Config) -> bool {
        Config {
            guidance_param: other.guidance_param,
            sampler: other.sampler,
            sample_steps: other.sample_steps,
            ..self.clone()
        } == *other
    }

    /// The steps to sample with when the caller names none: `sample_steps`, at most
    /// `diffusion_steps`.
    pub fn default_steps(&self) -> usize {
        self.sample_steps.min(self.diffusion_steps)
    }

    /// Input feature count per frame (`njoints * nfeats`).
    pub fn input_feats(&self) -> i64 {
        self.njoints * self.nfeats
    }

    /// Checks the sizes are consistent.
    pub fn validate(&self) -> anyhow::Result<()> {
        anyhow::ensure!(
            self.arch == "trans_enc",
            "arch {:?}: only trans_enc is implemented",
            self.arch
        );
        anyhow::ensure!(
            self.activation == "gelu",
            "activation {:?}: only gelu is implemented",
            self.activation
        );
        anyhow::ensure!(
            self.latent_dim > 0 && self.num_heads > 0,
            "latent_dim and num_heads must be positive"
        );
        anyhow::ensure!(
            self.latent_dim % self.num_heads == 0,
            "latent_dim {} not divisible by num_heads {}",
            self.latent_dim,
            self.num_heads
        );
        anyhow::ensure!(
            self.latent_dim % 2 == 0,
            "latent_dim must be even (sinusoidal encoding)"
        );
        anyhow::ensure!(
            self.ff_size > 0 && self.num_layers > 0 && self.text_dim > 0,
            "sizes must be positive"
        );
        anyhow::ensure!(
            self.njoints > 0 && self.nfeats > 0,
            "njoints and nfeats must be positive"
        );
        anyhow::ensure!(self.text_queries >= 0, "text_queries must be >= 0");
        if self.text_queries > 0 {
            anyhow::ensure!(
                self.text_tokens > 0 && self.text_dim % self.text_tokens == 0,
                "text_queries needs text_tokens > 0 dividing text_dim {}",
                self.text_dim
            );
        }
        anyhow::ensure!(
            (0.0..1.0).contains(&self.cond_mask_prob),
            "cond_mask_prob must be in [0, 1)"
        );
        anyhow::ensure!(
            (0.0..1.0).contains(&self.dropout),
            "dropout must be in [0, 1)"
        );
        anyhow::ensure!(
            (0.0..1.0).contains(&self.attention_dropout),
            "attention_dropout must be in [0, 1)"
        );
        anyhow::ensure!(self.diffusion_steps > 0, "diffusion_steps must be positive");
        anyhow::ensure!(
            self.lr > 0.0 && self.lr.is_finite(),
            "lr must be a positive number"
        );
        anyhow::ensure!(
            self.guidance_param >= 0.0 && self.guidance_param.is_finite(),
            "guidance_param must be a finite number >= 0"
        );
        anyhow::ensure!(self.sample_steps > 0, "sample_steps must be positive");
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn guidance_param_defaults_to_mdms_and_is_validated() {
        // Configs written before the field existed (and the parity fixture's) sample at MDM's 2.5.
        let old: Config = serde_json::from_str(r#"{"latent_dim": 64, "num_layers": 2}"#).unwrap();
        assert_eq!(old.guidance_param, 2.5);
        let set: Config = serde_json::from_str(r#"{"guidance_param": 1.5}"#).unwrap();
        assert_eq!(set.guidance_param, 1.5);
        set.validate().unwrap();
        let bad = Config {
            guidance_param: -1.0,
            ..Config::small()
        };
        assert!(bad
            .validate()
            .unwrap_err()
            .to_string()
            .contains("guidance_param"));
    }

    #[test]
    fn sampling_defaults_are_mdms_and_leave_the_network_alone() {
        let old: Config = serde_json::from_str(r#"{"latent_dim": 64}"#).unwrap();
        assert_eq!((old.sampler, old.sample_steps), (Sampler::Ancestral, 50));
        let set: Config =
            serde_json::from_str(r#"{"sampler": "ddim", "sample_steps": 10}"#).unwrap();
        assert_eq!((set.sampler, set.sample_steps), (Sampler::Ddim, 10));
        assert!(set.same_network(&Config::mdm()));
        let tiny = Config {
            diffusion_steps: 10,
            ..Config::small()
        };
        assert_eq!(tiny.default_steps(), 10);
        let bad = Config {
            sample_steps: 0,
            ..Config::small()
        };
        assert!(bad
            .validate()
            .unwrap_err()
            .to_string()
            .contains("sample_steps"));
    }
}
