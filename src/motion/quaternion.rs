//! Quaternion operations on tch tensors, `[..., 4]` as `(w, x, y, z)`, broadcasting over leading
//! dimensions, differentiable, on any device and float kind. Mirrors HumanML3D
//! `common/quaternion.py` (`qinv`, `qmul`, `qrot`, `qbetween`, `quaternion_to_cont6d`).
use tch::Tensor;

fn wxyz(q: &Tensor) -> [Tensor; 4] {
    [0, 1, 2, 3].map(|i| q.select(-1, i))
}

/// Inverse of a unit quaternion (its conjugate): `q * [1, -1, -1, -1]`.
pub fn qinv(q: &Tensor) -> Tensor {
    let sign = Tensor::from_slice(&[1.0f32, -1.0, -1.0, -1.0])
        .to_kind(q.kind())
        .to_device(q.device());
    q * sign
}

/// Hamilton product `q ⊗ r` (apply `r`, then `q`).
pub fn qmul(q: &Tensor, r: &Tensor) -> Tensor {
    let [w0, x0, y0, z0] = wxyz(q);
    let [w1, x1, y1, z1] = wxyz(r);
    Tensor::stack(
        &[
            &w0 * &w1 - &x0 * &x1 - &y0 * &y1 - &z0 * &z1,
            &w0 * &x1 + &x0 * &w1 + &y0 * &z1 - &z0 * &y1,
            &w0 * &y1 - &x0 * &z1 + &y0 * &w1 + &z0 * &x1,
            &w0 * &z1 + &x0 * &y1 - &y0 * &x1 + &z0 * &w1,
        ],
        -1,
    )
}

/// Rotates vectors `v` `[..., 3]` by unit quaternions `q` `[..., 4]`:
/// `v + 2 (w (u × v) + u × (u × v))` with `u` the vector part (HumanML3D `qrot`).
pub fn qrot(q: &Tensor, v: &Tensor) -> Tensor {
    let w = q.narrow(-1, 0, 1);
    let u = q.narrow(-1, 1, 3);
    let uv = cross(&u, v);
    let uuv = cross(&u, &uv);
    v + (w * &uv + uuv) * 2.0
}

/// The shortest-arc rotation taking direction `v0` to direction `v1` (HumanML3D `qbetween`):
/// `normalize([|v0||v1| + v0·v1, v0 × v1])`. Its `w` is never negative.
pub fn qbetween(v0: &Tensor, v1: &Tensor) -> Tensor {
    let v = cross(v0, v1);
    let sq = |t: &Tensor| (t * t).sum_dim_intlist(-1, true, None);
    let w = (sq(v0) * sq(v1)).sqrt() + (v0 * v1).sum_dim_intlist(-1, true, None);
    qnormalize(&Tensor::cat(&[w, v], -1))
}

/// `q / |q|`.
pub fn qnormalize(q: &Tensor) -> Tensor {
    q / q.norm_scalaropt_dim(2, [-1i64].as_slice(), true)
}

/// Rotation matrices `[..., 3, 3]` of (not necessarily unit) quaternions (`quaternion_to_matrix`).
pub fn quaternion_to_matrix(q: &Tensor) -> Tensor {
    let [r, i, j, k] = wxyz(q);
    let two_s = (q * q).sum_dim_intlist(-1, false, None).reciprocal() * 2.0;
    let m = Tensor::stack(
        &[
            1.0 - &two_s * (&j * &j + &k * &k),
            &two_s * (&i * &j - &k * &r),
            &two_s * (&i * &k + &j * &r),
            &two_s * (&i * &j + &k * &r),
            1.0 - &two_s * (&i * &i + &k * &k),
            &two_s * (&j * &k - &i * &r),
            &two_s * (&i * &k - &j * &r),
            &two_s * (&j * &k + &i * &r),
            1.0 - &two_s * (&i * &i + &j * &j),
        ],
        -1,
    );
    let mut shape = q.size();
    shape.pop();
    shape.extend([3, 3]);
    m.reshape(shape)
}

/// Continuous 6-D rotations `[..., 6]`: the first two columns of the rotation matrix, column by
/// column (`quaternion_to_cont6d`).
pub fn quaternion_to_cont6d(q: &Tensor) -> Tensor {
    let m = quaternion_to_matrix(q);
    Tensor::cat(&[m.select(-1, 0), m.select(-1, 1)], -1)
}

/// Rotation matrices from continuous 6-D rotations (`cont6d_to_matrix`: Gram-Schmidt on the two
/// columns, the third their cross product).
pub fn cont6d_to_matrix(c: &Tensor) -> Tensor {
    let unit = |t: &Tensor| t / t.norm_scalaropt_dim(2, [-1i64].as_slice(), true);
    let x = unit(&c.narrow(-1, 0, 3));
    let y_raw = c.narrow(-1, 3, 3);
    let z = unit(&cross(&x, &y_raw));
    let y = cross(&z, &x);
    Tensor::stack(&[x, y, z], -1)
}

/// Cross product over the last dimension of two `[..., 3]` tensors, broadcasting the leading
/// dimensions. Written out by component: libtorch's `linalg_cross` is an order of magnitude
/// slower on CPU for many short vectors.
pub fn cross(a: &Tensor, b: &Tensor) -> Tensor {
    let c = |t: &Tensor, i| t.narrow(-1, i, 1);
    let (a0, a1, a2) = (c(a, 0), c(a, 1), c(a, 2));
    let (b0, b1, b2) = (c(b, 0), c(b, 1), c(b, 2));
    Tensor::cat(
        &[
            &a1 * &b2 - &a2 * &b1,
            &a2 * &b0 - &a0 * &b2,
            &a0 * &b1 - &a1 * &b0,
        ],
        -1,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use tch::{Device, Kind};

    fn close(a: &Tensor, b: &Tensor, tol: f64) -> bool {
        (a - b).abs().max().double_value(&[]) < tol
    }

    #[test]
    fn rotations_compose_and_invert() {
        tch::manual_seed(0);
        let q = qnormalize(&Tensor::randn([5, 7, 4], (Kind::Double, Device::Cpu)));
        let r = qnormalize(&Tensor::randn([5, 7, 4], (Kind::Double, Device::Cpu)));
        let v = Tensor::randn([5, 7, 3], (Kind::Double, Device::Cpu));
        // (q ⊗ r) v == q (r v)
        assert!(close(
            &qrot(&qmul(&q, &r), &v),
            &qrot(&q, &qrot(&r, &v)),
            1e-12
        ));
        // q⁻¹ (q v) == v, and rotations keep lengths.
        assert!(close(&qrot(&qinv(&q), &qrot(&q, &v)), &v, 1e-12));
        let n = |t: &Tensor| t.norm_scalaropt_dim(2, [-1i64].as_slice(), false);
        assert!(close(&n(&qrot(&q, &v)), &n(&v), 1e-12));
        // The matrix form agrees with qrot, and cont6d -> matrix recovers it.
        let m = quaternion_to_matrix(&q);
        assert!(close(
            &m.matmul(&v.unsqueeze(-1)).squeeze_dim(-1),
            &qrot(&q, &v),
            1e-12
        ));
        assert!(close(
            &cont6d_to_matrix(&quaternion_to_cont6d(&q)),
            &m,
            1e-12
        ));
    }

    #[test]
    fn qbetween_maps_v0_onto_v1() {
        let v0 = Tensor::from_slice(&[1.0f64, 0.0, 0.0, 0.3, 2.0, -1.0]).reshape([2, 3]);
        let v1 = Tensor::from_slice(&[0.0f64, 0.0, 2.0, -1.0, 0.5, 0.5]).reshape([2, 3]);
        let q = qbetween(&v0, &v1);
        let unit = |t: &Tensor| t / t.norm_scalaropt_dim(2, [-1i64].as_slice(), true);
        assert!(close(&unit(&qrot(&q, &v0)), &unit(&v1), 1e-12));
        assert!(q.select(-1, 0).min().double_value(&[]) >= 0.0);
        // Broadcasting: one target for many vectors.
        let z = Tensor::from_slice(&[0.0f64, 0.0, 1.0]);
        assert_eq!(qbetween(&v0, &z).size(), vec![2, 4]);
    }
}
