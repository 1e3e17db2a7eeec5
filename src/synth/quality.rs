//! Kinematic quality of generated joints: bone-length constancy and joint speeds (the
//! physical metrics themselves come from `crate::eval::physical`).
use crate::motion::skeleton::Skeleton;
use ndarray::ArrayView3;

/// Per-motion kinematic statistics.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Kinematics {
    /// Largest standard deviation over time of any bone's length, metres.
    pub bone_std_max_m: f64,
    /// Largest bone-length error against the skeleton's lengths, metres.
    pub bone_err_max_m: f64,
    /// Fastest joint speed between consecutive frames, m/s.
    pub max_speed_m_s: f64,
    /// Lowest joint height, metres.
    pub min_y_m: f64,
}

/// Bone lengths, speeds and the lowest point of `joints` `[T, J, 3]`.
pub fn kinematics(joints: ArrayView3<f32>, skel: &Skeleton) -> Kinematics {
    let (t, nj, _) = joints.dim();
    let mut k = Kinematics {
        min_y_m: f64::INFINITY,
        ..Default::default()
    };
    for jn in 1..nj {
        let p = skel.parents[jn].unwrap();
        let lens: Vec<f64> = (0..t)
            .map(|f| {
                let d: f64 = (0..3)
                    .map(|c| (joints[[f, jn, c]] as f64 - joints[[f, p, c]] as f64).powi(2))
                    .sum();
                d.sqrt()
            })
            .collect();
        let mean = lens.iter().sum::<f64>() / t as f64;
        let var = lens.iter().map(|l| (l - mean).powi(2)).sum::<f64>() / t as f64;
        k.bone_std_max_m = k.bone_std_max_m.max(var.sqrt());
        let target = skel.bone_lengths_m[jn] as f64;
        for l in &lens {
            k.bone_err_max_m = k.bone_err_max_m.max((l - target).abs());
        }
    }
    for f in 0..t {
        for jn in 0..nj {
            k.min_y_m = k.min_y_m.min(joints[[f, jn, 1]] as f64);
            if f + 1 < t {
                let d: f64 = (0..3)
                    .map(|c| (joints[[f + 1, jn, c]] as f64 - joints[[f, jn, c]] as f64).powi(2))
                    .sum();
                k.max_speed_m_s = k.max_speed_m_s.max(d.sqrt() * skel.fps as f64);
            }
        }
    }
    k
}
