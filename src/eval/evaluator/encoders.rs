//! `TextEncoderBiGRUCo` and `MotionEncoderBiGRUCo` (T2M `networks/modules.py`): bidirectional
//! GRUs whose final states go through `output_net` (Linear, LayerNorm, LeakyReLU 0.2, Linear)
//! into the shared co-embedding space.
use super::layers::{leaky_relu, BiGru, LayerNorm, Linear};
use tch::{nn, nn::Init, Tensor};

/// `output_net = Sequential(Linear(2H, H), LayerNorm(H), LeakyReLU, Linear(H, out))`.
#[derive(Debug)]
struct OutputNet {
    l0: Linear,
    ln1: LayerNorm,
    l3: Linear,
}

impl OutputNet {
    fn new(p: nn::Path, hidden: i64, output: i64) -> Self {
        OutputNet {
            l0: Linear::new(&p / "0", 2 * hidden, hidden),
            ln1: LayerNorm::new(&p / "1", hidden),
            l3: Linear::new(&p / "3", hidden, output),
        }
    }
    fn forward(&self, x: &Tensor) -> Tensor {
        self.l3
            .forward(&leaky_relu(&self.ln1.forward(&self.l0.forward(x)), 0.2))
    }
}

/// The text side: word vectors plus a projection of the POS one-hots, through a BiGRU.
#[derive(Debug)]
pub struct TextEncoderBiGRUCo {
    pos_emb: Linear,
    input_emb: Linear,
    gru: BiGru,
    output_net: OutputNet,
    /// Learned initial state `[2, 1, H]`.
    hidden: Tensor,
}

impl TextEncoderBiGRUCo {
    /// The encoder's weights under `p`: word and POS input sizes, GRU hidden size, embedding size.
    pub fn new(p: nn::Path, word_size: i64, pos_size: i64, hidden: i64, output: i64) -> Self {
        TextEncoderBiGRUCo {
            pos_emb: Linear::new(&p / "pos_emb", pos_size, word_size),
            input_emb: Linear::new(&p / "input_emb", word_size, hidden),
            gru: BiGru::new(&p / "gru", hidden, hidden),
            output_net: OutputNet::new(&p / "output_net", hidden, output),
            hidden: p.var(
                "hidden",
                &[2, 1, hidden],
                Init::Randn {
                    mean: 0.0,
                    stdev: 1.0,
                },
            ),
        }
    }

    /// `word_embs: [B, L, word]`, `pos_ohot: [B, L, pos]`, `cap_lens: [B]` -> `[B, output]`.
    pub fn forward(&self, word_embs: &Tensor, pos_ohot: &Tensor, cap_lens: &Tensor) -> Tensor {
        let b = word_embs.size()[0];
        let inputs = word_embs + self.pos_emb.forward(pos_ohot);
        let x = self.input_emb.forward(&inputs);
        let h0 = self.hidden.repeat([1, b, 1]);
        self.output_net
            .forward(&self.gru.last_hidden(&x, cap_lens, &h0))
    }
}

/// The motion side: a BiGRU over movement snippets.
#[derive(Debug)]
pub struct MotionEncoderBiGRUCo {
    input_emb: Linear,
    gru: BiGru,
    output_net: OutputNet,
    hidden: Tensor,
}

impl MotionEncoderBiGRUCo {
    /// The encoder's weights under `p`: movement latent size, GRU hidden size, embedding size.
    pub fn new(p: nn::Path, input: i64, hidden: i64, output: i64) -> Self {
        MotionEncoderBiGRUCo {
            input_emb: Linear::new(&p / "input_emb", input, hidden),
            gru: BiGru::new(&p / "gru", hidden, hidden),
            output_net: OutputNet::new(&p / "output_net", hidden, output),
            hidden: p.var(
                "hidden",
                &[2, 1, hidden],
                Init::Randn {
                    mean: 0.0,
                    stdev: 1.0,
                },
            ),
        }
    }

    /// `movements: [B, T', input]`, `m_lens: [B]` in snippets -> `[B, output]`.
    pub fn forward(&self, movements: &Tensor, m_lens: &Tensor) -> Tensor {
        let b = movements.size()[0];
        let x = self.input_emb.forward(movements);
        let h0 = self.hidden.repeat([1, b, 1]);
        self.output_net
            .forward(&self.gru.last_hidden(&x, m_lens, &h0))
    }
}
