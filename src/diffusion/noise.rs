//! Seeded Gaussian noise that is the same on every device (drawn on the CPU, then moved), so a
//! seed reproduces a sample on CPU and GPU alike and does not touch libtorch's global generator.
use rand::{rngs::StdRng, Rng, SeedableRng};
use rand_distr::StandardNormal;
use tch::{Device, Kind, Tensor};

/// A seeded standard-normal source for the diffusion noise.
#[derive(Debug, Clone)]
pub struct NoiseRng {
    rng: StdRng,
}

impl NoiseRng {
    /// A generator seeded with `seed`.
    pub fn new(seed: u64) -> Self {
        NoiseRng {
            rng: StdRng::seed_from_u64(seed),
        }
    }

    /// `N(0, 1)` float32 tensor of `shape` on `device`.
    pub fn randn(&mut self, shape: &[i64], device: Device) -> Tensor {
        let n: i64 = shape.iter().product();
        let v: Vec<f32> = (0..n)
            .map(|_| self.rng.sample::<f32, _>(StandardNormal))
            .collect();
        Tensor::from_slice(&v)
            .reshape(shape)
            .to_kind(Kind::Float)
            .to_device(device)
    }

    /// Uniform integers in `[0, n)`, as an int64 tensor of length `len`.
    pub fn randint(&mut self, n: i64, len: usize, device: Device) -> Tensor {
        let v: Vec<i64> = (0..len).map(|_| self.rng.random_range(0..n)).collect();
        Tensor::from_slice(&v).to_device(device)
    }

    /// A uniform float in `[0, 1)`.
    pub fn uniform(&mut self) -> f64 {
        self.rng.random::<f64>()
    }

    /// A seed for a derived generator (e.g. one per worker's share of a batch).
    pub fn seed(&mut self) -> u64 {
        self.rng.random::<u64>()
    }
}
