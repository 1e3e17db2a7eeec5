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

/// GMD-style skate ratio (toe joints, 5 cm, 0.5 m/s, 5-frame window), for development checks
/// only: the project's own metric is `crate::eval::physical::physical_metrics`.
pub fn skate_ratio_dev(joints: ArrayView3<f32>, skel: &Skeleton) -> f64 {
    let (t, _, _) = joints.dim();
    if t < 2 {
        return 0.0;
    }
    let fps = skel.fps as f64;
    let mut skating = vec![false; t - 1];
    for &toe in &[skel.left_foot[1], skel.right_foot[1]] {
        let vel: Vec<f64> = (0..t - 1)
            .map(|f| {
                let dx = joints[[f + 1, toe, 0]] as f64 - joints[[f, toe, 0]] as f64;
                let dz = joints[[f + 1, toe, 2]] as f64 - joints[[f, toe, 2]] as f64;
                (dx * dx + dz * dz).sqrt() * fps
            })
            .collect();
        let n = vel.len() as isize;
        for f in 0..t - 1 {
            let avg: f64 = (-2..=2)
                .map(|o| {
                    let i = f as isize + o;
                    if i >= 0 && i < n {
                        vel[i as usize]
                    } else {
                        0.0
                    }
                })
                .sum::<f64>()
                / 5.0;
            let contact = joints[[f, toe, 1]] < 0.05 && joints[[f + 1, toe, 1]] < 0.05;
            if contact && vel[f] > 0.5 && avg > 0.5 {
                skating[f] = true;
            }
        }
    }
    skating.iter().filter(|&&s| s).count() as f64 / (t - 1) as f64
}
