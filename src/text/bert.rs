//! all-MiniLM-L6-v2: a 6-layer BERT (Hugging Face `BertModel` layout and names), mean pooling over
//! the attention mask, then L2 normalisation (sentence-transformers `Pooling` + `Normalize`); or
//! its per-token features ([`MiniLmTokens`]) for a model that pools them itself.
use super::TextEncoder;
use anyhow::Context;
use serde::Deserialize;
use std::path::Path;
use tch::{nn, nn::Module, Device, Kind, Tensor};
use tokenizers::{PaddingParams, PaddingStrategy, Tokenizer, TruncationParams};

/// The BERT sizes of `config.json`.
#[derive(Debug, Clone, Deserialize)]
pub struct BertConfig {
    /// Vocabulary size.
    pub vocab_size: i64,
    /// Width.
    pub hidden_size: i64,
    /// Encoder layers.
    pub num_hidden_layers: i64,
    /// Heads per layer.
    pub num_attention_heads: i64,
    /// Feed-forward width.
    pub intermediate_size: i64,
    /// Position table length.
    pub max_position_embeddings: i64,
    /// Segment vocabulary.
    pub type_vocab_size: i64,
    /// LayerNorm epsilon.
    #[serde(default = "default_eps")]
    pub layer_norm_eps: f64,
}

fn default_eps() -> f64 {
    1e-12
}

/// Sentence-transformers' `max_seq_length` for all-MiniLM-L6-v2.
pub const MAX_SEQ_LEN: usize = 256;

#[derive(Debug)]
struct Layer {
    q: nn::Linear,
    k: nn::Linear,
    v: nn::Linear,
    attn_out: nn::Linear,
    attn_ln: nn::LayerNorm,
    inter: nn::Linear,
    out: nn::Linear,
    out_ln: nn::LayerNorm,
    heads: i64,
}

impl Layer {
    fn new(vs: nn::Path, c: &BertConfig) -> Self {
        let h = c.hidden_size;
        let ln = nn::LayerNormConfig {
            eps: c.layer_norm_eps,
            ..Default::default()
        };
        let a = vs.sub("attention");
        Layer {
            q: nn::linear(a.sub("self").sub("query"), h, h, Default::default()),
            k: nn::linear(a.sub("self").sub("key"), h, h, Default::default()),
            v: nn::linear(a.sub("self").sub("value"), h, h, Default::default()),
            attn_out: nn::linear(a.sub("output").sub("dense"), h, h, Default::default()),
            attn_ln: nn::layer_norm(a.sub("output").sub("LayerNorm"), vec![h], ln),
            inter: nn::linear(
                vs.sub("intermediate").sub("dense"),
                h,
                c.intermediate_size,
                Default::default(),
            ),
            out: nn::linear(
                vs.sub("output").sub("dense"),
                c.intermediate_size,
                h,
                Default::default(),
            ),
            out_ln: nn::layer_norm(vs.sub("output").sub("LayerNorm"), vec![h], ln),
            heads: c.num_attention_heads,
        }
    }

    fn forward(&self, x: &Tensor, keep: &Tensor) -> Tensor {
        let (b, s, d) = x.size3().unwrap();
        let split = |t: Tensor| t.view([b, s, self.heads, d / self.heads]).transpose(1, 2);
        let q = split(self.q.forward(x));
        let k = split(self.k.forward(x));
        let v = split(self.v.forward(x));
        let a =
            Tensor::scaled_dot_product_attention(&q, &k, &v, Some(keep), 0.0, false, None, false);
        let a = self.attn_out.forward(&a.transpose(1, 2).reshape([b, s, d]));
        let x = self.attn_ln.forward(&(a + x));
        let f = self.out.forward(&self.inter.forward(&x).gelu("none"));
        self.out_ln.forward(&(f + x))
    }
}

/// all-MiniLM-L6-v2 sentence encoder (frozen, eval mode).
pub struct MiniLm {
    _vs: nn::VarStore,
    tokenizer: Tokenizer,
    word: nn::Embedding,
    pos: nn::Embedding,
    typ: nn::Embedding,
    ln: nn::LayerNorm,
    layers: Vec<Layer>,
    dim: i64,
    device: Device,
}

impl MiniLm {
    /// Loads `dir/{config.json, tokenizer.json, model.safetensors}`.
    pub fn load(dir: impl AsRef<Path>, device: Device) -> anyhow::Result<Self> {
        let dir = dir.as_ref();
        let cfg_path = dir.join("config.json");
        let c: BertConfig = serde_json::from_str(
            &std::fs::read_to_string(&cfg_path).with_context(|| {
                format!("reading {} (MiniLM not installed? run scripts/setup.sh or set REINDIFFUSE_MINILM)", cfg_path.display())
            })?,
        )
        .with_context(|| format!("parsing {}", cfg_path.display()))?;
        let tok_path = dir.join("tokenizer.json");
        let mut tokenizer = Tokenizer::from_file(&tok_path)
            .map_err(|e| anyhow::anyhow!("loading tokenizer {}: {e}", tok_path.display()))?;
        tokenizer
            .with_truncation(Some(TruncationParams {
                max_length: MAX_SEQ_LEN,
                ..Default::default()
            }))
            .map_err(|e| anyhow::anyhow!("{e}"))?;
        tokenizer.with_padding(Some(PaddingParams {
            strategy: PaddingStrategy::BatchLongest,
            ..Default::default()
        }));
        let mut vs = nn::VarStore::new(device);
        let root = vs.root();
        let h = c.hidden_size;
        let e = root.sub("embeddings");
        let ec = Default::default;
        let word = nn::embedding(e.sub("word_embeddings"), c.vocab_size, h, ec());
        let pos = nn::embedding(
            e.sub("position_embeddings"),
            c.max_position_embeddings,
            h,
            ec(),
        );
        let typ = nn::embedding(e.sub("token_type_embeddings"), c.type_vocab_size, h, ec());
        let ln = nn::layer_norm(
            e.sub("LayerNorm"),
            vec![h],
            nn::LayerNormConfig {
                eps: c.layer_norm_eps,
                ..Default::default()
            },
        );
        let l = root.sub("encoder").sub("layer");
        let layers = (0..c.num_hidden_layers)
            .map(|i| Layer::new(l.sub(i), &c))
            .collect();
        let w = dir.join("model.safetensors");
        vs.load(&w)
            .with_context(|| format!("loading MiniLM weights {}", w.display()))?;
        vs.freeze();
        Ok(MiniLm {
            _vs: vs,
            tokenizer,
            word,
            pos,
            typ,
            ln,
            layers,
            dim: h,
            device,
        })
    }

    /// Token ids and attention mask, `[B, S]` int64 each (padded to the longest text).
    pub fn tokenize(&self, texts: &[&str]) -> anyhow::Result<(Tensor, Tensor)> {
        let enc = self
            .tokenizer
            .encode_batch(texts.to_vec(), true)
            .map_err(|e| anyhow::anyhow!("tokenizing: {e}"))?;
        let s = enc.first().map(|e| e.get_ids().len()).unwrap_or(0) as i64;
        let ids: Vec<i64> = enc
            .iter()
            .flat_map(|e| e.get_ids().iter().map(|&i| i as i64))
            .collect();
        let mask: Vec<i64> = enc
            .iter()
            .flat_map(|e| e.get_attention_mask().iter().map(|&i| i as i64))
            .collect();
        let b = texts.len() as i64;
        Ok((
            Tensor::from_slice(&ids).view([b, s]),
            Tensor::from_slice(&mask).view([b, s]),
        ))
    }

    /// Last hidden state `[B, S, H]` for token ids and mask.
    pub fn hidden(&self, ids: &Tensor, mask: &Tensor) -> Tensor {
        let (b, s) = ids.size2().unwrap();
        let ids = ids.to_device(self.device);
        let positions = Tensor::arange(s, (Kind::Int64, self.device)).unsqueeze(0);
        let types = ids.zeros_like();
        let mut x = self.ln.forward(
            &(self.word.forward(&ids) + self.pos.forward(&positions) + self.typ.forward(&types)),
        );
        let keep = mask
            .to_device(self.device)
            .to_kind(Kind::Bool)
            .view([b, 1, 1, s]);
        for l in &self.layers {
            x = l.forward(&x, &keep);
        }
        x
    }
}

impl TextEncoder for MiniLm {
    fn encode(&self, texts: &[&str]) -> anyhow::Result<Tensor> {
        anyhow::ensure!(!texts.is_empty(), "no texts to encode");
        let (ids, mask) = self.tokenize(texts)?;
        Ok(tch::no_grad(|| {
            let h = self.hidden(&ids, &mask);
            let m = mask
                .to_device(self.device)
                .to_kind(Kind::Float)
                .unsqueeze(-1);
            let pooled = (h * &m).sum_dim_intlist(1, false, Kind::Float)
                / m.sum_dim_intlist(1, false, Kind::Float).clamp_min(1e-9);
            let norm = pooled.norm_scalaropt_dim(2.0, [1], true).clamp_min(1e-12);
            pooled / norm
        }))
    }
    fn dim(&self) -> i64 {
        self.dim
    }
    fn name(&self) -> &str {
        "minilm"
    }
}

/// Token slots of [`MiniLmTokens`]: the longest corpus caption is ~30 word pieces with
/// `[CLS]` and `[SEP]`; longer texts are cut.
pub const TOKEN_SLOTS: i64 = 32;

/// MiniLM's last hidden state per token, each L2-normalised, in [`TOKEN_SLOTS`] slots of 384
/// flattened to one `[B, 32 * 384]` vector (unused slots zero). Mean pooling puts captions that
/// differ only in "left" / "right" at cosine 0.97-0.98, closer than most paraphrases
/// (docs/text.md); the token of the side word keeps it apart, for a model that learns where to
/// look (`model::Config::text_queries`).
pub struct MiniLmTokens {
    inner: MiniLm,
}

impl MiniLmTokens {
    /// Loads MiniLM from `dir` (see [`MiniLm::load`]).
    pub fn load(dir: impl AsRef<Path>, device: Device) -> anyhow::Result<Self> {
        Ok(MiniLmTokens {
            inner: MiniLm::load(dir, device)?,
        })
    }
}

impl TextEncoder for MiniLmTokens {
    fn encode(&self, texts: &[&str]) -> anyhow::Result<Tensor> {
        anyhow::ensure!(!texts.is_empty(), "no texts to encode");
        let (ids, mask) = self.inner.tokenize(texts)?;
        let (b, s) = ids.size2()?;
        let n = s.min(TOKEN_SLOTS);
        Ok(tch::no_grad(|| {
            let h = self.inner.hidden(&ids, &mask).narrow(1, 0, n);
            let m = mask
                .to_device(self.inner.device)
                .narrow(1, 0, n)
                .to_kind(Kind::Float)
                .unsqueeze(-1);
            let h = &h / h.norm_scalaropt_dim(2.0, [2], true).clamp_min(1e-12) * m;
            let h = if n < TOKEN_SLOTS {
                h.constant_pad_nd([0, 0, 0, TOKEN_SLOTS - n])
            } else {
                h
            };
            h.reshape([b, TOKEN_SLOTS * self.inner.dim])
        }))
    }
    fn dim(&self) -> i64 {
        TOKEN_SLOTS * self.inner.dim
    }
    fn name(&self) -> &str {
        "minilm-tokens"
    }
}
