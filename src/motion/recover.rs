//! Features -> joint positions on tch tensors: HumanML3D / MDM `recover_root_rot_pos` and
//! `recover_from_ric` (`motion_process.py`). Batched over any leading dimensions, on any device,
//! differentiable (built from out-of-place ops only), in the features' float kind.
use super::features::FeatureLayout;
use super::quaternion::{qinv, qrot};
use super::skeleton::Skeleton;
use ndarray::{Array3, ArrayView2};
use tch::Tensor;

/// Root heading and position from features `[..., T, F]` (`recover_root_rot_pos`).
///
/// Returns the heading quaternions `[..., T, 4]` (`(cos a, 0, sin a, 0)` with `a` the cumulative
/// sum of the root rotation velocity of the *previous* frames) and the root positions
/// `[..., T, 3]` (xz: cumulative sum of the previous frames' velocities rotated back to the world
/// frame; y: the root height feature).
pub fn recover_root_rot_pos(data: &Tensor) -> (Tensor, Tensor) {
    let t = data.size()[data.dim() - 2];
    // Shift by one frame: frame i gets the velocities of frames 0..i-1.
    let prev = |x: &Tensor| {
        Tensor::cat(
            &[x.narrow(-2, 0, 1).zeros_like(), x.narrow(-2, 0, t - 1)],
            -2,
        )
    };
    let ang = prev(&data.narrow(-1, 0, 1)).cumsum(-2, None);
    let zero = ang.zeros_like();
    let quat = Tensor::cat(
        &[
            ang.cos(),
            zero.shallow_clone(),
            ang.sin(),
            zero.shallow_clone(),
        ],
        -1,
    );

    let vel = prev(&data.narrow(-1, 1, 2));
    let vel = Tensor::cat(&[vel.narrow(-1, 0, 1), zero, vel.narrow(-1, 1, 1)], -1);
    let xz = qrot(&qinv(&quat), &vel).cumsum(-2, None);
    let pos = Tensor::cat(
        &[
            xz.narrow(-1, 0, 1),
            data.narrow(-1, 3, 1),
            xz.narrow(-1, 2, 1),
        ],
        -1,
    );
    (quat, pos)
}

/// Joint positions `[..., T, J, 3]` (metres, y up) from un-normalised features `[..., T, F]`
/// (`recover_from_ric`): the rotation-invariant joint coordinates are turned back by the root
/// heading and moved to the root's xz; the root itself comes from [`recover_root_rot_pos`].
///
/// Panics if the last dimension is not `skel.feature_dim()` or there are no frames (callers
/// validate user input first).
pub fn recover_from_ric(features: &Tensor, skel: &Skeleton) -> Tensor {
    let size = features.size();
    let layout = FeatureLayout::of(skel);
    assert!(
        size.len() >= 2 && size[size.len() - 1] == layout.dim as i64 && size[size.len() - 2] > 0,
        "recover_from_ric: expected features [..., T>0, {}], got {size:?}",
        layout.dim
    );
    let (quat, root) = recover_root_rot_pos(features);
    let mut shape = size[..size.len() - 1].to_vec();
    shape.extend([skel.num_joints() as i64 - 1, 3]);
    let ric = features
        .narrow(-1, layout.ric.start as i64, layout.ric.len() as i64)
        .reshape(shape);
    let rotated = qrot(&qinv(&quat).unsqueeze(-2), &ric);
    // Add the root's xz (not its y: ric heights are absolute).
    let xz_mask = Tensor::from_slice(&[1.0f32, 0.0, 1.0])
        .to_kind(root.kind())
        .to_device(root.device());
    let joints = rotated + (&root * xz_mask).unsqueeze(-2);
    Tensor::cat(&[root.unsqueeze(-2), joints], -2)
}

/// [`recover_from_ric`] for one motion `[T, F]` on the CPU, as one fused loop (no autograd): the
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
    use std::path::PathBuf;
    use tch::Kind;

    fn shared(rel: &str) -> Option<PathBuf> {
        let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../shared")
            .join(rel);
        if p.exists() {
            Some(p)
        } else {
            eprintln!("skipping: {} is absent", p.display());
            None
        }
    }

    #[test]
    fn reproduces_humanml3d_new_joints() {
        let (Some(f), Some(j)) = (
            shared("reference/humanml3d/new_joint_vecs/012314.npy"),
            shared("reference/humanml3d/new_joints/012314.npy"),
        ) else {
            return;
        };
        let feats = Tensor::try_from(read_npy(f).unwrap()).unwrap();
        let want = Tensor::try_from(read_npy(j).unwrap()).unwrap();
        let got = recover_from_ric(&feats, &T2M);
        assert_eq!(got.size(), want.size());
        let err = (&got - &want).abs().max().double_value(&[]);
        assert!(err < 1e-4, "max abs error {err} m");

        // Batched: the same motion twice (second copy in double precision) gives the same joints.
        let batch = Tensor::stack(&[&feats, &feats], 0).to_kind(Kind::Double);
        let b = recover_from_ric(&batch, &T2M);
        assert_eq!(b.size(), vec![2, 170, 22, 3]);
        let err = (b.select(0, 1) - &want.to_kind(Kind::Double))
            .abs()
            .max()
            .double_value(&[]);
        assert!(err < 1e-4, "batched max abs error {err} m");
    }

    #[test]
    fn is_differentiable() {
        tch::manual_seed(1);
        let x = (Tensor::randn(
            [2, 8, T2M.feature_dim() as i64],
            (Kind::Float, tch::Device::Cpu),
        ) * 0.1)
            .set_requires_grad(true);
        let joints = recover_from_ric(&x, &T2M);
        joints.select(-1, 1).sum(None).backward();
        let g = x.grad();
        // Heights depend on root_y (index 3) with gradient 1 per joint of that frame... except the
        // ric heights, which are absolute, so d(sum of y)/d(root_y) is exactly 1.
        let gy = g.select(-1, 3);
        assert!((gy - 1.0).abs().max().double_value(&[]) < 1e-6);
        assert!(g.abs().sum(None).double_value(&[]) > 0.0);
    }

    #[test]
    fn array_version_equals_tensor_version() {
        tch::manual_seed(2);
        let x = Tensor::randn(
            [150, T2M.feature_dim() as i64],
            (Kind::Float, tch::Device::Cpu),
        ) * 0.3;
        let want: ndarray::ArrayD<f32> = (&recover_from_ric(&x, &T2M)).try_into().unwrap();
        let xa: ndarray::ArrayD<f32> = (&x).try_into().unwrap();
        let xa = xa.into_dimensionality::<ndarray::Ix2>().unwrap();
        let got = recover_from_ric_array(xa.view(), &T2M).into_dyn();
        let err = (&got - &want).mapv(f32::abs).fold(0.0f32, |m, &v| m.max(v));
        assert!(err < 1e-4, "max abs difference {err}");
    }
}
