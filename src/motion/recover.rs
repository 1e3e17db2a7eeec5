//! Features -> joint positions on tch tensors: HumanML3D / MDM `recover_root_rot_pos` and
//! `recover_from_ric` (`motion_process.py`). Batched over any leading dimensions, on any device,
//! differentiable (built from out-of-place ops only), in the features' float kind.
use super::features::FeatureLayout;
use super::quaternion::{qinv, qrot};
use super::skeleton::Skeleton;
pub use reindiffuse_core::motion::recover::recover_from_ric_array;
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
