//! Features -> joint positions on the CPU: HumanML3D / MDM `recover_from_ric`
//! (`motion_process.py`) for one motion, in ndarray (the tensor version, batched and
//! differentiable, is `reindiffuse_core::motion::recover::recover_from_ric`).
use super::features::FeatureLayout;
use super::skeleton::Skeleton;
use ndarray::{Array3, ArrayView2};

/// `recover_from_ric` (the tensor version in the `reindiffuse` crate) for one motion `[T, F]` on the CPU, as one fused loop (no autograd): the
/// path for evaluation and the CLI, ~100x faster than the tensor version on a small CPU. The
/// heading quaternion `(cos a, 0, sin a, 0)` inverted and applied to `(x, y, z)` is the y-axis
/// rotation `x' = x cos 2a - z sin 2a`, `z' = x sin 2a + z cos 2a`. Kept equal to the tensor
/// version by a test.
pub fn recover_from_ric_array(features: ArrayView2<f32>, skel: &Skeleton) -> Array3<f32> {
    let layout = FeatureLayout::of(skel);
    let (t, j) = (features.nrows(), skel.num_joints());
    assert_eq!(
        features.ncols(),
        layout.dim,
        "recover_from_ric_array: feature size"
    );
    let mut out = Array3::<f32>::zeros((t, j, 3));
    let (mut ang, mut root_x, mut root_z) = (0.0f64, 0.0f64, 0.0f64);
    for i in 0..t {
        if i > 0 {
            let prev = features.row(i - 1);
            ang += prev[0] as f64;
            let (s, c) = ang.sin_cos();
            let (cos2, sin2) = (1.0 - 2.0 * s * s, 2.0 * s * c);
            let (vx, vz) = (prev[1] as f64, prev[2] as f64);
            root_x += vx * cos2 - vz * sin2;
            root_z += vx * sin2 + vz * cos2;
        }
        let (s, c) = ang.sin_cos();
        let (cos2, sin2) = (1.0 - 2.0 * s * s, 2.0 * s * c);
        let row = features.row(i);
        out[[i, 0, 0]] = root_x as f32;
        out[[i, 0, 1]] = row[layout.root_y.start];
        out[[i, 0, 2]] = root_z as f32;
        for k in 1..j {
            let at = layout.ric.start + 3 * (k - 1);
            let (x, y, z) = (row[at] as f64, row[at + 1], row[at + 2] as f64);
            out[[i, k, 0]] = (x * cos2 - z * sin2 + root_x) as f32;
            out[[i, k, 1]] = y;
            out[[i, k, 2]] = (x * sin2 + z * cos2 + root_z) as f32;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::io::read_npy;
    use crate::motion::skeleton::T2M;

    #[test]
    fn reproduces_humanml3d_new_joints() {
        let (Some(f), Some(j)) = (
            crate::testing::shared("reference/humanml3d/new_joint_vecs/012314.npy"),
            crate::testing::shared("reference/humanml3d/new_joints/012314.npy"),
        ) else {
            return;
        };
        let feats = read_npy(f)
            .unwrap()
            .into_dimensionality::<ndarray::Ix2>()
            .unwrap();
        let want = read_npy(j).unwrap();
        let got = recover_from_ric_array(feats.view(), &T2M).into_dyn();
        assert_eq!(got.shape(), want.shape());
        let err = (&got - &want).mapv(f32::abs).fold(0.0f32, |m, &v| m.max(v));
        assert!(err < 1e-4, "max abs error {err} m");
    }
}
