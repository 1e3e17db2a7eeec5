//! The small blocks of MDM (`model/mdm.py`): sinusoidal positional encoding, timestep embedder,
//! input and output projections.
use rand::{rngs::SmallRng, RngCore, SeedableRng};
use tch::{nn, nn::Module, Device, Kind, Tensor};

thread_local! {
    /// Where [`dropout`] takes its mask seeds on this thread (see [`with_dropout_seed`]).
    static DROPOUT_SEEDS: std::cell::RefCell<Option<SmallRng>> = const { std::cell::RefCell::new(None) };
}

/// A seed from libtorch's CPU generator (so `tch::manual_seed` decides it).
pub fn draw_seed() -> u64 {
    Tensor::randint(i64::MAX, [1], (Kind::Int64, Device::Cpu)).int64_value(&[0]) as u64
}

/// Runs `f` with this thread's dropout masks drawn from a stream seeded by `seed` instead of
/// libtorch's global generator: worker threads that share the generator would otherwise take
/// its draws in a racy order, so the same seed would not give the same step.
pub fn with_dropout_seed<R>(seed: u64, f: impl FnOnce() -> R) -> R {
    let previous = DROPOUT_SEEDS.with(|r| r.replace(Some(SmallRng::seed_from_u64(seed))));
    let out = f();
    DROPOUT_SEEDS.with(|r| *r.borrow_mut() = previous);
    out
}

/// Inverted dropout (`F.dropout`): in training, zeroes each element with probability `p` and
/// scales the rest by `1 / (1 - p)`; the identity otherwise.
///
/// On the CPU the keep mask is drawn by a xoshiro generator (16 random bits per element), because
/// libtorch's CPU `bernoulli_` draws serially at ~20 ns per element: the 13 dropouts of a
/// batch-64 `small` step cost ~0.3 s that way (docs/benchmarks-mdm.md). The generator is seeded
/// from libtorch's, so `tch::manual_seed` still decides the masks. Other devices use libtorch's
/// fused kernel.
pub fn dropout(x: &Tensor, p: f64, train: bool) -> Tensor {
    if !train || p <= 0.0 {
        return x.shallow_clone();
    }
    if x.device() != Device::Cpu || p >= 1.0 {
        return x.dropout(p, train);
    }
    let seed = DROPOUT_SEEDS
        .with(|r| r.borrow_mut().as_mut().map(|g| g.next_u64()))
        .unwrap_or_else(draw_seed);
    let mut rng = SmallRng::seed_from_u64(seed);
    // Keep when a uniform 16-bit draw is >= p * 2^16 (P(keep) = 1 - p to within 2^-17).
    let threshold = (p * 65536.0).round() as u64;
    let scale = (1.0 / (1.0 - p)) as f32;
    let mut mask = vec![0f32; x.numel()];
    for chunk in mask.chunks_mut(4) {
        let r = rng.next_u64();
        for (i, m) in chunk.iter_mut().enumerate() {
            if (r >> (16 * i)) & 0xFFFF >= threshold {
                *m = scale;
            }
        }
    }
    x * Tensor::from_slice(&mask)
        .view(x.size().as_slice())
        .to_kind(x.kind())
}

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
        dropout(&(x + pe.unsqueeze(0)), self.dropout, train)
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cpu_dropout_keeps_one_minus_p_scaled_and_follows_the_seed() {
        let x = Tensor::ones([200, 500], (Kind::Float, Device::Cpu));
        assert!(
            dropout(&x, 0.3, false).equal(&x),
            "identity outside training"
        );
        tch::manual_seed(5);
        let y = dropout(&x, 0.3, true);
        let kept = y
            .ne(0.0)
            .to_kind(Kind::Float)
            .mean(Kind::Float)
            .double_value(&[]);
        assert!((kept - 0.7).abs() < 0.005, "kept fraction {kept}");
        let nonzero = y.masked_select(&y.ne(0.0));
        assert!(
            (nonzero - 1.0 / 0.7).abs().max().double_value(&[]) < 1e-5,
            "kept values are scaled by 1/(1-p)"
        );
        assert!(
            (y.mean(Kind::Float).double_value(&[]) - 1.0).abs() < 0.01,
            "expectation preserved"
        );
        tch::manual_seed(5);
        assert!(
            dropout(&x, 0.3, true).equal(&y),
            "tch::manual_seed decides the mask"
        );
        assert!(!dropout(&x, 0.3, true).equal(&y), "a new mask each call");
        // A worker thread's masks follow its own seed, whatever the global generator does.
        let on_thread = |seed: u64, global: i64| {
            std::thread::scope(|s| {
                s.spawn(|| {
                    with_dropout_seed(seed, || {
                        tch::manual_seed(global);
                        let m: Vec<f32> = Vec::try_from(dropout(
                            &Tensor::ones([256], (Kind::Float, Device::Cpu)),
                            0.3,
                            true,
                        ))
                        .unwrap();
                        m
                    })
                })
                .join()
                .unwrap()
            })
        };
        assert_eq!(on_thread(5, 1), on_thread(5, 2));
        assert_ne!(on_thread(5, 1), on_thread(6, 1));
    }
}
