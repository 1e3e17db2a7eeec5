//! The few layers the T2M evaluator uses, with PyTorch's parameter names (`weight`, `bias`, GRU
//! `weight_ih_l0`...) and the reference initialisation (`init_weight`: Xavier-normal weights, zero
//! biases; GRU: PyTorch's default uniform(-1/sqrt(H), 1/sqrt(H))).
use tch::{nn, nn::Init, Kind, Tensor};

/// LeakyReLU with the given negative slope (< 1).
pub fn leaky_relu(x: &Tensor, slope: f64) -> Tensor {
    x.maximum(&(x * slope))
}

fn xavier_normal(fan_in: i64, fan_out: i64) -> Init {
    Init::Randn {
        mean: 0.0,
        stdev: (2.0 / (fan_in + fan_out) as f64).sqrt(),
    }
}

/// `nn.Linear(in, out)`.
#[derive(Debug)]
pub struct Linear {
    /// `[out, in]`.
    pub weight: Tensor,
    /// `[out]`.
    pub bias: Tensor,
}

impl Linear {
    /// The layer under `p`, Xavier-normal weights and zero bias (the T2M reference's init).
    pub fn new(p: nn::Path, input: i64, output: i64) -> Linear {
        Linear {
            weight: p.var("weight", &[output, input], xavier_normal(input, output)),
            bias: p.var("bias", &[output], Init::Const(0.0)),
        }
    }
    /// `x W^T + b`.
    pub fn forward(&self, x: &Tensor) -> Tensor {
        x.linear(&self.weight, Some(&self.bias))
    }
}

/// `nn.LayerNorm(dim)` (eps 1e-5).
#[derive(Debug)]
pub struct LayerNorm {
    /// `[dim]` scale.
    pub weight: Tensor,
    /// `[dim]` shift.
    pub bias: Tensor,
    dim: i64,
}

impl LayerNorm {
    /// The layer under `p`: scale 1, shift 0.
    pub fn new(p: nn::Path, dim: i64) -> LayerNorm {
        LayerNorm {
            weight: p.var("weight", &[dim], Init::Const(1.0)),
            bias: p.var("bias", &[dim], Init::Const(0.0)),
            dim,
        }
    }
    /// Normalises the last axis.
    pub fn forward(&self, x: &Tensor) -> Tensor {
        x.layer_norm([self.dim], Some(&self.weight), Some(&self.bias), 1e-5, true)
    }
}

/// `nn.Conv1d(in, out, kernel, stride, padding)` or `nn.ConvTranspose1d` (weight `[in, out, k]`).
#[derive(Debug)]
pub struct Conv1d {
    /// `[out, in, k]` (`[in, out, k]` transposed).
    pub weight: Tensor,
    /// `[out]`.
    pub bias: Tensor,
    stride: i64,
    padding: i64,
    transposed: bool,
}

impl Conv1d {
    /// A `Conv1d` under `p`, Xavier-normal weights and zero bias.
    pub fn new(
        p: nn::Path,
        input: i64,
        output: i64,
        kernel: i64,
        stride: i64,
        padding: i64,
    ) -> Self {
        // torch's xavier on a conv weight [out, in, k]: fan_in = in*k, fan_out = out*k.
        let init = xavier_normal(input * kernel, output * kernel);
        Conv1d {
            weight: p.var("weight", &[output, input, kernel], init),
            bias: p.var("bias", &[output], Init::Const(0.0)),
            stride,
            padding,
            transposed: false,
        }
    }
    /// A `ConvTranspose1d` under `p`, Xavier-normal weights and zero bias.
    pub fn transposed(
        p: nn::Path,
        input: i64,
        output: i64,
        kernel: i64,
        stride: i64,
        padding: i64,
    ) -> Self {
        // ConvTranspose1d weight [in, out, k]; torch computes fan_in from dim 1: out*k.
        let init = xavier_normal(output * kernel, input * kernel);
        Conv1d {
            weight: p.var("weight", &[input, output, kernel], init),
            bias: p.var("bias", &[output], Init::Const(0.0)),
            stride,
            padding,
            transposed: true,
        }
    }
    /// `x`: `[B, C, L]`.
    pub fn forward(&self, x: &Tensor) -> Tensor {
        if self.transposed {
            x.conv_transpose1d(
                &self.weight,
                Some(&self.bias),
                [self.stride],
                [self.padding],
                [0],
                1,
                [1],
            )
        } else {
            x.conv1d(
                &self.weight,
                Some(&self.bias),
                [self.stride],
                [self.padding],
                [1],
                1,
            )
        }
    }
}

/// One direction's parameters of a one-layer `nn.GRU`.
#[derive(Debug)]
struct GruDirection {
    weight_ih: Tensor,
    weight_hh: Tensor,
    bias_ih: Tensor,
    bias_hh: Tensor,
}

/// A one-layer bidirectional `nn.GRU(batch_first=True)` that honours per-row lengths exactly like
/// `pack_padded_sequence`: each direction only updates its hidden state on steps `t < len`, so the
/// forward pass ends at step `len-1` and the backward pass starts there. Rows need not be sorted.
#[derive(Debug)]
pub struct BiGru {
    fwd: GruDirection,
    bwd: GruDirection,
}

impl BiGru {
    /// A bidirectional GRU under `p` (`input` features, `hidden` per direction).
    pub fn new(p: nn::Path, input: i64, hidden: i64) -> BiGru {
        let k = 1.0 / (hidden as f64).sqrt();
        let u = Init::Uniform { lo: -k, up: k };
        let dir = |suffix: &str| GruDirection {
            weight_ih: p.var(&format!("weight_ih_l0{suffix}"), &[3 * hidden, input], u),
            weight_hh: p.var(&format!("weight_hh_l0{suffix}"), &[3 * hidden, hidden], u),
            bias_ih: p.var(&format!("bias_ih_l0{suffix}"), &[3 * hidden], u),
            bias_hh: p.var(&format!("bias_hh_l0{suffix}"), &[3 * hidden], u),
        };
        let fwd = dir("");
        let bwd = dir("_reverse");
        BiGru { fwd, bwd }
    }

    /// Final hidden states `[B, 2H]` (forward then backward, as `cat([h_n[0], h_n[1]], -1)`) of
    /// `x: [B, T, in]` with lengths `lens: [B]` (int64, on x's device) from initial state
    /// `h0: [2, B, H]`.
    pub fn last_hidden(&self, x: &Tensor, lens: &Tensor, h0: &Tensor) -> Tensor {
        let t_max = x.size()[1];
        let lens = lens.to_kind(Kind::Int64).unsqueeze(1);
        let run = |d: &GruDirection, h0: Tensor, reverse: bool| {
            // Input projections of every step at once: [B, T, 3H].
            let gi_all = x.linear(&d.weight_ih, Some(&d.bias_ih));
            let mut h = h0;
            for s in 0..t_max {
                let t = if reverse { t_max - 1 - s } else { s };
                let gi = gi_all.select(1, t);
                let gh = h.linear(&d.weight_hh, Some(&d.bias_hh));
                let gi = gi.chunk(3, -1);
                let gh = gh.chunk(3, -1);
                let r = (&gi[0] + &gh[0]).sigmoid();
                let z = (&gi[1] + &gh[1]).sigmoid();
                let n = (&gi[2] + r * &gh[2]).tanh();
                let h_new: Tensor = (1.0 - &z) * n + z * &h;
                let live = lens.gt(t); // [B, 1]
                h = h_new.where_self(&live, &h);
            }
            h
        };
        let hf = run(&self.fwd, h0.get(0), false);
        let hb = run(&self.bwd, h0.get(1), true);
        Tensor::cat(&[hf, hb], -1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tch::Device;

    /// Our masked BiGRU against libtorch's own `at::gru` run on each row cut to its length (what
    /// `pack_padded_sequence` computes).
    #[test]
    fn masked_bigru_matches_libtorch_gru_per_sequence() {
        tch::manual_seed(3);
        let vs = nn::VarStore::new(Device::Cpu);
        let gru = BiGru::new(vs.root() / "gru", 5, 7);
        let x = Tensor::randn([3, 6, 5], (Kind::Float, Device::Cpu));
        let h0 = Tensor::randn([2, 3, 7], (Kind::Float, Device::Cpu));
        let lens = [6i64, 2, 4];
        let ours = gru.last_hidden(&x, &Tensor::from_slice(&lens), &h0);
        let v = vs.variables();
        let names = ["weight_ih_l0", "weight_hh_l0", "bias_ih_l0", "bias_hh_l0"];
        let mut params: Vec<Tensor> = names
            .iter()
            .map(|n| v[&format!("gru.{n}")].shallow_clone())
            .collect();
        params.extend(
            names
                .iter()
                .map(|n| v[&format!("gru.{n}_reverse")].shallow_clone()),
        );
        for (b, &l) in lens.iter().enumerate() {
            let xb = x.narrow(0, b as i64, 1).narrow(1, 0, l);
            let hb = h0.narrow(1, b as i64, 1).contiguous();
            let (_, h_n) = xb.gru(&hb, &params, true, 1, 0.0, false, true, true);
            let want = Tensor::cat(&[h_n.get(0), h_n.get(1)], -1).squeeze_dim(0);
            let diff = (ours.get(b as i64) - want).abs().max().double_value(&[]);
            assert!(diff < 1e-5, "row {b} (len {l}): max diff {diff}");
        }
    }

    #[test]
    fn conv_and_linear_shapes_follow_torch() {
        let vs = nn::VarStore::new(Device::Cpu);
        let c = Conv1d::new(vs.root() / "c", 6, 8, 4, 2, 1);
        let t = Conv1d::transposed(vs.root() / "t", 8, 6, 4, 2, 1);
        assert_eq!(t.weight.size(), [8, 6, 4]);
        let x = Tensor::randn([2, 6, 12], (Kind::Float, Device::Cpu));
        let y = c.forward(&x);
        assert_eq!(y.size(), [2, 8, 6]);
        assert_eq!(t.forward(&y).size(), [2, 6, 12]);
        let l = Linear::new(vs.root() / "l", 6, 3);
        assert_eq!(
            l.forward(&Tensor::ones([4, 6], (Kind::Float, Device::Cpu)))
                .size(),
            [4, 3]
        );
        assert_eq!(
            leaky_relu(&Tensor::from_slice(&[-1.0f32, 2.0]), 0.2),
            Tensor::from_slice(&[-0.2f32, 2.0])
        );
    }
}
