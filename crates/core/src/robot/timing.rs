//! Output rate and joint velocity limits of a [`Trajectory`]: resampling (root: linear position
//! and slerp; joints: monotone C1 cubic, Fritsch-Carlson PCHIP, so a joint never leaves the range
//! its samples span, hence never its limits) and a rate limiter that holds every joint within
//! its URDF velocity limit at the output rate, with a report of what it had to do.

use anyhow::{bail, Result};
use nalgebra::{Quaternion, Unit, UnitQuaternion, Vector3};
use ndarray::{Array3, ArrayView3};
use serde::Serialize;

use super::model::Robot;
use super::retarget::{RootPose, TrajFrame, Trajectory};

/// Joint limits as the output meets them.
#[derive(Debug, Clone, Default, Serialize, PartialEq)]
pub struct LimitReport {
    /// Frames per second the velocities are measured at.
    pub rate_hz: f64,
    /// Joint values outside their position limits (should be 0).
    pub position_violations: usize,
    /// Largest `|dq/dt| / v_max` over joints and frames (<= 1 honours every limit).
    pub max_velocity_ratio: f64,
    /// The joint of that maximum.
    pub worst_joint: String,
    /// Joint values the rate limiter had to hold back ([`limit_velocity`]).
    pub velocity_limited: usize,
}

/// Times of a resampling from `fps` to `rate_hz` over `frames` frames: `k / rate_hz` up to the
/// last input frame's time.
pub fn resampled_times(frames: usize, fps: f64, rate_hz: f64) -> Result<Vec<f64>> {
    if !(rate_hz > 0.0 && rate_hz.is_finite()) {
        bail!("--rate must be positive, got {rate_hz}");
    }
    let end = (frames.max(1) - 1) as f64 / fps;
    let n = (end * rate_hz + 1e-9).floor() as usize + 1;
    Ok((0..n).map(|k| k as f64 / rate_hz).collect())
}

/// Interval index and fraction of time `t` in samples at `fps`.
fn locate(t: f64, fps: f64, frames: usize) -> (usize, f64) {
    let x = t * fps;
    let i = (x.floor() as usize).min(frames.saturating_sub(2));
    (i, (x - i as f64).clamp(0.0, 1.0))
}

/// Linear interpolation of per-frame point sets (targets) at the resampled times.
pub fn resample_points(
    points: &[Vec<Vector3<f64>>],
    fps: f64,
    times: &[f64],
) -> Vec<Vec<Vector3<f64>>> {
    if points.len() < 2 {
        return times.iter().map(|_| points[0].clone()).collect();
    }
    times
        .iter()
        .map(|&t| {
            let (i, u) = locate(t, fps, points.len());
            points[i]
                .iter()
                .zip(&points[i + 1])
                .map(|(a, b)| a + (b - a) * u)
                .collect()
        })
        .collect()
}

/// Joints `[T, J, 3]` of a skeleton (`parents`, in tree order) at `fps` resampled to `times`
/// (seconds): `[times.len(), J, 3]`. The root moves linearly; every bone turns on the great
/// circle between its two samples' directions (slerp) with its length interpolated, so bones
/// keep their lengths. Interpolating the positions instead cuts a fast-swinging limb's chord:
/// on real 012314 at 50 Hz a forearm straightening at ~20 rad/s came out 4.5 cm short between
/// two 20 fps samples, a pose no rigid skeleton reaches.
pub fn resample_joints(
    joints: ArrayView3<f32>,
    fps: f64,
    times: &[f64],
    parents: &[Option<usize>],
) -> Array3<f32> {
    let (t_in, nj) = (joints.shape()[0], joints.shape()[1]);
    assert_eq!(parents.len(), nj, "one parent entry per joint");
    let at = |i: usize, j: usize| {
        Vector3::new(
            joints[[i, j, 0]] as f64,
            joints[[i, j, 1]] as f64,
            joints[[i, j, 2]] as f64,
        )
    };
    let mut out = Array3::<f32>::zeros((times.len(), nj, 3));
    let mut pos = vec![Vector3::zeros(); nj];
    for (k, &t) in times.iter().enumerate() {
        let (i, u) = if t_in < 2 {
            (0, 0.0)
        } else {
            locate(t, fps, t_in)
        };
        let next = (i + 1).min(t_in - 1);
        for j in 0..nj {
            pos[j] = match parents[j] {
                None => at(i, j).lerp(&at(next, j), u),
                Some(p) => {
                    pos[p] + slerp_bone(&(at(i, j) - at(i, p)), &(at(next, j) - at(next, p)), u)
                }
            };
            for a in 0..3 {
                out[[k, j, a]] = pos[j][a] as f32;
            }
        }
    }
    out
}

/// The bone `u` of the way from `b0` to `b1`: its direction on their great circle, its length
/// interpolated (the chord where either is degenerate or the two are opposite).
fn slerp_bone(b0: &Vector3<f64>, b1: &Vector3<f64>, u: f64) -> Vector3<f64> {
    let (l0, l1) = (b0.norm(), b1.norm());
    match (Unit::try_new(*b0, 1e-9), Unit::try_new(*b1, 1e-9)) {
        (Some(d0), Some(d1)) => {
            let len = l0 + (l1 - l0) * u;
            d0.try_slerp(&d1, u, 1e-9)
                .map_or_else(|| b0.lerp(b1, u), |d| d.into_inner() * len)
        }
        _ => b0.lerp(b1, u),
    }
}

/// PCHIP slopes of uniformly spaced samples `y` (spacing `h`): harmonic mean of neighbouring
/// secants where they agree in sign, 0 at extrema (Fritsch & Carlson 1980).
fn pchip_slopes(y: &[f64], h: f64) -> Vec<f64> {
    let n = y.len();
    let d: Vec<f64> = y.windows(2).map(|w| (w[1] - w[0]) / h).collect();
    let mut m = vec![0.0; n];
    m[0] = d[0];
    m[n - 1] = d[n - 2];
    for i in 1..n - 1 {
        if d[i - 1] * d[i] > 0.0 {
            m[i] = 2.0 / (1.0 / d[i - 1] + 1.0 / d[i]);
        }
    }
    m
}

/// Resamples to `rate_hz` (see the module docs); `links` are left empty for the caller's FK.
pub fn resample(traj: &Trajectory, rate_hz: f64) -> Result<Trajectory> {
    let n = traj.frames.len();
    let times = resampled_times(n, traj.fps, rate_hz)?;
    let h = 1.0 / traj.fps;
    let dofs = traj.joint_names.len();
    let slopes: Vec<Vec<f64>> = (0..dofs)
        .map(|d| {
            let y: Vec<f64> = traj.frames.iter().map(|f| f.positions[d]).collect();
            if n < 2 {
                vec![0.0; n]
            } else {
                pchip_slopes(&y, h)
            }
        })
        .collect();
    let frames = times
        .iter()
        .map(|&t| {
            if n < 2 {
                return TrajFrame {
                    t_s: t,
                    ..traj.frames[0].clone()
                };
            }
            let (i, u) = locate(t, traj.fps, n);
            let (a, b) = (&traj.frames[i], &traj.frames[i + 1]);
            // Cubic Hermite basis.
            let (u2, u3) = (u * u, u * u * u);
            let h00 = 2.0 * u3 - 3.0 * u2 + 1.0;
            let h10 = u3 - 2.0 * u2 + u;
            let h01 = -2.0 * u3 + 3.0 * u2;
            let h11 = u3 - u2;
            let positions = (0..dofs)
                .map(|d| {
                    h00 * a.positions[d]
                        + h10 * h * slopes[d][i]
                        + h01 * b.positions[d]
                        + h11 * h * slopes[d][i + 1]
                })
                .collect();
            let pa = Vector3::from(a.root.position);
            let pb = Vector3::from(b.root.position);
            let qa = quat(&a.root);
            let qb = quat(&b.root);
            let q = qa.slerp(&qb, u);
            let c = q.coords;
            TrajFrame {
                t_s: t,
                root: RootPose {
                    position: (pa + (pb - pa) * u).into(),
                    orientation: [c.x, c.y, c.z, c.w],
                },
                positions,
                links: vec![],
            }
        })
        .collect();
    Ok(Trajectory {
        fps: rate_hz,
        frames,
        ..traj.clone()
    })
}

fn quat(r: &RootPose) -> UnitQuaternion<f64> {
    let [x, y, z, w] = r.orientation;
    UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z))
}

/// Holds every joint within `v_max / fps` of its previous value (forward pass), so the output
/// honours the URDF velocity limits at its own rate; returns how many values were held back.
pub fn limit_velocity(robot: &Robot, traj: &mut Trajectory) -> usize {
    let step: Vec<f64> = robot
        .dof_links
        .iter()
        .map(|&l| robot.links[l].velocity_limit / traj.fps)
        .collect();
    let mut held = 0;
    for t in 1..traj.frames.len() {
        let (prev, cur) = traj.frames.split_at_mut(t);
        let prev = &prev[t - 1].positions;
        for (d, v) in cur[0].positions.iter_mut().enumerate() {
            let c = v.clamp(prev[d] - step[d], prev[d] + step[d]);
            if c != *v {
                held += 1;
                *v = c;
            }
        }
    }
    held
}

/// Joint values exactly at a position limit (clamped there), over all frames.
pub fn values_at_limits(robot: &Robot, traj: &Trajectory) -> usize {
    let limits: Vec<[f64; 2]> = robot
        .dof_links
        .iter()
        .map(|&l| robot.links[l].limits)
        .collect();
    traj.frames
        .iter()
        .flat_map(|f| f.positions.iter().zip(&limits))
        .filter(|(v, [lo, hi])| (**v - lo).abs() < 1e-9 || (**v - hi).abs() < 1e-9)
        .count()
}

/// Measures a trajectory against the robot's position and velocity limits.
pub fn limit_report(robot: &Robot, traj: &Trajectory, velocity_limited: usize) -> LimitReport {
    let limits: Vec<([f64; 2], f64)> = robot
        .dof_links
        .iter()
        .map(|&l| (robot.links[l].limits, robot.links[l].velocity_limit))
        .collect();
    let mut r = LimitReport {
        rate_hz: traj.fps,
        velocity_limited,
        ..Default::default()
    };
    for (t, f) in traj.frames.iter().enumerate() {
        for (d, &v) in f.positions.iter().enumerate() {
            let ([lo, hi], vmax) = limits[d];
            // 1e-9: values set exactly at a limit are inside it.
            r.position_violations += (v < lo - 1e-9 || v > hi + 1e-9) as usize;
            if t > 0 {
                let ratio = (v - traj.frames[t - 1].positions[d]).abs() * traj.fps / vmax;
                if ratio > r.max_velocity_ratio {
                    r.max_velocity_ratio = ratio;
                    r.worst_joint = traj.joint_names[d].clone();
                }
            }
        }
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pchip_is_monotone_between_samples_and_exact_on_them() {
        let y = [0.0, 0.0, 1.0, 1.0, 0.5, 2.0];
        let m = pchip_slopes(&y, 1.0);
        // Flat neighbours and extrema get zero slope (no overshoot).
        assert_eq!(m[1], 0.0);
        assert_eq!(m[3], 0.0);
        assert_eq!(m[4], 0.0);
        assert!(m[2] == 0.0 && m[5] > 0.0);
    }

    #[test]
    fn resampled_joints_keep_bone_lengths_and_the_samples() {
        // A root that moves and a 0.3 m bone that turns a right angle between two frames.
        let parents = [None, Some(0)];
        let joints = ndarray::array![
            [[0.0f32, 0.0, 0.0], [0.3, 0.0, 0.0]],
            [[0.2, 0.0, 0.0], [0.2, 0.3, 0.0]]
        ];
        let times = resampled_times(2, 1.0, 4.0).unwrap();
        let out = resample_joints(joints.view(), 1.0, &times, &parents);
        assert_eq!(out.shape(), &[5, 2, 3]);
        for k in 0..5 {
            let bone = (0..3)
                .map(|a| (out[[k, 1, a]] - out[[k, 0, a]]).powi(2))
                .sum::<f32>();
            assert!(
                (bone.sqrt() - 0.3).abs() < 1e-6,
                "frame {k}: bone {}",
                bone.sqrt()
            );
            assert!(
                (out[[k, 0, 0]] - 0.05 * k as f32).abs() < 1e-6,
                "root moves linearly"
            );
        }
        // Halfway the bone points at 45 degrees (the chord would be 0.21 m long).
        assert!((out[[2, 1, 0]] - (0.1 + 0.3 * 0.5f32.sqrt())).abs() < 1e-6);
        for (k, i) in [(0, 0), (4, 1)] {
            assert_eq!(
                out.slice(ndarray::s![k, .., ..]),
                joints.slice(ndarray::s![i, .., ..])
            );
        }
    }

    #[test]
    fn resampled_times_end_at_the_last_frame() {
        let t = resampled_times(196, 20.0, 50.0).unwrap();
        assert_eq!(t.len(), 488); // 9.75 s at 50 Hz, both ends included
        assert!((t[t.len() - 1] - 9.74).abs() < 1e-9);
        assert!(resampled_times(10, 20.0, 0.0).is_err());
    }
}
