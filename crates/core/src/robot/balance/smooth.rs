//! Zero-phase Gaussian smoothing of a trajectory at its output rate, so that its accelerations are
//! the motion's and not the resampling's: the IK runs at the motion's 20 fps and the output is
//! interpolated to the tracker's rate (root position linearly, joints by C1 cubics), which leaves
//! acceleration spikes at every input frame (on the G1 at 50 Hz the root's vertical acceleration
//! exceeded g on 5 % of frames of a plain walk). A dynamics check then sees forces no robot could
//! make.
//!
//! The kernel is positive with unit mass, so a smoothed joint never leaves the range of its
//! samples (hence its position limits) and never moves faster than its fastest sample
//! difference (hence its velocity limits); its width is Winter's 6 Hz cut-off for human movement
//! kinematics ("Biomechanics and Motor Control of Human Movement", 4th ed., sec. 2.2.4.4).
//! Orientations are averaged in the tangent space of each frame's own rotation.

use nalgebra::{UnitQuaternion, Vector3};

use super::super::retarget::Trajectory;

/// The Gaussian's standard deviation, seconds: its −3 dB point `sqrt(ln 2 / 2) / (π σ)` is 6 Hz.
pub const SMOOTHING_SIGMA_S: f64 = 0.031;

/// The kernel is cut at this many standard deviations (and renormalised at the ends).
pub const KERNEL_HALF_WIDTH_SIGMAS: f64 = 3.0;

/// Normalised weights of the frames around `k` (truncated at the ends), as `(index, weight)`.
fn weights(k: usize, n: usize, sigma_frames: f64) -> Vec<(usize, f64)> {
    let half = (KERNEL_HALF_WIDTH_SIGMAS * sigma_frames).ceil() as usize;
    let lo = k.saturating_sub(half);
    let hi = (k + half).min(n - 1);
    let mut w: Vec<(usize, f64)> = (lo..=hi)
        .map(|j| {
            let d = (j as f64 - k as f64) / sigma_frames;
            (j, (-0.5 * d * d).exp())
        })
        .collect();
    let sum: f64 = w.iter().map(|(_, v)| v).sum();
    for (_, v) in &mut w {
        *v /= sum;
    }
    w
}

/// The Gaussian weights of the offsets `-half..=half` frames, normalised.
fn kernel(sigma_frames: f64) -> Vec<(i64, f64)> {
    let half = (KERNEL_HALF_WIDTH_SIGMAS * sigma_frames).ceil() as i64;
    let mut w: Vec<(i64, f64)> = (-half..=half)
        .map(|d| {
            let x = d as f64 / sigma_frames;
            (d, (-0.5 * x * x).exp())
        })
        .collect();
    let sum: f64 = w.iter().map(|(_, v)| v).sum();
    for (_, v) in &mut w {
        *v /= sum;
    }
    w
}

/// Sample `j` of `x` continued past the ends by point reflection through the end sample
/// (`x[-j] = 2 x[0] - x[j]`): a motion still moving when the clip ends keeps its velocity
/// under the kernel, where truncating the kernel would lag behind and decelerate it into the
/// last frame (on the G1 a walk's last 0.1 s asked for 5 m/s^2 the motion does not have).
fn reflected(x: &[f64], j: i64) -> f64 {
    let last = x.len() as i64 - 1;
    if j < 0 {
        2.0 * x[0] - x[(-j).min(last) as usize]
    } else if j > last {
        2.0 * x[last as usize] - x[(2 * last - j).max(0) as usize]
    } else {
        x[j as usize]
    }
}

/// Sample `k` of `x` under the kernel `w` ([`kernel`]), the ends continued by [`reflected`].
fn smoothed_at(x: &[f64], w: &[(i64, f64)], k: usize) -> f64 {
    w.iter()
        .map(|&(d, wd)| wd * reflected(x, k as i64 + d))
        .sum()
}

/// The series `x` (samples at `fps`) smoothed as [`smooth`] smooths each root coordinate: the
/// Gaussian of `sigma_s` seconds, the ends continued by point reflection; unchanged where
/// [`smooth`] leaves a trajectory unchanged (fewer than 3 samples, under a tenth of a frame).
/// It is linear in `x`: the balance filter builds its shift basis from it.
pub fn smooth_series(x: &[f64], fps: f64, sigma_s: f64) -> Vec<f64> {
    let sigma_frames = sigma_s * fps;
    if x.len() < 3 || sigma_frames < 0.1 {
        return x.to_vec();
    }
    let w = kernel(sigma_frames);
    (0..x.len()).map(|k| smoothed_at(x, &w, k)).collect()
}

/// Smooths root position, root orientation and joints of `traj` with a Gaussian of `sigma_s`
/// seconds (no-op below a tenth of a frame or for fewer than 3 frames), the ends continued by
/// point reflection (`reflected`); each joint is held within the range of its own samples
/// (so within its position limits), which the reflection could leave. FK link positions are
/// left stale: measure the result again.
pub fn smooth(traj: &mut Trajectory, sigma_s: f64) {
    let n = traj.frames.len();
    let sigma_frames = sigma_s * traj.fps;
    if n < 3 || sigma_frames < 0.1 {
        return;
    }
    let w = kernel(sigma_frames);
    let rot: Vec<UnitQuaternion<f64>> = traj
        .frames
        .iter()
        .map(|f| f.root.isometry().rotation)
        .collect();
    // One series per root coordinate and per joint.
    let dofs = traj.frames[0].positions.len();
    let series = |get: &dyn Fn(&super::super::retarget::TrajFrame) -> f64| -> Vec<f64> {
        traj.frames.iter().map(get).collect()
    };
    let root: Vec<Vec<f64>> = (0..3).map(|a| series(&|f| f.root.position[a])).collect();
    let joints: Vec<Vec<f64>> = (0..dofs).map(|d| series(&|f| f.positions[d])).collect();
    let range: Vec<[f64; 2]> = joints
        .iter()
        .map(|x| {
            x.iter()
                .fold([f64::INFINITY, f64::NEG_INFINITY], |[lo, hi], v| {
                    [lo.min(*v), hi.max(*v)]
                })
        })
        .collect();
    let at = |x: &[f64], k: usize| -> f64 { smoothed_at(x, &w, k) };
    for (k, f) in traj.frames.iter_mut().enumerate() {
        for (a, x) in root.iter().enumerate() {
            f.root.position[a] = at(x, k);
        }
        for (d, x) in joints.iter().enumerate() {
            f.positions[d] = at(x, k).clamp(range[d][0], range[d][1]);
        }
        // Orientations in the tangent space of the frame's own rotation, the kernel truncated
        // at the ends (and renormalised).
        let mut tangent = Vector3::zeros();
        let mut mass = 0.0;
        for &(d, wd) in &w {
            let j = k as i64 + d;
            if (0..n as i64).contains(&j) {
                tangent += wd * (rot[k].inverse() * rot[j as usize]).scaled_axis();
                mass += wd;
            }
        }
        let r = rot[k] * UnitQuaternion::from_scaled_axis(tangent / mass);
        let c = r.coords;
        f.root.orientation = [c.x, c.y, c.z, c.w];
    }
}

/// A smooth envelope of per-frame lifts (metres, ≥ 0): the running maximum over the kernel's
/// width, then the kernel itself, so every frame is lifted at least by its own value (the kernel
/// is truncated at the same width) and the lift has no step.
pub fn smooth_envelope(lift_m: &[f64], fps: f64, sigma_s: f64) -> Vec<f64> {
    let n = lift_m.len();
    let sigma_frames = sigma_s * fps;
    if n < 3 || sigma_frames < 0.1 {
        return lift_m.to_vec();
    }
    let half = (KERNEL_HALF_WIDTH_SIGMAS * sigma_frames).ceil() as usize;
    let running: Vec<f64> = (0..n)
        .map(|k| {
            lift_m[k.saturating_sub(half)..=(k + half).min(n - 1)]
                .iter()
                .copied()
                .fold(0.0, f64::max)
        })
        .collect();
    (0..n)
        .map(|k| {
            weights(k, n, sigma_frames)
                .iter()
                .map(|&(j, w)| w * running[j])
                .sum()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_envelope_covers_every_lift_without_steps() {
        let mut lift = vec![0.0; 60];
        lift[30] = 0.005;
        lift[31] = 0.004;
        let e = smooth_envelope(&lift, 50.0, SMOOTHING_SIGMA_S);
        assert!(e.iter().zip(&lift).all(|(e, l)| e + 1e-12 >= *l));
        let max_step = e
            .windows(2)
            .map(|w| (w[1] - w[0]).abs())
            .fold(0.0, f64::max);
        assert!(max_step < 0.003, "{max_step}");
        assert_eq!(e[0], 0.0);
    }

    /// A root moving at constant velocity keeps it to the last frame (the reflection), and a
    /// joint ramp stays within the range of its samples.
    #[test]
    fn a_steady_motion_is_not_decelerated_at_the_ends() {
        use crate::robot::retarget::{FkError, RootPose, TrajFrame};
        let frames = (0..30)
            .map(|k| TrajFrame {
                t_s: k as f64 / 50.0,
                root: RootPose {
                    position: [0.02 * k as f64, 0.0, 0.8],
                    orientation: [0.0, 0.0, 0.0, 1.0],
                },
                positions: vec![0.01 * k as f64],
                links: vec![],
            })
            .collect();
        let mut traj = Trajectory {
            joint_names: vec!["j".into()],
            link_names: vec![],
            fps: 50.0,
            frames,
            fk_error: FkError::default(),
            limits: None,
        };
        smooth(&mut traj, SMOOTHING_SIGMA_S);
        for (k, f) in traj.frames.iter().enumerate() {
            assert!(
                (f.root.position[0] - 0.02 * k as f64).abs() < 1e-12,
                "frame {k}"
            );
            assert!((0.0..=0.29 + 1e-12).contains(&f.positions[0]), "frame {k}");
        }
        // The joint follows its ramp away from the ends, where the clamp may hold it in.
        assert!((traj.frames[15].positions[0] - 0.15).abs() < 1e-12);
    }

    #[test]
    fn weights_have_unit_mass_at_the_ends() {
        for k in [0, 1, 10, 19] {
            let s: f64 = weights(k, 20, 1.55).iter().map(|(_, w)| w).sum();
            assert!((s - 1.0).abs() < 1e-12);
        }
    }
}
