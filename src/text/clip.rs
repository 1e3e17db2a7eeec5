//! CLIP ViT-B/32 text tower in the Hugging Face `CLIPModel` layout (`text_model.*`,
//! `text_projection`), tokenised the way the official MDM does (`MDM.encode_text`): at most 20 BPE
//! tokens between `<|startoftext|>` and `<|endoftext|>` (context 22), zero-padded to 77, a causal
//! pre-norm transformer with quick-GELU, the final LayerNorm, the EOT token's state, then the
//! projection to 512.
//!
//! It cannot be checked against the real weights here (they are not available offline): the tests
//! check shapes, masking, truncation and tokenisation on a small random config.
use super::TextEncoder;
use anyhow::Context;
use serde::Deserialize;
use std::path::Path;
use tch::{nn, nn::Module, Device, Kind, Tensor};
use tokenizers::Tokenizer;

/// OpenAI CLIP's context length.
pub const CONTEXT_LENGTH: usize = 77;
/// MDM's truncation for HumanML3D/KIT: 20 text tokens (`max_text_len = 20`).
pub const MDM_MAX_TEXT_TOKENS: usize = 20;
/// Start-of-text token string.
pub const SOT: &str = "<|startoftext|>";
/// End-of-text token string.
pub const EOT: &str = "<|endoftext|>";

/// `text_config` of the Hugging Face CLIP `config.json`, plus the top-level `projection_dim`.
#[derive(Debug, Clone, Deserialize)]
pub struct ClipTextConfig {
    /// BPE vocabulary size (49408).
    pub vocab_size: i64,
    /// Width (512).
    pub hidden_size: i64,
    /// MLP width (2048).
    pub intermediate_size: i64,
    /// Heads (8).
    pub num_attention_heads: i64,
    /// Layers (12).
    pub num_hidden_layers: i64,
    /// Position table (77).
    pub max_position_embeddings: i64,
    /// LayerNorm epsilon.
    #[serde(default = "eps")]
    pub layer_norm_eps: f64,
    /// Output width (512); read from the top level of `config.json` when not in `text_config`.
    #[serde(default)]
    pub projection_dim: Option<i64>,
}

fn eps() -> f64 {
    1e-5
}

#[derive(Deserialize)]
struct HfConfig {
    text_config: ClipTextConfig,
    projection_dim: Option<i64>,
}

#[derive(Debug)]
struct Layer {
    ln1: nn::LayerNorm,
    q: nn::Linear,
    k: nn::Linear,
    v: nn::Linear,
    o: nn::Linear,
    ln2: nn::LayerNorm,
    fc1: nn::Linear,
    fc2: nn::Linear,
    heads: i64,
}

fn quick_gelu(x: &Tensor) -> Tensor {
    x * (x * 1.702).sigmoid()
}

impl Layer {
    fn new(vs: nn::Path, c: &ClipTextConfig) -> Self {
        let h = c.hidden_size;
        let ln = nn::LayerNormConfig {
            eps: c.layer_norm_eps,
            ..Default::default()
        };
        let a = vs.sub("self_attn");
        Layer {
            ln1: nn::layer_norm(vs.sub("layer_norm1"), vec![h], ln),
            q: nn::linear(a.sub("q_proj"), h, h, Default::default()),
            k: nn::linear(a.sub("k_proj"), h, h, Default::default()),
            v: nn::linear(a.sub("v_proj"), h, h, Default::default()),
            o: nn::linear(a.sub("out_proj"), h, h, Default::default()),
            ln2: nn::layer_norm(vs.sub("layer_norm2"), vec![h], ln),
            fc1: nn::linear(
                vs.sub("mlp").sub("fc1"),
                h,
                c.intermediate_size,
                Default::default(),
            ),
            fc2: nn::linear(
                vs.sub("mlp").sub("fc2"),
                c.intermediate_size,
                h,
                Default::default(),
            ),
            heads: c.num_attention_heads,
        }
    }

    fn forward(&self, x: &Tensor) -> Tensor {
        let (b, s, d) = x.size3().unwrap();
        let y = self.ln1.forward(x);
        let split = |t: Tensor| t.view([b, s, self.heads, d / self.heads]).transpose(1, 2);
        let (q, k, v) = (
            split(self.q.forward(&y)),
            split(self.k.forward(&y)),
            split(self.v.forward(&y)),
        );
        let a = Tensor::scaled_dot_product_attention(
            &q,
            &k,
            &v,
            None::<Tensor>,
            0.0,
            true,
            None,
            false,
        );
        let x = x + self.o.forward(&a.transpose(1, 2).reshape([b, s, d]));
        let y = self
            .fc2
            .forward(&quick_gelu(&self.fc1.forward(&self.ln2.forward(&x))));
        x + y
    }
}

/// The frozen CLIP text encoder.
pub struct ClipText {
    _vs: nn::VarStore,
    tokenizer: Tokenizer,
    sot: i64,
    eot: i64,
    tok_emb: nn::Embedding,
    pos_emb: nn::Embedding,
    layers: Vec<Layer>,
    final_ln: nn::LayerNorm,
    proj: nn::Linear,
    max_text_tokens: usize,
    context: usize,
    out_dim: i64,
    device: Device,
}

impl ClipText {
    /// Builds the tower with the given config under a fresh `VarStore` (random weights).
    fn build(c: &ClipTextConfig, tokenizer: Tokenizer, device: Device) -> anyhow::Result<Self> {
        let sot = tokenizer
            .token_to_id(SOT)
            .context("tokenizer has no <|startoftext|> token")? as i64;
        let eot = tokenizer
            .token_to_id(EOT)
            .context("tokenizer has no <|endoftext|> token")? as i64;
        let vs = nn::VarStore::new(device);
        let root = vs.root();
        let tm = root.sub("text_model");
        let h = c.hidden_size;
        let e = tm.sub("embeddings");
        let tok_emb = nn::embedding(
            e.sub("token_embedding"),
            c.vocab_size,
            h,
            Default::default(),
        );
        let pos_emb = nn::embedding(
            e.sub("position_embedding"),
            c.max_position_embeddings,
            h,
            Default::default(),
        );
        let l = tm.sub("encoder").sub("layers");
        let layers = (0..c.num_hidden_layers)
            .map(|i| Layer::new(l.sub(i), c))
            .collect();
        let final_ln = nn::layer_norm(
            tm.sub("final_layer_norm"),
            vec![h],
            nn::LayerNormConfig {
                eps: c.layer_norm_eps,
                ..Default::default()
            },
        );
        let out_dim = c.projection_dim.unwrap_or(h);
        let proj = nn::linear(
            root.sub("text_projection"),
            h,
            out_dim,
            nn::LinearConfig {
                bias: false,
                ..Default::default()
            },
        );
        let context = (c.max_position_embeddings as usize).min(CONTEXT_LENGTH);
        anyhow::ensure!(
            context >= MDM_MAX_TEXT_TOKENS + 2,
            "CLIP context {context} shorter than MDM's 22"
        );
        Ok(ClipText {
            _vs: vs,
            tokenizer,
            sot,
            eot,
            tok_emb,
            pos_emb,
            layers,
            final_ln,
            proj,
            max_text_tokens: MDM_MAX_TEXT_TOKENS,
            context,
            out_dim,
            device,
        })
    }

    /// Loads a Hugging Face `openai/clip-vit-base-patch32` folder: `config.json`, `tokenizer.json`,
    /// `model.safetensors` (the vision tower in it is ignored).
    pub fn load(dir: impl AsRef<Path>, device: Device) -> anyhow::Result<Self> {
        let dir = dir.as_ref();
        let cp = dir.join("config.json");
        let text = std::fs::read_to_string(&cp)
            .with_context(|| format!("reading CLIP config {}", cp.display()))?;
        let hf: HfConfig = serde_json::from_str(&text)
            .with_context(|| format!("parsing {} (needs text_config)", cp.display()))?;
        let mut c = hf.text_config;
        c.projection_dim = c.projection_dim.or(hf.projection_dim);
        let tp = dir.join("tokenizer.json");
        let tokenizer = Tokenizer::from_file(&tp)
            .map_err(|e| anyhow::anyhow!("loading tokenizer {}: {e}", tp.display()))?;
        let mut m = Self::build(&c, tokenizer, device)?;
        let w = dir.join("model.safetensors");
        m._vs
            .load(&w)
            .with_context(|| format!("loading CLIP weights {}", w.display()))?;
        m._vs.freeze();
        Ok(m)
    }

    /// A randomly initialised tower (tests, and writing a small folder with [`ClipText::save_weights`]).
    pub fn random(
        c: &ClipTextConfig,
        tokenizer: Tokenizer,
        device: Device,
    ) -> anyhow::Result<Self> {
        Self::build(c, tokenizer, device)
    }

    /// Writes the weights as `model.safetensors` in the Hugging Face names.
    pub fn save_weights(&self, path: impl AsRef<Path>) -> anyhow::Result<()> {
        self._vs
            .save(path.as_ref())
            .with_context(|| format!("writing {}", path.as_ref().display()))
    }

    /// MDM tokenisation: `[B, 77]` int64, `sot, <=20 tokens, eot, 0...` (OpenAI `clip.tokenize` with
    /// `context_length=22, truncate=True`, then zero-padded to 77).
    pub fn tokenize(&self, texts: &[&str]) -> anyhow::Result<Tensor> {
        let mut rows = Vec::with_capacity(texts.len() * self.context);
        for t in texts {
            let enc = self
                .tokenizer
                .encode(*t, false)
                .map_err(|e| anyhow::anyhow!("tokenizing {t:?}: {e}"))?;
            let mut row = vec![self.sot];
            row.extend(
                enc.get_ids()
                    .iter()
                    .take(self.max_text_tokens)
                    .map(|&i| i as i64),
            );
            row.push(self.eot);
            row.resize(self.context, 0);
            rows.extend(row);
        }
        Ok(Tensor::from_slice(&rows).view([texts.len() as i64, self.context as i64]))
    }

    /// Projected EOT features for token rows `[B, S]`.
    pub fn forward_tokens(&self, ids: &Tensor) -> Tensor {
        let (b, s) = ids.size2().unwrap();
        let ids = ids.to_device(self.device);
        let pos = Tensor::arange(s, (Kind::Int64, self.device)).unsqueeze(0);
        let mut x = self.tok_emb.forward(&ids) + self.pos_emb.forward(&pos);
        for l in &self.layers {
            x = l.forward(&x);
        }
        let x = self.final_ln.forward(&x);
        // First EOT position of each row (OpenAI: `text.argmax(-1)`, EOT being the largest id).
        let eot_pos = ids.eq(self.eot).to_kind(Kind::Int64).argmax(-1, false);
        let rows = Tensor::arange(b, (Kind::Int64, self.device));
        let pooled = x.index(&[Some(rows), Some(eot_pos)]);
        self.proj.forward(&pooled)
    }
}

impl TextEncoder for ClipText {
    fn encode(&self, texts: &[&str]) -> anyhow::Result<Tensor> {
        anyhow::ensure!(!texts.is_empty(), "no texts to encode");
        let ids = self.tokenize(texts)?;
        Ok(tch::no_grad(|| self.forward_tokens(&ids)))
    }
    fn dim(&self) -> i64 {
        self.out_dim
    }
    fn name(&self) -> &str {
        "clip"
    }
}
