//! The MDM `trans_enc` network (MDM `model/mdm.py`, `MDM.forward`).
use super::layers::{PositionalEncoding, TimestepEmbedder};
use super::transformer::TransformerEncoder;
use super::Config;
use tch::{nn, nn::Module, Kind, Tensor};

/// The MDM denoiser: predicts x0 from `x_t`, the timestep and a text embedding.
///
/// Token sequence: `[t_emb + embed_text(text), poseEmbedding(x_1..x_T)] + pe`, through the post-norm
/// encoder; the first output token is dropped and the rest go through `poseFinal`. With
/// `text_queries` Q > 0 (not in MDM) the text is token features: `text_pool` scores each token for
/// each of Q learned queries, the softmax over the caption's tokens pools them, and `embed_text`
/// of the Q pooled vectors become Q tokens after `t_emb`: `[t_emb, text_1..text_Q, x_1..x_T]`.
#[derive(Debug)]
pub struct MdmNet {
    cfg: Config,
    pose_embedding: nn::Linear,
    sequence_pos_encoder: PositionalEncoding,
    embed_timestep: TimestepEmbedder,
    embed_text: nn::Linear,
    text_pool: Option<nn::Linear>,
    seq_trans_encoder: TransformerEncoder,
    pose_final: nn::Linear,
}

impl MdmNet {
    /// Registers every parameter under the reference names (`input_process.poseEmbedding`,
    /// `sequence_pos_encoder.pe`, `embed_timestep.*`, `embed_text`, `seqTransEncoder.layers.N.*`,
    /// `output_process.poseFinal`).
    pub fn new(vs: &nn::Path, cfg: &Config) -> anyhow::Result<Self> {
        cfg.validate()?;
        let d = cfg.latent_dim;
        let f = cfg.input_feats();
        Ok(MdmNet {
            cfg: cfg.clone(),
            pose_embedding: nn::linear(
                vs / "input_process" / "poseEmbedding",
                f,
                d,
                Default::default(),
            ),
            sequence_pos_encoder: PositionalEncoding::new(
                vs / "sequence_pos_encoder",
                d,
                cfg.max_len,
                cfg.dropout,
            ),
            embed_timestep: TimestepEmbedder::new(vs / "embed_timestep", d, cfg.max_len),
            embed_text: nn::linear(
                vs / "embed_text",
                cfg.text_token_dim(),
                d,
                Default::default(),
            ),
            text_pool: (cfg.text_queries > 0).then(|| {
                nn::linear(
                    vs / "text_pool",
                    cfg.text_token_dim(),
                    cfg.text_queries,
                    Default::default(),
                )
            }),
            seq_trans_encoder: TransformerEncoder::new(
                vs / "seqTransEncoder",
                cfg.num_layers,
                d,
                cfg.num_heads,
                cfg.ff_size,
                cfg.dropout,
                cfg.attention_dropout,
            ),
            pose_final: nn::linear(
                vs / "output_process" / "poseFinal",
                d,
                f,
                Default::default(),
            ),
        })
    }

    /// The architecture.
    pub fn config(&self) -> &Config {
        &self.cfg
    }

    /// Sets the sampling default [`Config::guidance_param`] (not part of the network).
    pub fn set_guidance_param(&mut self, guidance: f64) {
        self.cfg.guidance_param = guidance;
    }

    /// Per-sample text keep factors for classifier-free training: 0 with probability
    /// `cond_mask_prob`, else 1 (MDM `mask_cond` in training mode). `[B]` float.
    pub fn random_cond_keep(&self, batch: i64, device: tch::Device) -> Tensor {
        Tensor::full(
            [batch],
            1.0 - self.cfg.cond_mask_prob,
            (Kind::Float, device),
        )
        .bernoulli()
    }

    /// Batch-first forward. `x` `[B, T, F]` (normalised features at step t), `timesteps` `[B]`
    /// int64, `text` `[B, text_dim]` (or the reference's `[1, B, text_dim]`), `cond_keep` `[B]`
    /// multiplies the text embedding (0 = unconditioned, MDM `mask_cond`; `None` keeps it),
    /// `frame_mask` `[B, T]` bool true on real frames (used for attention only when
    /// `config.mask_frames`). Returns x0 `[B, T, F]`.
    pub fn forward_btf(
        &self,
        x: &Tensor,
        timesteps: &Tensor,
        text: &Tensor,
        cond_keep: Option<&Tensor>,
        frame_mask: Option<&Tensor>,
        train: bool,
    ) -> Tensor {
        let (b, _t, _f) = x.size3().expect("x must be [B, T, F]");
        let text = if text.dim() == 3 {
            text.squeeze_dim(0)
        } else {
            text.shallow_clone()
        };
        let text = match cond_keep {
            Some(k) => {
                let k = k.to_kind(text.kind()).view([b, 1]);
                text * k
            }
            None => text,
        };
        let t_emb = self.embed_timestep.forward(timesteps); // [B, d]
        let xs = self.pose_embedding.forward(x); // [B, T, d]
        let (seq, prefix) = match &self.text_pool {
            None => (
                Tensor::cat(
                    &[(t_emb + self.embed_text.forward(&text)).unsqueeze(1), xs],
                    1,
                ),
                1,
            ),
            Some(pool) => {
                let tokens = self.pooled_text_tokens(pool, &text, b); // [B, Q, d]
                (
                    Tensor::cat(&[t_emb.unsqueeze(1), tokens, xs], 1),
                    1 + self.cfg.text_queries,
                )
            }
        };
        let seq = self.sequence_pos_encoder.forward_bsd(&seq, train);
        let keep = match (self.cfg.mask_frames, frame_mask) {
            // No padding at all: the unmasked attention is identical and takes the fused kernel.
            (true, Some(m)) if m.to_kind(Kind::Bool).all().int64_value(&[]) == 1 => None,
            (true, Some(m)) => {
                let first = Tensor::ones([b, prefix], (Kind::Bool, m.device()));
                Some(Tensor::cat(&[first, m.to_kind(Kind::Bool)], 1))
            }
            _ => None,
        };
        let out = self.seq_trans_encoder.forward(&seq, keep.as_ref(), train);
        let s = out.size()[1];
        self.pose_final.forward(&out.narrow(1, prefix, s - prefix))
    }

    /// The Q text tokens of a `[B, text_tokens * w]` token-feature vector (zero slots are padding;
    /// an all-zero text, the unconditioned branch, pools to zero): per query a softmax over the
    /// caption's tokens, then `embed_text` of the pooled features. `[B, Q, d]`.
    fn pooled_text_tokens(&self, pool: &nn::Linear, text: &Tensor, b: i64) -> Tensor {
        let tokens = text.view([b, self.cfg.text_tokens, self.cfg.text_token_dim()]);
        let valid = tokens.abs().sum_dim_intlist(-1, true, Kind::Float).gt(0.0); // [B, N, 1]
        let scores = pool
            .forward(&tokens)
            .masked_fill(&valid.logical_not(), -1e9); // [B, N, Q]
        let weights = scores.softmax(1, Kind::Float) * valid.to_kind(Kind::Float);
        self.embed_text
            .forward(&weights.transpose(1, 2).matmul(&tokens))
    }

    /// Reference-layout forward: `x` [B, njoints, nfeats, T] -> [B, njoints, nfeats, T]; `uncond`
    /// zeroes the text embedding (MDM `y['uncond']`).
    pub fn forward(
        &self,
        x: &Tensor,
        timesteps: &Tensor,
        text: &Tensor,
        uncond: bool,
        frame_mask: Option<&Tensor>,
        train: bool,
    ) -> Tensor {
        let (b, j, nf, t) = x.size4().expect("x must be [B, njoints, nfeats, T]");
        let xb = x.permute([0, 3, 1, 2]).reshape([b, t, j * nf]);
        let keep = if uncond {
            Some(Tensor::zeros([b], (Kind::Float, x.device())))
        } else {
            None
        };
        let out = self.forward_btf(&xb, timesteps, text, keep.as_ref(), frame_mask, train);
        out.reshape([b, t, j, nf]).permute([0, 2, 3, 1])
    }

    /// Classifier-free guided x0 in eval mode (MDM `ClassifierFreeSampleModel`): the conditioned and
    /// unconditioned passes run as ONE batch of 2B, then `uncond + s * (cond - uncond)`.
    /// `x` [B, T, F]; `guidance` s (1.0 = conditioned only, computed without the extra batch).
    pub fn forward_cfg_btf(
        &self,
        x: &Tensor,
        timesteps: &Tensor,
        text: &Tensor,
        guidance: f64,
        frame_mask: Option<&Tensor>,
    ) -> Tensor {
        let text = if text.dim() == 3 {
            text.squeeze_dim(0)
        } else {
            text.shallow_clone()
        };
        if (guidance - 1.0).abs() < 1e-12 {
            return self.forward_btf(x, timesteps, &text, None, frame_mask, false);
        }
        let (cond, uncond) = self.forward_cond_uncond_btf(x, timesteps, &text, frame_mask);
        &uncond + (cond - &uncond) * guidance
    }

    /// The conditioned and the unconditioned x0 of the same input, as one `2B` batch (the two
    /// branches of classifier-free guidance; differentiable, no dropout).
    pub fn forward_cond_uncond_btf(
        &self,
        x: &Tensor,
        timesteps: &Tensor,
        text: &Tensor,
        frame_mask: Option<&Tensor>,
    ) -> (Tensor, Tensor) {
        let text = if text.dim() == 3 {
            text.squeeze_dim(0)
        } else {
            text.shallow_clone()
        };
        let b = x.size()[0];
        let x2 = Tensor::cat(&[x, x], 0);
        let t2 = Tensor::cat(&[timesteps, timesteps], 0);
        let text2 = Tensor::cat(&[&text, &text.zeros_like()], 0);
        let m2 = frame_mask.map(|m| Tensor::cat(&[m, m], 0));
        let out = self.forward_btf(&x2, &t2, &text2, None, m2.as_ref(), false);
        (out.narrow(0, 0, b), out.narrow(0, b, b))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn token_config() -> Config {
        Config {
            latent_dim: 16,
            ff_size: 32,
            num_layers: 1,
            text_dim: 4 * 8,
            text_tokens: 4,
            text_queries: 2,
            dropout: 0.0,
            njoints: 6,
            ..Config::small()
        }
    }

    #[test]
    fn token_queries_pool_the_real_tokens_and_see_each_word() {
        tch::manual_seed(0);
        let vs = nn::VarStore::new(tch::Device::Cpu);
        let cfg = token_config();
        let net = MdmNet::new(&vs.root(), &cfg).unwrap();
        let names: Vec<String> = vs.variables().keys().cloned().collect();
        assert!(names.contains(&"text_pool.weight".to_string()), "{names:?}");
        assert_eq!(vs.variables()["embed_text.weight"].size(), [16, 8]);

        let x = Tensor::randn([1, 5, 6], (Kind::Float, tch::Device::Cpu));
        let t = Tensor::from_slice(&[3i64]);
        let (a, b, c) = (
            Tensor::randn([8], (Kind::Float, tch::Device::Cpu)),
            Tensor::randn([8], (Kind::Float, tch::Device::Cpu)),
            Tensor::randn([8], (Kind::Float, tch::Device::Cpu)),
        );
        let z = Tensor::zeros([8], (Kind::Float, tch::Device::Cpu));
        let text = |toks: &[&Tensor]| Tensor::cat(toks, 0).view([1, 32]);
        let run = |txt: &Tensor| net.forward_btf(&x, &t, txt, None, None, false);
        let ab = run(&text(&[&a, &b, &z, &z]));
        // Pooling is a softmax over the caption's tokens: order and padding slots do not matter.
        assert!(ab.allclose(&run(&text(&[&z, &b, &z, &a])), 1e-5, 1e-5, false));
        // One word changed changes the motion; the zeroed (unconditioned) text is its own input.
        assert!(!ab.allclose(&run(&text(&[&a, &c, &z, &z])), 1e-3, 1e-3, false));
        let keep0 = Tensor::zeros([1], (Kind::Float, tch::Device::Cpu));
        let unc = net.forward_btf(&x, &t, &text(&[&a, &b, &z, &z]), Some(&keep0), None, false);
        assert!(unc.allclose(
            &run(&Tensor::zeros([1, 32], (Kind::Float, tch::Device::Cpu))),
            1e-6,
            1e-6,
            false
        ));
        assert!(unc.isfinite().all().int64_value(&[]) == 1);
    }
}
