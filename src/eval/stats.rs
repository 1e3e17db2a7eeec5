//! The statistics of the text-to-motion evaluation protocol over evaluator embeddings.
//!
//! Mirrors T2M's `utils/metrics.py` (copied into MDM as `data_loaders/humanml/utils/metrics.py`):
//! `calculate_frechet_distance`, `euclidean_distance_matrix`, `calculate_top_k`,
//! `calculate_R_precision`, `calculate_matching_score`, `calculate_diversity`,
//! `calculate_multimodality`, and MDM's `get_metric_statistics` (mean and 95% interval over
//! repetitions). Everything is computed in f64.
use anyhow::{ensure, Result};
use nalgebra::{DMatrix, DVector, SymmetricEigen};
use ndarray::{ArrayView2, ArrayView3, Axis};
use rand::{rngs::StdRng, SeedableRng};
use serde::{Deserialize, Serialize};

/// Batch size of the R-precision / matching-score protocol (the reference evaluation loader's).
pub const R_PRECISION_BATCH: usize = 32;
/// Largest k of R-precision reported (top-1, top-2, top-3).
pub const R_PRECISION_TOP_K: usize = 3;
/// Random pairs drawn for diversity (`diversity_times` in MDM's `eval_humanml.py`).
pub const DIVERSITY_TIMES: usize = 300;
/// Pairs per text drawn for multimodality (`mm_num_times`).
pub const MULTIMODALITY_TIMES: usize = 10;

fn to_dmatrix(x: ArrayView2<f32>) -> DMatrix<f64> {
    DMatrix::from_fn(x.nrows(), x.ncols(), |i, j| x[[i, j]] as f64)
}

/// Mean and covariance of the rows of `x` (`np.mean(axis=0)`, `np.cov(rowvar=False)`, i.e. the
/// unbiased N-1 estimate): T2M `calculate_activation_statistics`.
pub fn activation_statistics(x: ArrayView2<f32>) -> Result<(DVector<f64>, DMatrix<f64>)> {
    let n = x.nrows();
    ensure!(
        n >= 2,
        "need at least 2 embeddings to fit a Gaussian, got {n}"
    );
    let m = to_dmatrix(x);
    let mu = DVector::from_fn(m.ncols(), |j, _| m.column(j).mean());
    let mut centred = m;
    for mut row in centred.row_iter_mut() {
        row -= mu.transpose();
    }
    let cov = centred.transpose() * &centred / (n as f64 - 1.0);
    Ok((mu, cov))
}

/// Square root of a symmetric positive semi-definite matrix by eigen-decomposition; eigenvalues
/// below zero (round-off) are clamped to zero.
fn sqrt_psd(s: &DMatrix<f64>) -> DMatrix<f64> {
    let eig = SymmetricEigen::new(s.clone());
    let d = DMatrix::from_diagonal(&eig.eigenvalues.map(|l| l.max(0.0).sqrt()));
    &eig.eigenvectors * d * eig.eigenvectors.transpose()
}

/// `tr sqrtm(S1 S2)` for covariances `S1`, `S2`. `S1 S2` is similar to the symmetric PSD matrix
/// `sqrt(S1) S2 sqrt(S1)`, so both have the same (real, non-negative) eigenvalues and the trace of
/// the square root is the sum of their square roots. Equals the real part of scipy's `sqrtm` trace.
fn trace_sqrt_product(s1: &DMatrix<f64>, s2: &DMatrix<f64>) -> f64 {
    let r1 = sqrt_psd(s1);
    let mut m = &r1 * s2 * &r1;
    // Re-symmetrise: round-off leaves a tiny asymmetry that SymmetricEigen would silently ignore.
    m = (&m + m.transpose()) * 0.5;
    SymmetricEigen::new(m)
        .eigenvalues
        .iter()
        .map(|l| l.max(0.0).sqrt())
        .sum()
}

/// Frechet distance between two Gaussians:
/// `|mu1 - mu2|^2 + tr(S1) + tr(S2) - 2 tr sqrtm(S1 S2)` (T2M `calculate_frechet_distance`).
pub fn frechet_distance(
    mu1: &DVector<f64>,
    s1: &DMatrix<f64>,
    mu2: &DVector<f64>,
    s2: &DMatrix<f64>,
) -> Result<f64> {
    ensure!(
        mu1.len() == mu2.len() && s1.shape() == s2.shape() && s1.nrows() == mu1.len(),
        "Frechet distance: Gaussians of different dimensions ({} vs {})",
        mu1.len(),
        mu2.len()
    );
    let diff = mu1 - mu2;
    Ok(diff.dot(&diff) + s1.trace() + s2.trace() - 2.0 * trace_sqrt_product(s1, s2))
}

/// FID between two embedding sets `[N1, D]` and `[N2, D]`.
pub fn fid(a: ArrayView2<f32>, b: ArrayView2<f32>) -> Result<f64> {
    ensure!(
        a.ncols() == b.ncols(),
        "FID: embedding sizes differ ({} vs {} columns)",
        a.ncols(),
        b.ncols()
    );
    let (mu1, s1) = activation_statistics(a)?;
    let (mu2, s2) = activation_statistics(b)?;
    frechet_distance(&mu1, &s1, &mu2, &s2)
}

/// `dist[i, j] = |m1[i] - m2[j]|` (T2M `euclidean_distance_matrix`, computed directly in f64).
pub fn euclidean_distance_matrix(m1: ArrayView2<f32>, m2: ArrayView2<f32>) -> ndarray::Array2<f64> {
    assert_eq!(
        m1.ncols(),
        m2.ncols(),
        "euclidean_distance_matrix: column counts differ"
    );
    ndarray::Array2::from_shape_fn((m1.nrows(), m2.nrows()), |(i, j)| {
        m1.row(i)
            .iter()
            .zip(m2.row(j))
            .map(|(&a, &b)| {
                let d = a as f64 - b as f64;
                d * d
            })
            .sum::<f64>()
            .sqrt()
    })
}

/// For one batch where `text[i]` belongs with `motion[i]`: how many rows find their true partner
/// among the `k` nearest motions, for k = 1..=top_k (cumulative, as T2M `calculate_top_k` with
/// `calculate_R_precision(..., sum_all=True)`), and the summed distance of the true pairs
/// (`dist_mat.trace()`, the matching score numerator).
pub fn r_precision_batch(
    text: ArrayView2<f32>,
    motion: ArrayView2<f32>,
    top_k: usize,
) -> (Vec<usize>, f64) {
    let dist = euclidean_distance_matrix(text, motion);
    let n = dist.nrows();
    let mut counts = vec![0usize; top_k];
    for i in 0..n {
        let row = dist.row(i);
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&a, &b| row[a].total_cmp(&row[b]));
        if let Some(rank) = order.iter().position(|&j| j == i) {
            for c in counts.iter_mut().skip(rank) {
                *c += 1;
            }
        }
    }
    let trace = (0..n).map(|i| dist[[i, i]]).sum();
    (counts, trace)
}

/// R-precision top-1/2/3 and matching score of one embedding set.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Retrieval {
    /// Fraction of texts whose motion is among the k nearest, k = 1, 2, 3.
    pub r_precision: [f64; R_PRECISION_TOP_K],
    /// Mean Euclidean distance between each text and its own motion.
    pub matching_score: f64,
}

/// R-precision and matching score over consecutive batches of [`R_PRECISION_BATCH`] rows (the
/// incomplete last batch is dropped, as the reference loader's `drop_last=True`; a set smaller
/// than one batch is scored as a single batch so tiny test sets still give a number).
pub fn retrieval(text: ArrayView2<f32>, motion: ArrayView2<f32>) -> Result<Retrieval> {
    ensure!(
        text.dim() == motion.dim(),
        "R-precision: text embeddings {:?} and motion embeddings {:?} differ in shape",
        text.dim(),
        motion.dim()
    );
    let n = text.nrows();
    ensure!(n >= 2, "R-precision needs at least 2 pairs, got {n}");
    let batch = if n < R_PRECISION_BATCH {
        n
    } else {
        R_PRECISION_BATCH
    };
    let batches = n / batch;
    let mut counts = [0usize; R_PRECISION_TOP_K];
    let mut trace = 0.0;
    for b in 0..batches {
        let rows = b * batch..(b + 1) * batch;
        let (c, t) = r_precision_batch(
            text.slice(ndarray::s![rows.clone(), ..]),
            motion.slice(ndarray::s![rows, ..]),
            R_PRECISION_TOP_K,
        );
        for (acc, c) in counts.iter_mut().zip(c) {
            *acc += c;
        }
        trace += t;
    }
    let used = (batches * batch) as f64;
    Ok(Retrieval {
        r_precision: counts.map(|c| c as f64 / used),
        matching_score: trace / used,
    })
}

/// Mean distance between `times` random pairs of rows (T2M `calculate_diversity`: two index sets
/// drawn without replacement, paired in order). Seeded for reproducibility.
pub fn diversity(x: ArrayView2<f32>, times: usize, seed: u64) -> Result<f64> {
    let n = x.nrows();
    ensure!(
        n > times,
        "diversity needs more than {times} embeddings, got {n}"
    );
    let mut rng = StdRng::seed_from_u64(seed);
    let first = rand::seq::index::sample(&mut rng, n, times);
    let second = rand::seq::index::sample(&mut rng, n, times);
    Ok(first
        .iter()
        .zip(second.iter())
        .map(|(i, j)| row_distance(x.row(i), x.row(j)))
        .sum::<f64>()
        / times as f64)
}

/// Multimodality of `[texts, generations_per_text, D]` embeddings (T2M `calculate_multimodality`):
/// the mean distance between `times` random pairs of generations of the same text.
pub fn multimodality(x: ArrayView3<f32>, times: usize, seed: u64) -> Result<f64> {
    let (texts, per, _) = x.dim();
    // `np.random.choice(per, times, replace=False)`: at least `times` generations.
    ensure!(
        per >= times && times > 0,
        "multimodality needs at least {times} (> 0) generations per text, got {per}"
    );
    ensure!(texts > 0, "multimodality needs at least one text");
    let mut rng = StdRng::seed_from_u64(seed);
    let first = rand::seq::index::sample(&mut rng, per, times);
    let second = rand::seq::index::sample(&mut rng, per, times);
    let mut sum = 0.0;
    for t in x.axis_iter(Axis(0)) {
        for (i, j) in first.iter().zip(second.iter()) {
            sum += row_distance(t.row(i), t.row(j));
        }
    }
    Ok(sum / (texts * times) as f64)
}

fn row_distance(a: ndarray::ArrayView1<f32>, b: ndarray::ArrayView1<f32>) -> f64 {
    a.iter()
        .zip(b)
        .map(|(&p, &q)| {
            let d = p as f64 - q as f64;
            d * d
        })
        .sum::<f64>()
        .sqrt()
}

/// A metric over repetitions: mean and the 95% confidence half-width `1.96 std / sqrt(reps)`
/// (population std, as MDM's `get_metric_statistics`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MeanCi {
    /// Mean over repetitions.
    pub mean: f64,
    /// Half-width of the 95 % interval.
    pub ci95: f64,
}

impl MeanCi {
    /// Summarises one value per repetition; NaN for an empty slice.
    pub fn of(values: &[f64]) -> MeanCi {
        let n = values.len() as f64;
        if values.is_empty() {
            return MeanCi {
                mean: f64::NAN,
                ci95: f64::NAN,
            };
        }
        let mean = values.iter().sum::<f64>() / n;
        let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
        MeanCi {
            mean,
            ci95: 1.96 * var.sqrt() / n.sqrt(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::{Array2, Array3};
    use rand_distr::{Distribution, StandardNormal};

    fn gaussian(n: usize, d: usize, seed: u64, shift: f32, scale: f32) -> Array2<f32> {
        let mut rng = StdRng::seed_from_u64(seed);
        Array2::from_shape_fn((n, d), |_| {
            let z: f32 = StandardNormal.sample(&mut rng);
            z * scale + shift
        })
    }

    #[test]
    fn fid_of_a_set_with_itself_is_zero_and_grows_with_shift() {
        let a = gaussian(400, 8, 1, 0.0, 1.0);
        assert!(fid(a.view(), a.view()).unwrap().abs() < 1e-8);
        // Same distribution, independent samples: small; shifted by 1 in each of 8 dims: about 8.
        let b = gaussian(400, 8, 2, 0.0, 1.0);
        let c = gaussian(400, 8, 3, 1.0, 1.0);
        let near = fid(a.view(), b.view()).unwrap();
        let far = fid(a.view(), c.view()).unwrap();
        assert!(near < 0.5, "near {near}");
        assert!((far - 8.0).abs() < 1.5, "far {far}");
    }

    #[test]
    fn frechet_distance_of_diagonal_gaussians_matches_closed_form() {
        // For diagonal covariances: sum_i (m1-m2)^2 + (s1 - s2)^2 over standard deviations.
        let mu1 = DVector::from_vec(vec![0.0, 1.0, 2.0]);
        let mu2 = DVector::from_vec(vec![1.0, 1.0, 0.0]);
        let sd1: [f64; 3] = [1.0, 2.0, 0.5];
        let sd2: [f64; 3] = [3.0, 1.0, 0.5];
        let s1 = DMatrix::from_diagonal(&DVector::from_iterator(3, sd1.iter().map(|s| s * s)));
        let s2 = DMatrix::from_diagonal(&DVector::from_iterator(3, sd2.iter().map(|s| s * s)));
        let want: f64 = 1.0
            + 4.0
            + sd1
                .iter()
                .zip(&sd2)
                .map(|(a, b)| (a - b).powi(2))
                .sum::<f64>();
        let got = frechet_distance(&mu1, &s1, &mu2, &s2).unwrap();
        assert!((got - want).abs() < 1e-10, "{got} vs {want}");
    }

    #[test]
    fn r_precision_is_perfect_for_identical_sets_and_counts_ranks() {
        let a = gaussian(64, 16, 4, 0.0, 1.0);
        let r = retrieval(a.view(), a.view()).unwrap();
        assert_eq!(r.r_precision, [1.0, 1.0, 1.0]);
        assert_eq!(r.matching_score, 0.0);
        // Motions rolled by one row inside each batch: the true partner is never the nearest.
        let mut rolled = a.clone();
        for b in 0..2 {
            for i in 0..32 {
                rolled
                    .row_mut(b * 32 + i)
                    .assign(&a.row(b * 32 + (i + 1) % 32));
            }
        }
        let r = retrieval(a.view(), rolled.view()).unwrap();
        assert!(r.r_precision[0] < 0.2, "{:?}", r.r_precision);
        assert!(r.r_precision[0] <= r.r_precision[1] && r.r_precision[1] <= r.r_precision[2]);
    }

    #[test]
    fn diversity_and_multimodality_scale_with_spread() {
        let a = gaussian(500, 16, 5, 0.0, 1.0);
        let b = a.mapv(|v| v * 3.0);
        let da = diversity(a.view(), DIVERSITY_TIMES, 7).unwrap();
        let db = diversity(b.view(), DIVERSITY_TIMES, 7).unwrap();
        // E|x - y| for 16-d standard normals is about sqrt(2 * 16) = 5.66.
        assert!((da - 5.66).abs() < 0.6, "{da}");
        assert!((db / da - 3.0).abs() < 1e-9);
        assert!(diversity(a.view(), 600, 7).is_err());
        let mm = Array3::from_shape_fn((4, 20, 16), |(t, g, d)| a[[t * 20 + g, d]]);
        let m = multimodality(mm.view(), MULTIMODALITY_TIMES, 9).unwrap();
        assert!((m - 5.66).abs() < 1.5, "{m}");
    }

    #[test]
    fn mean_ci_uses_population_std() {
        let s = MeanCi::of(&[1.0, 3.0]);
        assert_eq!(s.mean, 2.0);
        assert!((s.ci95 - 1.96 / 2f64.sqrt()).abs() < 1e-12);
        assert!(MeanCi::of(&[]).mean.is_nan());
    }
}
