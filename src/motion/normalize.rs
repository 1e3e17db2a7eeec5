//! Feature normalisation with a dataset's `Mean.npy` / `Std.npy` (MDM trains on
//! `(x - mean) / std`).
use super::stats::FeatureStats;
use anyhow::Result;
use std::path::Path;
use tch::Tensor;

/// Statistics whose means and standard deviations differ by less than this everywhere are the
/// same (a dataset and the model trained on it).
pub const SAME_STATS_TOLERANCE: f64 = 1e-4;

/// Per-feature mean and standard deviation, float32 `[F]` tensors on the CPU.
#[derive(Debug)]
pub struct Normalizer {
    /// Mean per feature.
    pub mean: Tensor,
    /// Standard deviation per feature.
    pub std: Tensor,
}

impl Clone for Normalizer {
    fn clone(&self) -> Self {
        Normalizer {
            mean: self.mean.copy(),
            std: self.std.copy(),
        }
    }
}

impl Normalizer {
    /// From vectors; both must have the same length, finite values and a positive std.
    pub fn new(mean: &[f32], std: &[f32]) -> Result<Self> {
        FeatureStats::new(mean, std).map(|s| Self::from_stats(&s))
    }

    /// The tensors of `stats`.
    pub fn from_stats(stats: &FeatureStats) -> Self {
        Normalizer {
            mean: Tensor::from_slice(stats.mean()),
            std: Tensor::from_slice(stats.std()),
        }
    }

    /// Loads `[F]` mean and std `.npy` files (float32 or float64).
    pub fn load(mean_path: impl AsRef<Path>, std_path: impl AsRef<Path>) -> Result<Self> {
        FeatureStats::load(mean_path, std_path).map(|s| Self::from_stats(&s))
    }

    /// Loads `Mean.npy` and `Std.npy` from a dataset folder.
    pub fn from_dir(dir: impl AsRef<Path>) -> Result<Self> {
        let d = dir.as_ref();
        Self::load(d.join("Mean.npy"), d.join("Std.npy"))
    }

    /// The largest absolute difference of the means and of the standard deviations to `other`
    /// (same feature count): `(mean, std)`; both below [`SAME_STATS_TOLERANCE`] is the same data.
    pub fn max_abs_diff(&self, other: &Normalizer) -> (f64, f64) {
        let max = |a: &Tensor, b: &Tensor| (a - b).abs().max().double_value(&[]);
        (max(&self.mean, &other.mean), max(&self.std, &other.std))
    }

    /// Number of features.
    pub fn dim(&self) -> usize {
        self.mean.size()[0] as usize
    }

    /// `(x - mean) / std` over the last dimension, in `x`'s kind and device.
    pub fn normalize(&self, x: &Tensor) -> Tensor {
        let (m, s) = self.on(x);
        (x - m) / s
    }

    /// `x * std + mean`, the inverse of [`Normalizer::normalize`].
    pub fn denormalize(&self, x: &Tensor) -> Tensor {
        let (m, s) = self.on(x);
        x * s + m
    }

    fn on(&self, x: &Tensor) -> (Tensor, Tensor) {
        assert_eq!(
            x.size().last().copied(),
            Some(self.dim() as i64),
            "normalizer: feature size mismatch"
        );
        let to = |t: &Tensor| t.to_device(x.device()).to_kind(x.kind());
        (to(&self.mean), to(&self.std))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn max_abs_diff_tells_the_same_statistics_from_others() {
        let a = Normalizer::new(&[0.0, 1.0], &[1.0, 2.0]).unwrap();
        assert_eq!(a.max_abs_diff(&a.clone()), (0.0, 0.0));
        let b = Normalizer::new(&[0.0, 1.5], &[1.0, 1.75]).unwrap();
        assert_eq!(a.max_abs_diff(&b), (0.5, 0.25));
    }

    #[test]
    fn round_trips_and_rejects_bad_stats() {
        let n = Normalizer::new(&[1.0, -2.0], &[0.5, 4.0]).unwrap();
        let x = Tensor::from_slice(&[2.0f32, 2.0, 0.0, -2.0]).reshape([2, 2]);
        let z = n.normalize(&x);
        assert_eq!(
            Vec::<f32>::try_from(z.reshape([-1])).unwrap(),
            vec![2.0, 1.0, -2.0, 0.0]
        );
        let back = n.denormalize(&z);
        assert!((back - &x).abs().max().double_value(&[]) < 1e-6);
        assert!(Normalizer::new(&[0.0], &[0.0])
            .unwrap_err()
            .to_string()
            .contains("std[0]"));
        assert!(Normalizer::new(&[0.0, 1.0], &[1.0]).is_err());
    }

    #[test]
    fn loads_humanml3d_stats() {
        let dir =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/reference/humanml3d");
        if !dir.exists() {
            eprintln!("skipping: {} is absent", dir.display());
            return;
        }
        let n = Normalizer::from_dir(&dir).unwrap();
        assert_eq!(n.dim(), 263);
        // float64 statistics load too.
        let k = Normalizer::load(dir.join("kit_mean.npy"), dir.join("kit_std.npy")).unwrap();
        assert_eq!(k.dim(), 251);
        let e = Normalizer::load(dir.join("Mean.npy"), dir.join("kit_std.npy")).unwrap_err();
        assert!(
            format!("{e:#}").contains("263 values but std has 251"),
            "{e:#}"
        );
    }
}
