//! Frozen text encoders behind one trait: all-MiniLM-L6-v2 (the default, 384-d) and the CLIP
//! ViT-B/32 text tower the official MDM uses (512-d), plus a per-text embedding cache.
pub mod bert;
pub mod cache;
pub mod clip;

pub use bert::{MiniLm, MiniLmTokens};
pub use cache::CachedEncoder;
pub use clip::ClipText;

use std::path::PathBuf;
use tch::{Device, Tensor};

/// A frozen sentence encoder.
pub trait TextEncoder: Send {
    /// Embeds each text: `[B, dim()]` float32 on the encoder's device.
    fn encode(&self, texts: &[&str]) -> anyhow::Result<Tensor>;
    /// Embedding width.
    fn dim(&self) -> i64;
    /// Short name stored in checkpoints (`minilm`, `clip`).
    fn name(&self) -> &str;
}

/// Where MiniLM lives: `$REINDIFFUSE_MINILM` (or its older spelling `$REINDIFFUSE_MINILM_DIR`),
/// else `.deps/minilm` under the working directory when it holds the weights, else this crate's
/// `.deps/minilm` (where `scripts/setup.sh` puts it). The one place every MiniLM user (the MDM's
/// text encoder, the evaluator's word vectors, the tests) asks.
pub fn default_minilm_dir() -> PathBuf {
    if let Some(d) = std::env::var_os("REINDIFFUSE_MINILM")
        .or_else(|| std::env::var_os("REINDIFFUSE_MINILM_DIR"))
    {
        return PathBuf::from(d);
    }
    let local = PathBuf::from(".deps/minilm");
    if local.join("model.safetensors").exists() {
        return local;
    }
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(".deps/minilm")
}

/// Loads an encoder by name: `minilm` (default folder), `minilm:DIR`, `minilm-tokens[:DIR]` (its
/// per-token features, [`MiniLmTokens`]), `clip:DIR` (a Hugging Face
/// `openai/clip-vit-base-patch32` folder), or `clip` with the folder in `$REINDIFFUSE_CLIP`.
pub fn load_encoder(spec: &str, device: Device) -> anyhow::Result<Box<dyn TextEncoder>> {
    let (kind, dir) = match spec.split_once(':') {
        Some((k, d)) => (k, Some(PathBuf::from(d))),
        None => (spec, None),
    };
    match kind {
        "minilm" => Ok(Box::new(MiniLm::load(
            dir.unwrap_or_else(default_minilm_dir),
            device,
        )?)),
        "minilm-tokens" => Ok(Box::new(MiniLmTokens::load(
            dir.unwrap_or_else(default_minilm_dir),
            device,
        )?)),
        "clip" => {
            let dir = match dir.or_else(|| std::env::var_os("REINDIFFUSE_CLIP").map(PathBuf::from)) {
                Some(d) => d,
                None => anyhow::bail!(
                    "the CLIP text encoder needs a folder: use clip:DIR or set REINDIFFUSE_CLIP to a \
                     Hugging Face openai/clip-vit-base-patch32 download"
                ),
            };
            Ok(Box::new(ClipText::load(dir, device)?))
        }
        other => {
            anyhow::bail!("unknown text encoder {other:?} (expected minilm, minilm-tokens or clip)")
        }
    }
}
