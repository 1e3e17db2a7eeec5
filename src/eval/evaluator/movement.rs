//! `MovementConvEncoder` / `MovementConvDecoder` (T2M `networks/modules.py`): two stride-2
//! convolutions turn `[B, T, dim_pose-4]` features into `[B, T/4, latent]` "movement" snippets.
use super::layers::{leaky_relu, Conv1d, Linear};
use tch::{nn, Tensor};

/// The movement encoder (`main.0`, `main.3` convs; `main.1/2` dropout and LeakyReLU; `out_net`).
#[derive(Debug)]
pub struct MovementConvEncoder {
    conv0: Conv1d,
    conv3: Conv1d,
    out_net: Linear,
}

impl MovementConvEncoder {
    /// The encoder under `p`: `input` features, `hidden` and `output` channels.
    pub fn new(p: nn::Path, input: i64, hidden: i64, output: i64) -> Self {
        let main = &p / "main";
        MovementConvEncoder {
            conv0: Conv1d::new(&main / "0", input, hidden, 4, 2, 1),
            conv3: Conv1d::new(&main / "3", hidden, output, 4, 2, 1),
            out_net: Linear::new(&p / "out_net", output, output),
        }
    }

    /// `x: [B, T, input]` -> `[B, T/4, output]`. Dropout 0.2 only when `train`.
    pub fn forward_t(&self, x: &Tensor, train: bool) -> Tensor {
        let h = x.permute([0, 2, 1]);
        let h = leaky_relu(&self.conv0.forward(&h).dropout(0.2, train), 0.2);
        let h = leaky_relu(&self.conv3.forward(&h).dropout(0.2, train), 0.2);
        self.out_net.forward(&h.permute([0, 2, 1]))
    }
}

/// The movement decoder used only to pre-train the encoder as an autoencoder (T2M decomp stage).
#[derive(Debug)]
pub struct MovementConvDecoder {
    conv0: Conv1d,
    conv2: Conv1d,
    out_net: Linear,
}

impl MovementConvDecoder {
    /// The decoder under `p`: `input` latent channels, `hidden` channels, `output` features.
    pub fn new(p: nn::Path, input: i64, hidden: i64, output: i64) -> Self {
        let main = &p / "main";
        MovementConvDecoder {
            conv0: Conv1d::transposed(&main / "0", input, hidden, 4, 2, 1),
            conv2: Conv1d::transposed(&main / "2", hidden, output, 4, 2, 1),
            out_net: Linear::new(&p / "out_net", output, output),
        }
    }

    /// `z: [B, T/4, input]` -> `[B, T, output]`.
    pub fn forward(&self, z: &Tensor) -> Tensor {
        let h = z.permute([0, 2, 1]);
        let h = leaky_relu(&self.conv0.forward(&h), 0.2);
        let h = leaky_relu(&self.conv2.forward(&h), 0.2);
        self.out_net.forward(&h.permute([0, 2, 1]))
    }
}
