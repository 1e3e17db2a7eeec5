//! Joints -> features: HumanML3D `process_file` (`motion_representation.ipynb`, MDM
//! `motion_process.py`). The steps, in order:
//! 1. uniform skeleton: inverse kinematics on the source joints, forward kinematics with the
//!    skeleton's target bone lengths, root trajectory scaled by the leg-length ratio;
//! 2. floor at y = 0, first root at the xz origin, first pose facing +Z ([`canonicalize`]);
//! 3. foot contacts (squared per-frame displacement below [`FOOT_CONTACT_THRESHOLD`]);
//! 4. local rotations by inverse kinematics with a smoothed heading (cont6d), root heading and
//!    velocities, rotation-invariant positions and local velocities ([`features_of_canonical`]).
//!
//! Runs on f64 tensors on the CPU with the same quaternion ops as [`super::recover`].
use super::quaternion::{cross, qbetween, qinv, qmul, qrot, quaternion_to_cont6d};
use super::skeleton::Skeleton;
use anyhow::{ensure, Result};
use ndarray::{Array2, Array3};
use tch::{Kind, Tensor};

/// Foot contact threshold of HumanML3D (`feet_thre = 0.002`), compared with the *squared*
/// per-frame displacement of each foot joint (m² per frame²).
pub const FOOT_CONTACT_THRESHOLD: f64 = 0.002;
/// Width (frames) of the Gaussian that smooths the heading for the joint rotations
/// (`gaussian_filter1d(forward, 20, mode="nearest")` in `inverse_kinematics_np`).
pub const HEADING_SMOOTH_SIGMA_FRAMES: f64 = 20.0;

/// HumanML3D features `[T-1, F]` of joint positions `[T, J, 3]` (metres, y up, any placement,
/// any bone lengths) on `skel` (`process_file`). Errors on a wrong shape, fewer than 2 frames or
/// non-finite values.
///
/// Recovering the result ([`super::recover::recover_from_ric`]) gives the first `T-1` frames of
/// [`canonicalize`]`(joints)`: the input moved onto `skel`'s bone lengths, the floor, the origin
/// and facing +Z.
pub fn joints_to_features(joints: &Array3<f32>, skel: &Skeleton) -> Result<Array2<f32>> {
    let canon = canonical_tensor(joints, skel)?;
    to_array2(&features_of_canonical(&canon, skel))
}

/// The canonical joints `[T, J, 3]` the features describe (`global_positions` in
/// `process_file`): uniform skeleton, floor at 0, first root at the xz origin, facing +Z.
pub fn canonicalize(joints: &Array3<f32>, skel: &Skeleton) -> Result<Array3<f32>> {
    let canon = canonical_tensor(joints, skel)?;
    let v = Vec::<f32>::try_from(canon.to_kind(Kind::Float).reshape([-1]))?;
    Ok(Array3::from_shape_vec(joints.raw_dim(), v)?)
}

fn canonical_tensor(joints: &Array3<f32>, skel: &Skeleton) -> Result<Tensor> {
    let (t, j, c) = joints.dim();
    ensure!(
        j == skel.num_joints() && c == 3,
        "expected joints [T, {}, 3] for the {} skeleton, got [{t}, {j}, {c}]",
        skel.num_joints(),
        skel.name
    );
    ensure!(t >= 2, "need at least 2 frames, got {t}");
    ensure!(
        joints.iter().all(|x| x.is_finite()),
        "joints contain NaN or infinite values"
    );
    let p = Tensor::from_slice(joints.as_standard_layout().as_slice().unwrap())
        .reshape([t as i64, j as i64, 3])
        .to_kind(Kind::Double);
    let p = uniform_skeleton(&p, skel);
    // Floor at 0, first root at the xz origin.
    let floor = p.select(-1, 1).min().double_value(&[]);
    let root0 = p.get(0).get(0).double_value(&[0]);
    let root2 = p.get(0).get(0).double_value(&[2]);
    let p = p - vec3(root0, floor, root2);
    // First pose facing +Z (process_file's order: right - left hip + right - left shoulder).
    let [rh, lh, rs, ls] = skel.face_joints.map(|i| p.get(0).get(i as i64));
    let forward = unit(&cross(&vec3(0.0, 1.0, 0.0), &(rh - lh + rs - ls)));
    let q = qbetween(&forward, &vec3(0.0, 0.0, 1.0));
    Ok(qrot(&q, &p))
}

/// Features `[T-1, F]` of canonical joints `[T, J, 3]` (f64): the body of `process_file` after
/// [`canonicalize`] (`get_cont6d_params`, `get_rifke`, `foot_detect`).
pub fn features_of_canonical(p: &Tensor, skel: &Skeleton) -> Tensor {
    let t = p.size()[0];
    let head = |x: &Tensor| x.narrow(0, 0, t - 1);
    let tail = |x: &Tensor| x.narrow(0, 1, t - 1);

    // Foot contacts (foot_detect): squared displacement below the threshold.
    let contact = |feet: [usize; 2]| {
        let idx = Tensor::from_slice(&feet.map(|f| f as i64));
        let f = p.index_select(1, &idx);
        let d = tail(&f) - head(&f);
        (&d * &d)
            .sum_dim_intlist(-1, false, None)
            .lt(FOOT_CONTACT_THRESHOLD)
            .to_kind(Kind::Double)
    };

    // Local rotations with the smoothed heading; r_rot is the root (heading) quaternion.
    let quat = inverse_kinematics(p, skel, true);
    let cont6d = quaternion_to_cont6d(&quat);
    let r_rot = quat.select(1, 0);
    let root = p.select(1, 0);
    let velocity = qrot(&tail(&r_rot), &(tail(&root) - head(&root)));
    let r_vel = qmul(&tail(&r_rot), &qinv(&head(&r_rot)));
    // arcsin of the half-angle sine. HumanML3D takes `arcsin(q.y)`; we take the representative
    // with w >= 0 first, which is the same whenever HumanML3D is right and keeps the heading
    // correct when it turns through facing -Z (there the relative quaternion has w < 0).
    let w_sign = r_vel.select(-1, 0).ge(0.0).to_kind(Kind::Double) * 2.0 - 1.0;
    let r_vel = (r_vel.select(-1, 2) * w_sign).asin().unsqueeze(-1);

    // Rotation-invariant coordinates (get_rifke): root xz removed, heading removed.
    let root_xz = root.unsqueeze(1) * vec3(1.0, 0.0, 1.0);
    let ric = qrot(&r_rot.unsqueeze(1), &(p - root_xz));
    let root_y = ric.select(1, 0).narrow(-1, 1, 1);
    let local_vel = qrot(&head(&r_rot).unsqueeze(1), &(tail(p) - head(p)));

    let flat = |x: Tensor| x.reshape([t - 1, -1]);
    Tensor::cat(
        &[
            r_vel,
            velocity.select(-1, 0).unsqueeze(-1),
            velocity.select(-1, 2).unsqueeze(-1),
            head(&root_y),
            flat(head(&ric).narrow(1, 1, skel.num_joints() as i64 - 1)),
            flat(head(&cont6d).narrow(1, 1, skel.num_joints() as i64 - 1)),
            flat(local_vel),
            contact(skel.left_foot),
            contact(skel.right_foot),
        ],
        -1,
    )
}

/// `uniform_skeleton`: the same motion on `skel`'s bone lengths. Local rotations come from
/// inverse kinematics (unsmoothed heading), the root trajectory is scaled by the ratio of the
/// leg lengths (`scale_joints`) of the target and of the first source frame.
fn uniform_skeleton(p: &Tensor, skel: &Skeleton) -> Tensor {
    let bone = |j: usize| {
        let parent = skel.parents[j].unwrap_or(0);
        (p.get(0).get(j as i64) - p.get(0).get(parent as i64))
            .norm()
            .double_value(&[])
    };
    let [a, b] = skel.scale_joints;
    let scale = (skel.bone_lengths_m[a] + skel.bone_lengths_m[b]) as f64 / (bone(a) + bone(b));
    let quat = inverse_kinematics(p, skel, false);
    forward_kinematics(&quat, &(p.select(1, 0) * scale), skel)
}

/// `Skeleton.inverse_kinematics_np`: per-joint local quaternions `[T, J, 4]`; joint 0 holds the
/// heading (the rotation taking the body's forward to +Z, identity in frame 0). Each chain starts
/// from the heading, as in HumanML3D (also for the arm chains that start at the spine).
pub fn inverse_kinematics(p: &Tensor, skel: &Skeleton, smooth_heading: bool) -> Tensor {
    let t = p.size()[0];
    // HumanML3D unpacks face_joint_idx here as (l_hip, r_hip, sdr_r, sdr_l) while process_file
    // uses (r_hip, l_hip, ...): the hip term has the opposite sign to process_file's. Kept as is,
    // since every HumanML3D feature file was made this way.
    let [fj0, fj1, rs, ls] = skel.face_joints.map(|i| p.select(1, i as i64));
    let across = unit(&(fj1 - fj0 + rs - ls));
    let mut forward = cross(&vec3(0.0, 1.0, 0.0), &across);
    if smooth_heading {
        forward = gaussian_filter1d_nearest(&forward, HEADING_SMOOTH_SIGMA_FRAMES);
    }
    let root_quat = qbetween(&unit(&forward), &vec3(0.0, 0.0, 1.0));
    let identity = Tensor::from_slice(&[1.0f64, 0.0, 0.0, 0.0]).unsqueeze(0);
    let root_quat = Tensor::cat(&[identity, root_quat.narrow(0, 1, t - 1)], 0);

    let mut quat: Vec<Option<Tensor>> = (0..skel.num_joints()).map(|_| None).collect();
    quat[0] = Some(root_quat.shallow_clone());
    for chain in skel.kinematic_chain {
        let mut r = root_quat.shallow_clone();
        for w in chain.windows(2) {
            let u = Tensor::from_slice(&skel.raw_offsets[w[1]].map(f64::from));
            let v = unit(&(p.select(1, w[1] as i64) - p.select(1, w[0] as i64)));
            let local = qmul(&qinv(&r), &qbetween(&u, &v));
            r = qmul(&r, &local);
            quat[w[1]] = Some(local);
        }
    }
    Tensor::stack(&quat.into_iter().map(Option::unwrap).collect::<Vec<_>>(), 1)
}

/// `Skeleton.forward_kinematics_np`: joint positions `[T, J, 3]` from local quaternions
/// `[T, J, 4]` and root positions `[T, 3]`, with `skel`'s offsets.
pub fn forward_kinematics(quat: &Tensor, root: &Tensor, skel: &Skeleton) -> Tensor {
    let mut pos: Vec<Option<Tensor>> = (0..skel.num_joints()).map(|_| None).collect();
    pos[0] = Some(root.shallow_clone());
    let offsets = skel.offsets_m();
    for chain in skel.kinematic_chain {
        let mut r = quat.select(1, 0);
        for w in chain.windows(2) {
            r = qmul(&r, &quat.select(1, w[1] as i64));
            let off = Tensor::from_slice(&offsets[w[1]].map(f64::from));
            let parent = pos[w[0]].as_ref().expect("chains list parents first");
            pos[w[1]] = Some(qrot(&r, &off) + parent);
        }
    }
    Tensor::stack(&pos.into_iter().map(Option::unwrap).collect::<Vec<_>>(), 1)
}

/// `scipy.ndimage.gaussian_filter1d(x, sigma, axis=0, mode="nearest")` (truncate 4.0) of a
/// `[T, C]` f64 tensor.
fn gaussian_filter1d_nearest(x: &Tensor, sigma: f64) -> Tensor {
    let radius = (4.0 * sigma + 0.5) as i64;
    let w: Vec<f64> = (-radius..=radius)
        .map(|k| (-0.5 * (k as f64 / sigma).powi(2)).exp())
        .collect();
    let total: f64 = w.iter().sum();
    let (t, c) = (x.size()[0], x.size()[1]);
    let v = Vec::<f64>::try_from(x.contiguous().reshape([-1])).expect("f64 tensor");
    let mut out = vec![0.0; v.len()];
    for i in 0..t {
        for (k, wk) in w.iter().enumerate() {
            let src = (i + k as i64 - radius).clamp(0, t - 1);
            for ch in 0..c {
                out[(i * c + ch) as usize] += wk / total * v[(src * c + ch) as usize];
            }
        }
    }
    Tensor::from_slice(&out).reshape([t, c])
}

fn vec3(x: f64, y: f64, z: f64) -> Tensor {
    Tensor::from_slice(&[x, y, z])
}

fn unit(t: &Tensor) -> Tensor {
    t / t.norm_scalaropt_dim(2, [-1i64].as_slice(), true)
}

fn to_array2(t: &Tensor) -> Result<Array2<f32>> {
    let (r, c) = (t.size()[0] as usize, t.size()[1] as usize);
    let v = Vec::<f32>::try_from(t.to_kind(Kind::Float).contiguous().reshape([-1]))?;
    Ok(Array2::from_shape_vec((r, c), v)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::{
        features::FeatureLayout, io::read_npy, recover::recover_from_ric, skeleton::T2M,
    };
    use ndarray::{s, Ix2, Ix3};
    use std::path::{Path, PathBuf};

    fn shared(rel: &str) -> Option<PathBuf> {
        let p = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../shared/reference")
            .join(rel);
        p.exists().then_some(p).or_else(|| {
            eprintln!("skipping: {rel} is absent from ../shared/reference");
            None
        })
    }

    fn joints(p: &Path) -> Array3<f32> {
        read_npy(p).unwrap().into_dimensionality::<Ix3>().unwrap()
    }

    fn max_abs(
        a: ndarray::ArrayView<f32, impl ndarray::Dimension>,
        b: ndarray::ArrayView<f32, impl ndarray::Dimension>,
    ) -> f32 {
        a.iter()
            .zip(b.iter())
            .fold(0.0, |m, (x, y)| m.max((x - y).abs()))
    }

    /// joints -> features -> joints reproduces the canonical joints (all `T-1` frames).
    fn round_trip_error(j: &Array3<f32>) -> f32 {
        let feats = joints_to_features(j, &T2M).unwrap();
        assert_eq!(feats.dim(), (j.dim().0 - 1, 263));
        let rec = recover_from_ric(&Tensor::try_from(&feats).unwrap(), &T2M);
        let rec: Array3<f32> = (&rec)
            .try_into()
            .map(|a: ndarray::ArrayD<f32>| a.into_dimensionality().unwrap())
            .unwrap();
        let canon = canonicalize(j, &T2M).unwrap();
        max_abs(rec.view(), canon.slice(s![..-1, .., ..]))
    }

    #[test]
    fn round_trip_on_real_humanml3d_motion() {
        let Some(p) = shared("humanml3d/new_joints/012314.npy") else {
            return;
        };
        let j = joints(&p);
        let err = round_trip_error(&j);
        assert!(err < 1e-3, "round trip error {err} m");
        // The sample is already on the t2m skeleton, at the origin and facing +Z, so the
        // canonical joints are the input lowered onto the floor.
        let canon = canonicalize(&j, &T2M).unwrap();
        let floor = j.slice(s![.., .., 1]).fold(f32::INFINITY, |m, &y| m.min(y));
        let mut lowered = j.clone();
        lowered.slice_mut(s![.., .., 1]).mapv_inplace(|y| y - floor);
        let err = max_abs(canon.view(), lowered.view());
        assert!(err < 1e-3, "canonical vs input {err} m");
    }

    #[test]
    fn features_match_humanml3d_processing() {
        let (Some(jp), Some(fp)) = (
            shared("humanml3d/new_joints/012314.npy"),
            shared("humanml3d/new_joint_vecs/012314.npy"),
        ) else {
            return;
        };
        let ours = joints_to_features(&joints(&jp), &T2M).unwrap();
        let theirs = read_npy(fp).unwrap().into_dimensionality::<Ix2>().unwrap();
        let l = FeatureLayout::of(&T2M);
        // HumanML3D processed one more frame (lost on recovery), which shifts the floor and the
        // end of the smoothed heading: compare away from the end and heights up to the shift.
        let n = ours.nrows() - 40;
        let part =
            |a: &Array2<f32>, r: &std::ops::Range<usize>| a.slice(s![..n, r.clone()]).to_owned();
        for (name, r, tol) in [
            ("root_rot_vel", &l.root_rot_vel, 1e-4),
            ("root_lin_vel", &l.root_lin_vel, 1e-4),
            ("rot6d", &l.rot6d, 2e-3),
            ("local_vel", &l.local_vel, 1e-4),
        ] {
            let err = max_abs(part(&ours, r).view(), part(&theirs, r).view());
            eprintln!("{name}: {err}");
            assert!(err < tol, "{name}: max abs difference {err}");
        }
        let dy = ours[[0, 3]] - theirs[[0, 3]];
        let ric = |a: &Array2<f32>| {
            a.slice(s![..n, l.ric.clone()])
                .to_owned()
                .into_shape_with_order((n, 21, 3))
                .unwrap()
        };
        let (mut a, b) = (ric(&ours), ric(&theirs));
        a.slice_mut(s![.., .., 1]).mapv_inplace(|y| y - dy);
        let err = max_abs(a.view(), b.view());
        eprintln!("ric: {err} (floor shift {dy})");
        assert!(err < 1e-3, "ric: {err}");
        let contacts = part(&ours, &l.foot_contact);
        let agree = contacts
            .iter()
            .zip(part(&theirs, &l.foot_contact).iter())
            .filter(|(a, b)| a == b)
            .count();
        assert!(
            agree as f32 >= 0.97 * contacts.len() as f32,
            "foot contacts agree on {agree}/{}",
            contacts.len()
        );
    }

    #[test]
    fn round_trip_on_mdm_outputs() {
        let Some(dir) = shared("mdm_outputs") else {
            return;
        };
        let mut files: Vec<_> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "npy"))
            .collect();
        files.sort();
        assert!(!files.is_empty());
        for f in files {
            let err = round_trip_error(&joints(&f));
            eprintln!("{}: {err}", f.display());
            assert!(err < 1e-3, "{}: round trip error {err} m", f.display());
        }
    }

    #[test]
    fn rejects_bad_joints() {
        let e = joints_to_features(&Array3::zeros((5, 21, 3)), &T2M)
            .unwrap_err()
            .to_string();
        assert!(e.contains("[T, 22, 3]"), "{e}");
        assert!(joints_to_features(&Array3::zeros((1, 22, 3)), &T2M)
            .unwrap_err()
            .to_string()
            .contains("2 frames"));
        let mut j = Array3::<f32>::ones((4, 22, 3));
        j[[2, 3, 1]] = f32::NAN;
        assert!(joints_to_features(&j, &T2M)
            .unwrap_err()
            .to_string()
            .contains("NaN"));
    }
}
