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

/// Smooths root position, root orientation and joints of `traj` with a Gaussian of `sigma_s`
/// seconds (no-op below a tenth of a frame or for fewer than 3 frames). FK link positions are
/// left stale: measure the result again.
pub fn smooth(traj: &mut Trajectory, sigma_s: f64) {
    let n = traj.frames.len();
    let sigma_frames = sigma_s * traj.fps;
    if n < 3 || sigma_frames < 0.1 {
        return;
    }
    let old = traj.frames.clone();
    let rot: Vec<UnitQuaternion<f64>> = old.iter().map(|f| f.root.isometry().rotation).collect();
    for (k, f) in traj.frames.iter_mut().enumerate() {
        let w = weights(k, n, sigma_frames);
        let mut p = [0.0; 3];
        let mut tangent = Vector3::zeros();
        for q in &mut f.positions {
            *q = 0.0;
        }
        for &(j, wj) in &w {
            for (pa, oa) in p.iter_mut().zip(&old[j].root.position) {
                *pa += wj * oa;
            }
            tangent += wj * (rot[k].inverse() * rot[j]).scaled_axis();
            for (q, qj) in f.positions.iter_mut().zip(&old[j].positions) {
                *q += wj * qj;
            }
        }
        f.root.position = p;
        let r = rot[k] * UnitQuaternion::from_scaled_axis(tangent);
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

    #[test]
    fn weights_have_unit_mass_at_the_ends() {
        for k in [0, 1, 10, 19] {
            let s: f64 = weights(k, 20, 1.55).iter().map(|(_, w)| w).sum();
            assert!((s - 1.0).abs() < 1e-12);
        }
    }
}
