//! A dataset's feature statistics (`Mean.npy` / `Std.npy`: MDM trains on `(x - mean) / std`) on
//! the CPU, for reading normalised feature files without a model. The tensor twin the model
//! uses is `reindiffuse_core::motion::normalize::Normalizer`, built from these.
use super::io::read_npy;
use anyhow::{ensure, Result};
use ndarray::{Array2, ArrayView2};
use std::path::Path;

/// Per-feature mean and standard deviation `[F]`: finite, the std positive.
#[derive(Debug, Clone, PartialEq)]
pub struct FeatureStats {
    mean: Vec<f32>,
    std: Vec<f32>,
}

impl FeatureStats {
    /// From vectors; both must have the same length, finite values and a positive std.
    pub fn new(mean: &[f32], std: &[f32]) -> Result<Self> {
        ensure!(!mean.is_empty(), "mean is empty");
        ensure!(
            mean.len() == std.len(),
            "mean has {} values but std has {}",
            mean.len(),
            std.len()
        );
        ensure!(
            mean.iter().all(|x| x.is_finite()),
            "mean has non-finite values"
        );
        if let Some(i) = std.iter().position(|&s| !(s.is_finite() && s > 0.0)) {
            anyhow::bail!("std[{i}] = {} (must be finite and > 0)", std[i]);
        }
        Ok(FeatureStats {
            mean: mean.to_vec(),
            std: std.to_vec(),
        })
    }

    /// Loads `[F]` mean and std `.npy` files (float32 or float64).
    pub fn load(mean_path: impl AsRef<Path>, std_path: impl AsRef<Path>) -> Result<Self> {
        let (mp, sp) = (mean_path.as_ref(), std_path.as_ref());
        let vec = |p: &Path| -> Result<Vec<f32>> {
            let a = read_npy(p)?;
            ensure!(
                a.ndim() == 1,
                "{}: expected a 1-D array, got shape {:?}",
                p.display(),
                a.shape()
            );
            Ok(a.iter().copied().collect())
        };
        let (m, s) = (vec(mp)?, vec(sp)?);
        Self::new(&m, &s).map_err(|e| anyhow::anyhow!("{} / {}: {e}", mp.display(), sp.display()))
    }

    /// Loads `Mean.npy` and `Std.npy` from a dataset or checkpoint folder.
    pub fn from_dir(dir: impl AsRef<Path>) -> Result<Self> {
        let d = dir.as_ref();
        Self::load(d.join("Mean.npy"), d.join("Std.npy"))
    }

    /// Number of features.
    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    /// The mean per feature.
    pub fn mean(&self) -> &[f32] {
        &self.mean
    }

    /// The standard deviation per feature.
    pub fn std(&self) -> &[f32] {
        &self.std
    }

    /// `x * std + mean` per row of `x` `[T, F]` (F = [`FeatureStats::dim`]).
    pub fn denormalize(&self, x: ArrayView2<f32>) -> Array2<f32> {
        assert_eq!(
            x.ncols(),
            self.dim(),
            "feature stats: feature size mismatch"
        );
        let mut out = x.to_owned();
        for mut row in out.rows_mut() {
            for ((v, m), s) in row.iter_mut().zip(&self.mean).zip(&self.std) {
                *v = *v * s + m;
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::array;

    #[test]
    fn denormalizes_rows_and_rejects_bad_stats() {
        let s = FeatureStats::new(&[1.0, -2.0], &[0.5, 4.0]).unwrap();
        let z = array![[2.0f32, 1.0], [-2.0, 0.0]];
        assert_eq!(s.denormalize(z.view()), array![[2.0f32, 2.0], [0.0, -2.0]]);
        let e = FeatureStats::new(&[0.0], &[0.0]).unwrap_err().to_string();
        assert!(e.contains("std[0]"), "{e}");
        assert!(FeatureStats::new(&[0.0, 1.0], &[1.0]).is_err());
        assert!(FeatureStats::new(&[f32::NAN], &[1.0]).is_err());
    }
}
