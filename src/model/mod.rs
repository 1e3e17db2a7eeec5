//! MDM (Tevet et al., "Human Motion Diffusion Model", ICLR 2023), `trans_enc` architecture, in tch.
//!
//! Numerically the reference `model/mdm.py` (parity test `tests/mdm_parity.rs`); parameter names
//! match the reference state dict, so a converted official checkpoint (`tools/convert_mdm.py`)
//! loads unchanged. A checkpoint folder holds `model.safetensors` + `config.json`.
pub mod checkpoint;
mod config;
pub mod layers;
mod net;
pub mod run;
pub mod run_log;
pub mod train;
pub mod transformer;

pub use checkpoint::{Checkpoint, Sampler};
pub use config::{Config, DEFAULT_SAMPLE_STEPS};
pub use net::MdmNet;
pub use train::{Draws, LossTerms, TrainOptions, Trainer};

use anyhow::Context;
use std::path::Path;
use tch::{nn, Device, Tensor};

/// File names inside a checkpoint folder.
pub const WEIGHTS_FILE: &str = "model.safetensors";
/// The architecture file next to the weights.
pub const CONFIG_FILE: &str = "config.json";
/// AdamW state next to the weights of a checkpoint that training can resume (pre-training and
/// fine-tuning alike).
pub const OPTIMIZER_FILE: &str = "optimizer.safetensors";

/// An MDM with its own `VarStore` (weights) and `Config`.
#[derive(Debug)]
pub struct Mdm {
    /// The weights.
    pub vs: nn::VarStore,
    /// The network.
    pub net: MdmNet,
}

impl Mdm {
    /// A freshly initialised model.
    pub fn new(cfg: &Config, device: Device) -> anyhow::Result<Self> {
        let vs = nn::VarStore::new(device);
        let net = MdmNet::new(&vs.root(), cfg)?;
        Ok(Mdm { vs, net })
    }

    /// Loads `dir/config.json` and `dir/model.safetensors` (names as in the reference state dict;
    /// extra entries such as a CLIP tower are ignored).
    pub fn load(dir: impl AsRef<Path>, device: Device) -> anyhow::Result<Self> {
        let dir = dir.as_ref();
        let cfg = Config::load(dir.join(CONFIG_FILE))?;
        Self::load_with_config(&cfg, dir.join(WEIGHTS_FILE), device)
    }

    /// Loads weights from a safetensors file for a given architecture.
    pub fn load_with_config(
        cfg: &Config,
        weights: impl AsRef<Path>,
        device: Device,
    ) -> anyhow::Result<Self> {
        let weights = weights.as_ref();
        let mut m = Self::new(cfg, device)?;
        m.vs.load(weights).with_context(|| {
            format!(
                "loading MDM weights {} (do the sizes match config.json?)",
                weights.display()
            )
        })?;
        Ok(m)
    }

    /// Writes `dir/model.safetensors` and `dir/config.json` (each via a temp file and a rename).
    pub fn save(&self, dir: impl AsRef<Path>) -> anyhow::Result<()> {
        let dir = dir.as_ref();
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        let tmp = dir.join("model.tmp.safetensors");
        self.vs
            .save(&tmp)
            .with_context(|| format!("writing {}", tmp.display()))?;
        std::fs::rename(&tmp, dir.join(WEIGHTS_FILE))
            .with_context(|| format!("renaming {} into place", tmp.display()))?;
        self.config().save(dir.join(CONFIG_FILE))
    }

    /// See [`MdmNet::set_guidance_param`].
    pub fn set_guidance_param(&mut self, guidance: f64) {
        self.net.set_guidance_param(guidance);
    }

    /// The architecture.
    pub fn config(&self) -> &Config {
        self.net.config()
    }

    /// The device the weights live on.
    pub fn device(&self) -> Device {
        self.vs.device()
    }

    /// Number of trainable scalars.
    pub fn num_parameters(&self) -> i64 {
        self.vs
            .trainable_variables()
            .iter()
            .map(|t| t.numel() as i64)
            .sum()
    }

    /// See [`MdmNet::forward_btf`].
    pub fn forward_btf(
        &self,
        x: &Tensor,
        t: &Tensor,
        text: &Tensor,
        cond_keep: Option<&Tensor>,
        frame_mask: Option<&Tensor>,
        train: bool,
    ) -> Tensor {
        self.net
            .forward_btf(x, t, text, cond_keep, frame_mask, train)
    }

    /// See [`MdmNet::forward_cfg_btf`].
    pub fn forward_cfg_btf(
        &self,
        x: &Tensor,
        t: &Tensor,
        text: &Tensor,
        guidance: f64,
        frame_mask: Option<&Tensor>,
    ) -> Tensor {
        self.net.forward_cfg_btf(x, t, text, guidance, frame_mask)
    }

    /// See [`MdmNet::forward_cond_uncond_btf`].
    pub fn forward_cond_uncond_btf(
        &self,
        x: &Tensor,
        t: &Tensor,
        text: &Tensor,
        frame_mask: Option<&Tensor>,
    ) -> (Tensor, Tensor) {
        self.net.forward_cond_uncond_btf(x, t, text, frame_mask)
    }
}
