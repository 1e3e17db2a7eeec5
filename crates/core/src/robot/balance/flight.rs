//! Vertical ballistic flights: in a flight nothing touches the floor, so the centre of mass must
//! fall freely (`z'' = -g`); a kinematic retarget's flight rarely does (the robot's feet leave the
//! floor on frames where the human's still push, its legs are shorter), and the dynamics check
//! reports the difference as the flight residual. A vertical translation of the whole robot moves
//! its centre of mass one for one, so the fix is exact where it fits: per flight phase, the
//! parabola under gravity through the centre of mass at the contact frames on either side
//! (take-off and landing stay where they are, the contacts supply the change of vertical velocity
//! there), the root lifted or lowered by the difference on the flight frames, within the
//! body-tracking tolerance and without a foot reaching the floor.

use super::ZmpFrame;
use crate::robot::dynamics::GRAVITY_MPS2;

/// What the lift of one frame may be: at most `up_m` up and `down_m` down (both >= 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LiftBounds {
    /// Largest lift up, metres (the tracking tolerance left on the frame).
    pub up_m: f64,
    /// Largest lift down, metres (the tracking tolerance left, and the feet's clearance above
    /// the contact band).
    pub down_m: f64,
}

/// Per output frame (at `times_s`), the vertical translation of the robot that makes each flight
/// phase's centre of mass the ballistic parabola through its neighbouring contact frames; 0 on
/// contact frames and on a flight that reaches either end of the trajectory (it has no take-off
/// or no landing to fit). Where a frame's `bounds` do not admit the whole correction, the
/// phase's correction is scaled down as a whole (clamping frame by frame would put the kinks of
/// the bounds into the acceleration): the flight's acceleration is then the blend `s (-g) + (1 -
/// s) a` of gravity and the retarget's `a`, its residual scaled by `1 - s`.
pub fn ballistic_lifts_m(frames: &[ZmpFrame], times_s: &[f64], bounds: &[LiftBounds]) -> Vec<f64> {
    let n = frames.len();
    let mut lift = vec![0.0; n];
    let mut k = 0;
    while k < n {
        if !frames[k].flight {
            k += 1;
            continue;
        }
        let a = k;
        while k < n && frames[k].flight {
            k += 1;
        }
        // Flight a..k, bounded by contact frames a - 1 and k.
        if a == 0 || k == n {
            continue;
        }
        let (t0, t1) = (times_s[a - 1], times_s[k]);
        let (z0, z1) = (frames[a - 1].com_m[2], frames[k].com_m[2]);
        let mut scale = 1.0f64;
        for j in a..k {
            let t = times_s[j];
            let s = (t - t0) / (t1 - t0);
            let ballistic = z0 + s * (z1 - z0) + 0.5 * GRAVITY_MPS2 * (t - t0) * (t1 - t);
            lift[j] = ballistic - frames[j].com_m[2];
            let room = if lift[j] >= 0.0 {
                bounds[j].up_m
            } else {
                bounds[j].down_m
            };
            if lift[j].abs() > room {
                scale = scale.min(room / lift[j].abs());
            }
        }
        for l in &mut lift[a..k] {
            *l *= scale;
        }
    }
    lift
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(flight: bool, com_z_m: f64) -> ZmpFrame {
        ZmpFrame {
            feet_in_contact: [!flight; 2],
            support_polygon_m: vec![],
            com_m: [0.0, 0.0, com_z_m],
            com_acceleration_mps2: [0.0; 3],
            needed_wrench: [0.0; 6],
            zmp_m: None,
            zmp_outside_m: None,
            flight,
            flight_residual_fraction: 0.0,
        }
    }

    /// A "jump" whose centre of mass stays at 0.7 m through 10 flight frames at 50 Hz is lifted
    /// onto the parabola (its apex g T^2 / 8 above the chord for the 0.22 s between the contact
    /// frames), scaled as a whole where a frame's tolerance ends; a ballistic flight is left as it is,
    /// and so is a flight at the trajectory's end.
    #[test]
    fn a_floating_flight_is_lifted_onto_the_parabola() {
        let fps = 50.0;
        let times: Vec<f64> = (0..14).map(|k| k as f64 / fps).collect();
        let flight = |k: usize| (2..12).contains(&k);
        let frames: Vec<ZmpFrame> = (0..14).map(|k| frame(flight(k), 0.7)).collect();
        let free = vec![
            LiftBounds {
                up_m: 1.0,
                down_m: 1.0
            };
            14
        ];
        let lift = ballistic_lifts_m(&frames, &times, &free);
        let t_flight = times[12] - times[1];
        let apex = GRAVITY_MPS2 * t_flight * t_flight / 8.0;
        assert!(lift[..2].iter().chain(&lift[12..]).all(|&l| l == 0.0));
        let top = lift.iter().copied().fold(0.0, f64::max);
        assert!((top - apex).abs() < 0.01 * apex, "{top} vs {apex}");
        // Its second difference on the flight frames is -g.
        for j in 3..11 {
            let dd = (lift[j + 1] - 2.0 * lift[j] + lift[j - 1]) * fps * fps;
            assert!((dd + GRAVITY_MPS2).abs() < 1e-9, "{dd}");
        }
        // 2 cm up at most on one frame: the whole flight scaled to fit it.
        let mut tight = free.clone();
        tight[7].up_m = 0.02;
        let scaled = ballistic_lifts_m(&frames, &times, &tight);
        assert!((scaled[7] - 0.02).abs() < 1e-12, "{}", scaled[7]);
        for j in 2..12 {
            assert!((scaled[j] - lift[j] * 0.02 / lift[7]).abs() < 1e-12);
        }
        // A flight already on its parabola needs no lift.
        let on: Vec<ZmpFrame> = (0..14).map(|k| frame(flight(k), 0.7 + lift[k])).collect();
        assert!(ballistic_lifts_m(&on, &times, &free)
            .iter()
            .all(|l| l.abs() < 1e-12));
        // No landing in the trajectory: nothing to fit.
        let open: Vec<ZmpFrame> = (0..14).map(|k| frame(k >= 8, 0.7)).collect();
        assert!(ballistic_lifts_m(&open, &times, &free)
            .iter()
            .all(|&l| l == 0.0));
    }
}
