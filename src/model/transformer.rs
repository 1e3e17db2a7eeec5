//! Post-norm transformer encoder with PyTorch `nn.TransformerEncoderLayer` semantics
//! (`norm_first=False`, `batch_first=False` in the reference, batch-first here: every op is per
//! token or per sequence, so only the layout differs). Parameter names follow the PyTorch state dict:
//! `self_attn.in_proj_weight`, `self_attn.in_proj_bias`, `self_attn.out_proj`, `linear1`, `linear2`,
//! `norm1`, `norm2`.
use super::layers::dropout;
use tch::{nn, nn::Module, Tensor};

/// `nn.MultiheadAttention` with packed `in_proj` weights.
#[derive(Debug)]
pub struct MultiheadAttention {
    in_proj_weight: Tensor,
    in_proj_bias: Tensor,
    out_proj: nn::Linear,
    num_heads: i64,
    dropout: f64,
}

impl MultiheadAttention {
    /// PyTorch initialisation: xavier-uniform `in_proj_weight`, zero biases. `dropout` applies to
    /// the attention weights in training (0 lets libtorch use its fused attention kernel).
    pub fn new(vs: nn::Path, d: i64, num_heads: i64, dropout: f64) -> Self {
        let bound = (6.0 / (d + 3 * d) as f64).sqrt();
        let in_proj_weight = vs.var(
            "in_proj_weight",
            &[3 * d, d],
            nn::Init::Uniform {
                lo: -bound,
                up: bound,
            },
        );
        let in_proj_bias = vs.zeros("in_proj_bias", &[3 * d]);
        let out_proj = nn::linear(
            vs.sub("out_proj"),
            d,
            d,
            nn::LinearConfig {
                bs_init: Some(nn::Init::Const(0.0)),
                ..Default::default()
            },
        );
        MultiheadAttention {
            in_proj_weight,
            in_proj_bias,
            out_proj,
            num_heads,
            dropout,
        }
    }

    /// Self-attention over `x` [B, S, d]; `keep` [B, S] bool marks tokens that may be attended to
    /// (the complement of PyTorch's `key_padding_mask`).
    pub fn forward(&self, x: &Tensor, keep: Option<&Tensor>, train: bool) -> Tensor {
        let (b, s, d) = x.size3().unwrap();
        let h = self.num_heads;
        let qkv = x.linear(&self.in_proj_weight, Some(&self.in_proj_bias)); // [B, S, 3d]
                                                                            // [B, S, 3, H, hd] -> [3, B, H, S, hd]
        let qkv = qkv.view([b, s, 3, h, d / h]).permute([2, 0, 3, 1, 4]);
        let (q, k, v) = (qkv.get(0), qkv.get(1), qkv.get(2));
        let mask = keep.map(|m| m.view([b, 1, 1, s]));
        let p = if train { self.dropout } else { 0.0 };
        let o = Tensor::scaled_dot_product_attention(&q, &k, &v, mask, p, false, None, false);
        let o = o.transpose(1, 2).reshape([b, s, d]);
        self.out_proj.forward(&o)
    }
}

/// One post-norm encoder layer: `x = norm1(x + drop(attn(x)))`, `x = norm2(x + drop(ff(x)))`
/// with `ff = linear2(drop(gelu(linear1(x))))`.
#[derive(Debug)]
pub struct EncoderLayer {
    self_attn: MultiheadAttention,
    linear1: nn::Linear,
    linear2: nn::Linear,
    norm1: nn::LayerNorm,
    norm2: nn::LayerNorm,
    dropout: f64,
}

impl EncoderLayer {
    /// Registers one layer's parameters under `vs` (e.g. `seqTransEncoder.layers.3`); `dropout`
    /// is that of the residual branches and the feed-forward block, `attention_dropout` that of
    /// the attention weights.
    pub fn new(
        vs: nn::Path,
        d: i64,
        num_heads: i64,
        ff: i64,
        dropout: f64,
        attention_dropout: f64,
    ) -> Self {
        let ln = nn::LayerNormConfig {
            eps: 1e-5,
            ..Default::default()
        };
        EncoderLayer {
            self_attn: MultiheadAttention::new(
                vs.sub("self_attn"),
                d,
                num_heads,
                attention_dropout,
            ),
            linear1: nn::linear(vs.sub("linear1"), d, ff, Default::default()),
            linear2: nn::linear(vs.sub("linear2"), ff, d, Default::default()),
            norm1: nn::layer_norm(vs.sub("norm1"), vec![d], ln),
            norm2: nn::layer_norm(vs.sub("norm2"), vec![d], ln),
            dropout,
        }
    }

    /// `x` [B, S, d] -> [B, S, d].
    pub fn forward(&self, x: &Tensor, keep: Option<&Tensor>, train: bool) -> Tensor {
        let a = dropout(&self.self_attn.forward(x, keep, train), self.dropout, train);
        let x = self.norm1.forward(&(x + a));
        let f = dropout(&self.linear1.forward(&x).gelu("none"), self.dropout, train);
        let f = dropout(&self.linear2.forward(&f), self.dropout, train);
        self.norm2.forward(&(x + f))
    }
}

/// `nn.TransformerEncoder`: a stack of [`EncoderLayer`]s under `layers.N` (no final norm).
#[derive(Debug)]
pub struct TransformerEncoder {
    layers: Vec<EncoderLayer>,
}

impl TransformerEncoder {
    /// Registers `layers.0 .. layers.{n-1}` under `vs` (dropouts as in [`EncoderLayer::new`]).
    pub fn new(
        vs: nn::Path,
        n: i64,
        d: i64,
        num_heads: i64,
        ff: i64,
        dropout: f64,
        attention_dropout: f64,
    ) -> Self {
        let l = vs.sub("layers");
        let layers = (0..n)
            .map(|i| EncoderLayer::new(l.sub(i), d, num_heads, ff, dropout, attention_dropout))
            .collect();
        TransformerEncoder { layers }
    }

    /// Runs every layer.
    pub fn forward(&self, x: &Tensor, keep: Option<&Tensor>, train: bool) -> Tensor {
        let mut x = self.layers[0].forward(x, keep, train);
        for l in &self.layers[1..] {
            x = l.forward(&x, keep, train);
        }
        x
    }
}
