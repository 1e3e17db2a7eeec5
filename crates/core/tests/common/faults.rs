//! Planted faults on HumanML3D joint arrays `[T, 22, 3]` (y up), for the ground-scene tests.
use ndarray::Array3;

/// Slides each whole leg (hip to toe) half-way towards the other until the toes are 3 cm apart,
/// on every frame where they are within 5-25 cm (the hip offsets absorb the shift); returns the
/// motion and the frames pushed.
pub fn push_feet_together(j: &Array3<f32>) -> (Array3<f32>, Vec<usize>) {
    let mut bad = j.clone();
    let mut pushed = vec![];
    for t in 0..j.shape()[0] {
        let d: Vec<f32> = (0..3).map(|k| j[[t, 10, k]] - j[[t, 11, k]]).collect();
        let n = (d[0] * d[0] + d[2] * d[2]).sqrt();
        if !(0.05..=0.25).contains(&n) {
            continue;
        }
        pushed.push(t);
        let shift = (n - 0.03) / 2.0;
        for (leg, sign) in [([1, 4, 7, 10], -1.0f32), ([2, 5, 8, 11], 1.0)] {
            for i in leg {
                bad[[t, i, 0]] += sign * d[0] / n * shift;
                bad[[t, i, 2]] += sign * d[2] / n * shift;
            }
        }
    }
    (bad, pushed)
}

/// Puts the left wrist inside the chest on `frames` (2-bone IK keeps the arm's lengths).
pub fn left_hand_in_chest(j: &Array3<f32>, frames: std::ops::Range<usize>) -> Array3<f32> {
    let sk = &reindiffuse_core::motion::skeleton::T2M;
    let mut bad = j.clone();
    for t in frames {
        let v = |i: usize| nalgebra::Vector3::new(j[[t, i, 0]], j[[t, i, 1]], j[[t, i, 2]]);
        let up = nalgebra::Vector3::y();
        let fwd = (v(1) - v(2)).cross(&up).normalize();
        let chest = (v(9) + v(12)) * 0.5 + fwd * 0.02;
        let s = v(16);
        let (l1, l2) = (sk.bone_lengths_m[18], sk.bone_lengths_m[20]);
        let d = (chest - s).norm().min(l1 + l2 - 1e-3);
        let dir = (chest - s).normalize();
        let w = s + dir * d;
        // Elbow: in the plane of the arm and "down", at the law-of-cosines angle.
        let a = ((l1 * l1 + d * d - l2 * l2) / (2.0 * l1 * d))
            .clamp(-1.0, 1.0)
            .acos();
        let pole = (-up - dir * dir.dot(&-up)).normalize();
        let e = s + (dir * a.cos() + pole * a.sin()) * l1;
        for k in 0..3 {
            bad[[t, 18, k]] = e[k];
            bad[[t, 20, k]] = w[k];
        }
    }
    bad
}
