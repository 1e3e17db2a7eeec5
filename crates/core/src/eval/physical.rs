//! The four physical-plausibility metrics of the paper (Table 1): skate ratio, float,
//! penetrate, clip, exactly as `shared/reference/physics_metrics.json` defines them. Skating is
//! GMD's `calculate_skating_ratio`; the ground is the plane y = 0.
use crate::motion::skeleton::Skeleton;
use ndarray::ArrayView3;
use serde::{Deserialize, Serialize};

/// A foot is in contact when it is below this height in two consecutive frames (GMD).
pub const CONTACT_HEIGHT_M: f64 = 0.05;
/// A contacting foot skates when its horizontal speed exceeds this (GMD `thresh_vel`).
pub const SKATE_SPEED_M_S: f64 = 0.5;
/// Width of the moving average the skating speed must also exceed (GMD `avg_window`).
pub const SKATE_WINDOW_FRAMES: usize = 5;
/// A frame floats when its lowest joint is above this height.
pub const FLOAT_HEIGHT_M: f64 = 0.05;
/// The two feet clip when closer than this.
pub const CLIP_DISTANCE_M: f64 = 0.05;

/// The four metrics of one motion (or their mean over a set).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct PhysicalMetrics {
    /// Fraction of the `T-1` frame transitions in which a foot in ground contact slides
    /// faster than [`SKATE_SPEED_M_S`] (and so does its [`SKATE_WINDOW_FRAMES`] moving average).
    pub skate_ratio: f64,
    /// Sum over frames of the lowest joint height `h_i`, for frames with `h_i >`
    /// [`FLOAT_HEIGHT_M`].
    pub float_m: f64,
    /// Sum over frames of `-h_i` for frames with `h_i < 0`.
    pub penetrate_m: f64,
    /// Sum over frames of the distance between the two toe joints where it is below
    /// [`CLIP_DISTANCE_M`].
    pub clip_m: f64,
}

impl PhysicalMetrics {
    /// The mean of each metric over a set of motions (zeros for an empty set).
    pub fn mean<'a>(items: impl IntoIterator<Item = &'a PhysicalMetrics>) -> PhysicalMetrics {
        let (mut sum, mut n) = (PhysicalMetrics::default(), 0usize);
        for m in items {
            sum.skate_ratio += m.skate_ratio;
            sum.float_m += m.float_m;
            sum.penetrate_m += m.penetrate_m;
            sum.clip_m += m.clip_m;
            n += 1;
        }
        if n == 0 {
            return sum;
        }
        let k = n as f64;
        PhysicalMetrics {
            skate_ratio: sum.skate_ratio / k,
            float_m: sum.float_m / k,
            penetrate_m: sum.penetrate_m / k,
            clip_m: sum.clip_m / k,
        }
    }
}

/// The four metrics of joint positions `[T, J, 3]` (metres, y up, ground at y = 0) sampled at
/// `skel.fps`. The feet are the toe joints [`Skeleton::toes`] (10 and 11
/// for t2m, as GMD). A single frame has no transitions: its skate ratio is 0.
pub fn physical_metrics(joints: ArrayView3<f32>, skel: &Skeleton) -> PhysicalMetrics {
    let feet = skel.toes();
    let [left, right] = skating_transitions(joints, skel);
    let skating: Vec<bool> = left.iter().zip(&right).map(|(l, r)| l | r).collect();
    let skate_ratio = if skating.is_empty() {
        0.0
    } else {
        skating.iter().filter(|&&s| s).count() as f64 / skating.len() as f64
    };

    let (mut float_m, mut penetrate_m, mut clip_m) = (0.0, 0.0, 0.0);
    for frame in joints.outer_iter() {
        let h = frame
            .column(1)
            .iter()
            .fold(f64::INFINITY, |m, &y| m.min(y as f64));
        if h > FLOAT_HEIGHT_M {
            float_m += h;
        } else if h < 0.0 {
            penetrate_m -= h;
        }
        let d = (0..3)
            .map(|c| (frame[[feet[0], c]] as f64 - frame[[feet[1], c]] as f64).powi(2))
            .sum::<f64>()
            .sqrt();
        if d < CLIP_DISTANCE_M {
            clip_m += d;
        }
    }
    PhysicalMetrics {
        skate_ratio,
        float_m,
        penetrate_m,
        clip_m,
    }
}

/// For each toe (left, right: [`Skeleton::toes`]), which of the `T-1`
/// frame transitions skate as GMD's `calculate_skating_ratio` counts them: the toe below
/// [`CONTACT_HEIGHT_M`] in both frames, its horizontal speed and the [`SKATE_WINDOW_FRAMES`]
/// moving average of it above [`SKATE_SPEED_M_S`].
pub fn skating_transitions(joints: ArrayView3<f32>, skel: &Skeleton) -> [Vec<bool>; 2] {
    let t = joints.shape()[0];
    let p = |i: usize, j: usize, c: usize| joints[[i, j, c]] as f64;
    skel.toes().map(|f| {
        let speed: Vec<f64> = (1..t)
            .map(|i| {
                (p(i, f, 0) - p(i - 1, f, 0)).hypot(p(i, f, 2) - p(i - 1, f, 2)) * skel.fps as f64
            })
            .collect();
        let avg = uniform_filter1d_constant(&speed, SKATE_WINDOW_FRAMES);
        (0..t.saturating_sub(1))
            .map(|i| {
                let contact = p(i, f, 1) < CONTACT_HEIGHT_M && p(i + 1, f, 1) < CONTACT_HEIGHT_M;
                contact && speed[i] > SKATE_SPEED_M_S && avg[i] > SKATE_SPEED_M_S
            })
            .collect()
    })
}

/// `scipy.ndimage.uniform_filter1d(x, size, mode="constant", cval=0, origin=0)`: the mean over a
/// window of `size` samples starting `size / 2` before each sample, zeros outside the signal.
pub fn uniform_filter1d_constant(x: &[f64], size: usize) -> Vec<f64> {
    assert!(size > 0, "uniform filter size must be positive");
    let n = x.len() as isize;
    (0..n)
        .map(|i| {
            let lo = (i - (size / 2) as isize).max(0);
            let hi = (i - (size / 2) as isize + size as isize).min(n);
            x[lo as usize..hi.max(lo) as usize].iter().sum::<f64>() / size as f64
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::{io::read_npy, skeleton::T2M};
    use ndarray::{Array3, Ix3};

    #[test]
    fn uniform_filter_matches_scipy_semantics() {
        let x = [1.0, 10.0, 100.0, 1000.0, 10000.0, 100000.0];
        // scipy.ndimage.uniform_filter1d(x, 5, mode="constant") * 5 and with size 4 * 4.
        let want5 = [111.0, 1111.0, 11111.0, 111110.0, 111100.0, 111000.0];
        let want4 = [11.0, 111.0, 1111.0, 11110.0, 111100.0, 111000.0];
        for (size, want) in [(5, want5), (4, want4)] {
            let got = uniform_filter1d_constant(&x, size);
            for (g, w) in got.iter().zip(want) {
                assert!((g * size as f64 - w).abs() < 1e-9, "size {size}: {got:?}");
            }
        }
        assert!(uniform_filter1d_constant(&[], 5).is_empty());
    }

    #[test]
    fn synthetic_motions_trigger_each_metric() {
        // Two toes 3 cm apart, on the ground, sliding along x at 1 m/s (0.05 m per frame at 20 fps).
        let mut j = Array3::<f32>::zeros((10, 22, 3));
        for i in 0..10 {
            for k in 0..22 {
                j[[i, k, 1]] = 0.5;
            }
            j[[i, 10, 0]] = 0.05 * i as f32;
            j[[i, 11, 0]] = 0.05 * i as f32 + 0.03;
            j[[i, 10, 1]] = 0.01;
            j[[i, 11, 1]] = if i == 4 { -0.02 } else { 0.01 };
        }
        let m = physical_metrics(j.view(), &T2M);
        // Windows reaching past the ends average in zeros: speed 1 -> 0.6 at the first and last
        // transitions (still > 0.5), so all 9 skate.
        assert_eq!(m.skate_ratio, 1.0);
        assert_eq!(m.float_m, 0.0);
        assert!((m.penetrate_m - 0.02).abs() < 1e-7, "{m:?}");
        let want_clip = 9.0 * 0.03 + (0.03f64.powi(2) + 0.03f64.powi(2)).sqrt();
        assert!((m.clip_m - want_clip).abs() < 1e-6, "{m:?}");
        // Lift everything by 1 m: it now floats in every frame and nothing touches the ground.
        j.slice_mut(ndarray::s![.., .., 1])
            .mapv_inplace(|y| y + 1.0);
        let m = physical_metrics(j.view(), &T2M);
        assert_eq!(m.skate_ratio, 0.0);
        assert!((m.float_m - (9.0 * 1.01 + 0.98)).abs() < 1e-5, "{m:?}");
        assert_eq!(
            physical_metrics(j.slice(ndarray::s![..1, .., ..]), &T2M).skate_ratio,
            0.0
        );
    }

    #[test]
    fn matches_reference_values() {
        let Some(file) = crate::testing::shared("reference/physics_metrics.json") else {
            return;
        };
        let root = file.parent().unwrap().to_path_buf();
        let text = std::fs::read_to_string(&file).unwrap();
        let doc: serde_json::Value = serde_json::from_str(&text).unwrap();
        let motions = doc["motions"].as_array().unwrap();
        assert!(motions.len() >= 5);
        let mut all = Vec::new();
        for m in motions {
            let file = m["file"].as_str().unwrap();
            let joints = read_npy(root.join(file))
                .unwrap()
                .into_dimensionality::<Ix3>()
                .unwrap();
            assert_eq!(joints.shape()[0] as u64, m["frames"].as_u64().unwrap());
            let got = physical_metrics(joints.view(), &T2M);
            for (name, v) in [
                ("skate_ratio", got.skate_ratio),
                ("float_m", got.float_m),
                ("penetrate_m", got.penetrate_m),
                ("clip_m", got.clip_m),
            ] {
                let want = m[name].as_f64().unwrap();
                assert!(
                    (v - want).abs() < 1e-4,
                    "{file} {name}: got {v}, reference {want}"
                );
            }
            all.push(got);
        }
        let mean = PhysicalMetrics::mean(&all);
        let want: f64 = motions
            .iter()
            .map(|m| m["float_m"].as_f64().unwrap())
            .sum::<f64>()
            / motions.len() as f64;
        assert!((mean.float_m - want).abs() < 1e-4);
    }
}
