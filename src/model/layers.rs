//! The small blocks of MDM (`model/mdm.py`): sinusoidal positional encoding, timestep embedder,
//! input and output projections.
use tch::{nn, nn::Module, Kind, Tensor};

/// Sinusoidal table `pe[pos, 0, 2i] = sin(pos / 10000^(2i/d))`, `pe[pos, 0, 2i+1] = cos(...)`
/// (MDM `PositionalEncoding`), stored as the non-trainable buffer `pe` [max_len, 1, d] so the
/// reference state dict loads into it.
#[derive(Debug)]
pub struct PositionalEncoding {
    /// `[max_len, 1, d]` buffer.
    pub pe: Tensor,
    dropout: f64,
}

/// The sinusoidal table itself, `[max_len, 1, d]`, float32.
pub fn sinusoid_table(max_len: i64, d: i64, device: tch::Device) -> Tensor {
    let pos = Tensor::arange(max_len, (Kind::Float, device)).unsqueeze(1);
    let div = (Tensor::arange_start_step(0, d, 2, (Kind::Float, device))
        * (-(10000f64.ln()) / d as f64))
        .exp();
    let arg = pos * div.unsqueeze(0); // [max_len, d/2]
    // Interleave sin (even columns) and cos (odd columns).
    Tensor::stack(&[arg.sin(), arg.cos()], 2).reshape([max_len, 1, d])
}

impl PositionalEncoding {
    /// Registers `pe` under `vs` (e.g. `sequence_pos_encoder.pe`).
    pub fn new(vs: nn::Path, d: i64, max_len: i64, dropout: f64) -> Self {
        // A buffer, not a parameter: saved and loaded, never trained.
        let pe = vs.add("pe", sinusoid_table(max_len, d, vs.device()), false);
        PositionalEncoding { pe, dropout }
    }

    /// Adds the encoding to a batch-first sequence `[B, S, d]`.
    pub fn forward_bsd(&self, x: &Tensor, train: bool) -> Tensor {
        let s = x.size()[1];
        let pe = self.pe.narrow(0, 0, s).squeeze_dim(1); // [S, d]
        (x + pe.unsqueeze(0)).dropout(self.dropout, train)
    }
}

/// `embed_timestep`: `pe[t] -> Linear -> SiLU -> Linear` (MDM `TimestepEmbedder`). It owns its own
/// copy of the table under `embed_timestep.sequence_pos_encoder.pe`, as the reference state dict does.
#[derive(Debug)]
pub struct TimestepEmbedder {
    pe: PositionalEncoding,
    lin0: nn::Linear,
    lin2: nn::Linear,
}

impl TimestepEmbedder {
    /// Registers `sequence_pos_encoder.pe`, `time_embed.0`, `time_embed.2` under `vs`.
    pub fn new(vs: nn::Path, d: i64, max_len: i64) -> Self {
        let pe = PositionalEncoding::new(vs.sub("sequence_pos_encoder"), d, max_len, 0.0);
        let te = vs.sub("time_embed");
        let lin0 = nn::linear(te.sub("0"), d, d, Default::default());
        let lin2 = nn::linear(te.sub("2"), d, d, Default::default());
        TimestepEmbedder { pe, lin0, lin2 }
    }

    /// `[B]` int64 timesteps -> `[B, d]`.
    pub fn forward(&self, t: &Tensor) -> Tensor {
        let e = self.pe.pe.index_select(0, t).squeeze_dim(1);
        self.lin2.forward(&self.lin0.forward(&e).silu())
    }
}
