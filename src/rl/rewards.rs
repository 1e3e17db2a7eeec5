//! Frame-wise physical rewards (paper, Sec. 4.3, Eqs. 4-7), computed on the joints of sampled
//! actions. Each term is `exp(-c)` of a non-negative cost `c` in metres that is **zero on clean
//! motion**: the optimum of the rewards is the data (jumps and runs included), which the test in
//! `tests/rl_rewards.rs` checks on every motion of a corpus test split.
//!
//! The costs are differentiable in the joints ([`frame_costs`]; the hard contact gates are not), so
//! the `reward-grad` method back-propagates them through `recover_from_ric`; PPO uses the
//! rewards [`frame_rewards`]. How each term reads the paper's equation:
//! - **Sliding (Eq. 4)**: the horizontal displacement of each foot joint between frames `i-1`
//!   and `i` beyond [`SLIDE_TOLERANCE_M`], for joints in contact in both frames (`f_S`: below the
//!   contact height, or the action's contact channels), summed over the feet. Horizontal: a
//!   planted foot rising is lift-off, not sliding.
//! - **Floating (Eq. 5)**: only where a foot should be planted, i.e. the frame's lowest joint
//!   hovers near the ground (below the 5 cm float height of the metrics, in the frame and both its
//!   neighbours) but not on it: its height above [`SNAP_TOLERANCE_M`]. Frames whose lowest joint
//!   is higher are flight (jumps, runs) and cost nothing, and so do the single frames in which a
//!   take-off or a landing crosses the band (penalising them taught the model to stop jumping);
//!   Eq. 5 read literally (any height above 0) punishes every jump. But flight is short: frames
//!   of an airborne stretch (lowest joint above [`SNAP_TOLERANCE_M`]) longer than
//!   [`MAX_FLIGHT_S`] cost their height too. Without that, lifting the whole body above 5 cm is
//!   free and takes every foot out of contact: the sliding gradient learnt exactly that (float
//!   3.5x the corpus's with the ramp gate and no flight limit).
//! - **Penetration (Eq. 6)**: one-sided, every joint below the ground, summed (not only the
//!   lowest joint, so that two sinking toes both get a gradient).
//! - **Clipping (Eq. 7)**: read literally, `exp(-||(lf - rf) f_C||)` is largest when the feet
//!   overlap completely; the overlap is penalised instead, `max(0, d_clip - ||lf - rf||)`.
use crate::motion::skeleton::Skeleton;
use serde::{Deserialize, Serialize};
use tch::{Kind, Tensor};

// The paper's thresholds, shared with the metrics: contact below 5 cm, clipping under 5 cm,
// floating above 5 cm.
use crate::eval::physical::{CLIP_DISTANCE_M, CONTACT_HEIGHT_M, FLOAT_HEIGHT_M};

/// Horizontal displacement per frame that a planted foot joint may have without sliding: 5 mm
/// (0.1 m/s at 20 fps; the skate metric counts 2.5 cm). The corpus's planted joints move less;
/// the rotation of a foot about its planted toe moves the ankle by a few millimetres.
pub const SLIDE_TOLERANCE_M: f64 = 0.005;
/// Height of the lowest joint that still counts as standing on the ground (floating only above
/// it): 1 cm.
pub const SNAP_TOLERANCE_M: f64 = 0.01;
/// The longest airborne stretch that is flight, not floating: 1 s. The corpus's longest is
/// 0.55 s (11 frames, three jumps forward); a standing jump of 0.6 m is in the air 0.7 s.
pub const MAX_FLIGHT_S: f64 = 1.0;
/// A flight whose lowest joint never rises above this is a low flight, which
/// [`RewardConfig::max_low_flight_s`] can limit more tightly than [`MAX_FLIGHT_S`] limits a
/// jump: 0.2 m. The corpus's jumps peak at 0.22 m or more; its low flights last at most 3
/// frames in runs, 2 in jogs and 8 in sequences (a run's stride, a hop); a run that hovers a few
/// centimetres up for 11 frames and more is what fine-tuning made of its penetration
/// (docs/results.md, "Where the remaining sliding and floating are").
pub const LOW_FLIGHT_PEAK_M: f64 = 0.2;

/// Where contact labels `f_S` come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum ContactSource {
    /// Foot joint height below [`CONTACT_HEIGHT_M`] (default).
    #[default]
    Height,
    /// The action's own foot-contact channels (the last 4 features) above 0.5.
    Predicted,
    /// A soft height gate: 1 at or below [`SNAP_TOLERANCE_M`], falling linearly to 0 at
    /// [`CONTACT_HEIGHT_M`], and differentiable. A foot skimming the ground fast then has two
    /// ways to stop sliding, slowing down or lifting off; under the hard gate its gradient can
    /// only slow it (a walk that drags). It never costs more than `Height` (the gate is below
    /// it everywhere), so clean motion stays at zero cost.
    Ramp,
    /// [`ContactSource::Ramp`] on the swing foot only: the stance foot (the one holding the
    /// frame's lowest foot joint) gets the same gate without its height gradient, so its sliding
    /// can only be cured by stopping it, not by lifting the body off the ground.
    SwingRamp,
}

/// Weights and thresholds of the total reward `R_i = sum_k w_k R_k^i`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RewardConfig {
    /// Weight of the sliding reward (Eq. 4).
    pub sliding_weight: f64,
    /// Weight of the floating reward (Eq. 5).
    pub floating_weight: f64,
    /// Weight of the penetration reward (Eq. 6).
    pub penetration_weight: f64,
    /// Weight of the clipping reward (Eq. 7).
    pub clipping_weight: f64,
    /// Ground height `h_ground`, metres.
    pub ground_height_m: f64,
    /// A foot this close to the ground is in contact, metres.
    pub contact_height_m: f64,
    /// Joints closer than this to each other clip, metres.
    pub clip_distance_m: f64,
    /// See [`SLIDE_TOLERANCE_M`].
    pub slide_tolerance_m: f64,
    /// See [`SNAP_TOLERANCE_M`].
    pub snap_tolerance_m: f64,
    /// See [`MAX_FLIGHT_S`]; `None`: flight of any length is free (the paper's PPO recipes, as
    /// they were measured).
    pub max_flight_s: Option<f64>,
    /// Low flights (see [`LOW_FLIGHT_PEAK_M`]) longer than this are floating too; `None` (the
    /// default): only [`Self::max_flight_s`] limits them.
    pub max_low_flight_s: Option<f64>,
    /// Where a frame's foot contacts come from.
    pub contact_source: ContactSource,
}

impl Default for RewardConfig {
    fn default() -> Self {
        Self {
            sliding_weight: 1.0,
            floating_weight: 1.0,
            penetration_weight: 1.0,
            clipping_weight: 1.0,
            ground_height_m: 0.0,
            contact_height_m: CONTACT_HEIGHT_M,
            clip_distance_m: CLIP_DISTANCE_M,
            slide_tolerance_m: SLIDE_TOLERANCE_M,
            snap_tolerance_m: SNAP_TOLERANCE_M,
            max_flight_s: Some(MAX_FLIGHT_S),
            max_low_flight_s: None,
            contact_source: ContactSource::Height,
        }
    }
}

/// The four terms and their weighted sum, each `[B, T]`, zero on padded frames: rewards
/// (`exp(-cost)`, [`frame_rewards`]) or costs in metres ([`frame_costs`]).
#[derive(Debug)]
pub struct RewardParts {
    /// Sliding reward per frame `[B, T]`.
    pub sliding: Tensor,
    /// Floating reward per frame.
    pub floating: Tensor,
    /// Penetration reward per frame.
    pub penetration: Tensor,
    /// Clipping reward per frame.
    pub clipping: Tensor,
    /// The weighted sum per frame.
    pub total: Tensor,
}

impl RewardParts {
    /// Mean of each term over valid frames: (sliding, floating, penetration, clipping, total).
    pub fn means(&self, mask: &Tensor) -> [f64; 5] {
        let m = mask.to_kind(Kind::Float);
        let n = m.sum(Kind::Float).double_value(&[]).max(1.0);
        [
            &self.sliding,
            &self.floating,
            &self.penetration,
            &self.clipping,
            &self.total,
        ]
        .map(|r| (r * &m).sum(Kind::Float).double_value(&[]) / n)
    }

    fn weighted(
        sliding: Tensor,
        floating: Tensor,
        penetration: Tensor,
        clipping: Tensor,
        mask: &Tensor,
        cfg: &RewardConfig,
    ) -> Self {
        let (sliding, floating, penetration, clipping) = (
            sliding * mask,
            floating * mask,
            penetration * mask,
            clipping * mask,
        );
        let total = &sliding * cfg.sliding_weight
            + &floating * cfg.floating_weight
            + &penetration * cfg.penetration_weight
            + &clipping * cfg.clipping_weight;
        RewardParts {
            sliding,
            floating,
            penetration,
            clipping,
            total,
        }
    }
}

/// Frame rewards `exp(-cost)` of joint sequences `joints` `[B, T, J, 3]` (metres, y up), no
/// gradient: a clean frame scores 1 per term.
///
/// `contacts` `[B, T, 4]` are the action's foot-contact channels (order `skel.feet()`), used
/// when `cfg.contact_source` is `Predicted`. `mask` `[B, T]` marks valid frames.
pub fn frame_rewards(
    joints: &Tensor,
    contacts: Option<&Tensor>,
    mask: &Tensor,
    skel: &Skeleton,
    cfg: &RewardConfig,
) -> RewardParts {
    let _guard = tch::no_grad_guard();
    let c = frame_costs(joints, contacts, mask, skel, cfg);
    let mask = mask.to_kind(Kind::Float);
    RewardParts::weighted(
        (-c.sliding).exp(),
        (-c.floating).exp(),
        (-c.penetration).exp(),
        (-c.clipping).exp(),
        &mask,
        cfg,
    )
}

/// The costs (metres, >= 0, zero on clean motion) behind [`frame_rewards`], differentiable in
/// `joints` (the hard contact gates are not, [`ContactSource::Ramp`] is); `total` is their
/// weighted sum. Arguments as there.
pub fn frame_costs(
    joints: &Tensor,
    contacts: Option<&Tensor>,
    mask: &Tensor,
    skel: &Skeleton,
    cfg: &RewardConfig,
) -> RewardParts {
    let joints = joints.to_kind(Kind::Float);
    let mask = mask.to_kind(Kind::Float);
    let (b, t) = (joints.size()[0], joints.size()[1]);
    let device = joints.device();
    let y = joints.select(-1, 1) - cfg.ground_height_m; // [B, T, J]

    // Sliding (Eq. 4). Frame 0 has no predecessor: no cost.
    let feet = Tensor::from_slice(&skel.feet().map(|i| i as i64)).to(device);
    let foot_pos = joints.index_select(2, &feet); // [B, T, 4, 3]
    let foot_y = foot_pos.select(-1, 1) - cfg.ground_height_m;
    let ramp = || {
        let band = (cfg.contact_height_m - cfg.snap_tolerance_m).max(1e-6);
        ((-&foot_y + cfg.contact_height_m) / band).clamp(0.0, 1.0)
    };
    let contact = match (cfg.contact_source, contacts) {
        (ContactSource::Ramp, _) => ramp(),
        (ContactSource::SwingRamp, _) => {
            let gate = ramp();
            let stance = tch::no_grad(|| {
                // [B, T]: 1 where the left foot holds the lowest foot joint.
                let left = foot_y.narrow(-1, 0, 2).amin(-1, true);
                let right = foot_y.narrow(-1, 2, 2).amin(-1, true);
                let l = left.le_tensor(&right).to_kind(Kind::Float);
                Tensor::cat(&[&l, &l, &(1.0 - &l), &(1.0 - &l)], -1)
            });
            &gate * (1.0 - &stance) + gate.detach() * &stance
        }
        (ContactSource::Predicted, Some(c)) => {
            tch::no_grad(|| c.to_kind(Kind::Float).gt(0.5).to_kind(Kind::Float))
        }
        _ => tch::no_grad(|| foot_y.lt(cfg.contact_height_m).to_kind(Kind::Float)),
    }; // [B, T, 4]
    let sliding = if t > 1 {
        let both = contact.narrow(1, 1, t - 1) * contact.narrow(1, 0, t - 1);
        let d = foot_pos.narrow(1, 1, t - 1) - foot_pos.narrow(1, 0, t - 1);
        // sqrt with an epsilon: differentiable at a foot that does not move at all.
        let dxz = (d.select(-1, 0).square() + d.select(-1, 2).square() + 1e-12).sqrt();
        let excess = (dxz - cfg.slide_tolerance_m).clamp_min(0.0) * both;
        Tensor::cat(
            &[
                Tensor::zeros([b, 1], (Kind::Float, device)),
                excess.sum_dim_intlist(-1, false, Kind::Float),
            ],
            1,
        )
    } else {
        Tensor::zeros([b, t], (Kind::Float, device))
    };

    // Floating (Eq. 5): the lowest joint hovering between the snap tolerance and flight height,
    // in this frame and both its neighbours (a take-off or landing crosses the band in a frame),
    // or airborne for longer than any flight (or than any low flight).
    let lowest = y.amin(-1, false); // [B, T]
    let near = tch::no_grad(|| {
        let n = lowest.lt(FLOAT_HEIGHT_M).to_kind(Kind::Float);
        if t < 3 {
            return n;
        }
        let pad = Tensor::zeros([b, 1], (Kind::Float, device));
        let prev = Tensor::cat(&[pad.shallow_clone(), n.narrow(1, 0, t - 1)], 1);
        let next = Tensor::cat(&[n.narrow(1, 1, t - 1), pad], 1);
        &n * prev * next
    });
    let frames = |s: f64| (s * skel.fps as f64) as usize;
    let hover = match (cfg.max_flight_s, cfg.max_low_flight_s) {
        (None, None) => near,
        (any, low) => {
            let long = long_flights(
                &lowest,
                &mask,
                cfg.snap_tolerance_m,
                any.map(frames),
                low.map(|s| (frames(s), LOW_FLIGHT_PEAK_M)),
            );
            near.maximum(&long)
        }
    };
    let floating = (&lowest - cfg.snap_tolerance_m).clamp_min(0.0) * hover;
    // Penetration (Eq. 6): every joint below the ground.
    let penetration = (-&y).clamp_min(0.0).sum_dim_intlist(-1, false, Kind::Float);

    // Foot clipping (Eq. 7) on the toes, as the clip metric.
    let [lf, rf] = skel.toes().map(|i| i as i64);
    let dist = ((joints.select(2, lf) - joints.select(2, rf))
        .square()
        .sum_dim_intlist(-1, false, Kind::Float)
        + 1e-12)
        .sqrt();
    let clipping = (cfg.clip_distance_m - dist).clamp_min(0.0);
    RewardParts::weighted(sliding, floating, penetration, clipping, &mask, cfg)
}

/// 1 on the frames of airborne stretches (valid frames whose `lowest` joint is above `snap_m`)
/// longer than `max_frames`, or longer than `low.0` frames with the lowest joint below `low.1`
/// metres throughout, else 0; `[B, T]`, no gradient.
fn long_flights(
    lowest: &Tensor,
    mask: &Tensor,
    snap_m: f64,
    max_frames: Option<usize>,
    low: Option<(usize, f64)>,
) -> Tensor {
    let (b, t) = (lowest.size()[0] as usize, lowest.size()[1] as usize);
    let to_vec = |x: Tensor| -> Vec<f32> {
        x.to_device(tch::Device::Cpu)
            .flatten(0, -1)
            .try_into()
            .expect("a float tensor converts to Vec<f32>")
    };
    let (height, air) = tch::no_grad(|| {
        (
            to_vec(lowest.to_kind(Kind::Float)),
            to_vec(lowest.gt(snap_m).to_kind(Kind::Float) * mask),
        )
    });
    let mut out = vec![0f32; b * t];
    // (`max(1)`: no frames, no rows to walk.)
    for ((air, height), out) in air
        .chunks_exact(t.max(1))
        .zip(height.chunks_exact(t.max(1)))
        .zip(out.chunks_exact_mut(t.max(1)))
    {
        let mut start = 0;
        for i in 0..=t {
            if i == t || air[i] == 0.0 {
                let len = i - start;
                let too_long = max_frames.is_some_and(|m| len > m);
                let too_low = low.is_some_and(|(m, peak_m)| {
                    len > m && height[start..i].iter().all(|&h| f64::from(h) < peak_m)
                });
                if too_long || too_low {
                    out[start..i].fill(1.0);
                }
                start = i + 1;
            }
        }
    }
    Tensor::from_slice(&out)
        .view([b as i64, t as i64])
        .to_device(lowest.device())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::skeleton::T2M;

    /// A standing t2m-like pose: every joint at height `base + j*0.08`, feet joints on the floor,
    /// feet 30 cm apart; `[1, T, 22, 3]` with the same pose in every frame.
    fn standing(frames: i64) -> Tensor {
        let mut v = vec![0f32; 22 * 3];
        for j in 0..22 {
            v[j * 3] = if j % 2 == 1 { 0.15 } else { -0.15 };
            v[j * 3 + 1] = 0.2 + 0.06 * j as f32;
        }
        for &f in &T2M.feet() {
            v[f * 3 + 1] = 0.0;
        }
        Tensor::from_slice(&v)
            .view([1, 1, 22, 3])
            .repeat([1, frames, 1, 1])
    }

    fn rewards(j: &Tensor) -> RewardParts {
        let mask = Tensor::ones([1, j.size()[1]], (Kind::Float, tch::Device::Cpu));
        frame_rewards(j, None, &mask, &T2M, &RewardConfig::default())
    }

    fn at(t: &Tensor, i: i64) -> f64 {
        t.double_value(&[0, i])
    }

    #[test]
    fn a_clean_standing_pose_scores_one_per_term() {
        let r = rewards(&standing(5));
        for i in 0..5 {
            assert!((at(&r.total, i) - 4.0).abs() < 1e-6, "{}", r.total);
        }
    }

    #[test]
    fn a_sliding_foot_is_penalised_by_its_displacement() {
        let j = standing(4);
        // Left toe (10) slides 2 cm along x per frame while on the ground.
        let shift = Tensor::from_slice(&[0.0f32, 0.02, 0.04, 0.06]);
        let _ = j.select(2, 10).select(-1, 0).g_add_(&shift.view([1, 4]));
        let r = rewards(&j);
        assert!((at(&r.sliding, 0) - 1.0).abs() < 1e-6);
        for i in 1..4 {
            let want = (-(0.02 - SLIDE_TOLERANCE_M)).exp();
            assert!((at(&r.sliding, i) - want).abs() < 1e-5, "{}", r.sliding);
        }
        // Within the tolerance (a planted foot rolling about its toe) it does not slide.
        let still = standing(2);
        let _ = still
            .select(2, 10)
            .select(-1, 0)
            .g_add_(&Tensor::from_slice(&[0.0f32, 0.004]).view([1, 2]));
        assert!((at(&rewards(&still).sliding, 1) - 1.0).abs() < 1e-6);
        // A foot in the air moving the same way does not count.
        let _ = j.select(2, 10).select(-1, 1).fill_(0.2);
        assert!((at(&rewards(&j).sliding, 2) - 1.0).abs() < 1e-6);
    }

    #[test]
    fn floating_near_the_ground_is_penalised_flight_and_penetration_as_their_own() {
        // Hovering 3 cm for three frames: 2 cm above the snap tolerance, in the middle frame
        // (the first and last have no hovering neighbour on one side).
        let up = standing(3) + Tensor::from_slice(&[0.0f32, 0.03, 0.0]);
        let r = rewards(&up);
        assert!((at(&r.floating, 1) - (-(0.03 - SNAP_TOLERANCE_M)).exp()).abs() < 1e-5);
        assert!((at(&r.penetration, 1) - 1.0).abs() < 1e-6);
        // A take-off: on the ground, 3 cm (crossing the band), then 10 cm up: no floating cost.
        let takeoff = standing(3);
        let _ = takeoff
            .select(-1, 1)
            .g_add_(&Tensor::from_slice(&[0.0f32, 0.03, 0.1]).view([1, 3, 1]));
        let r = rewards(&takeoff);
        assert!(
            (0..3).all(|i| (at(&r.floating, i) - 1.0).abs() < 1e-6),
            "{}",
            r.floating
        );
        // 10 cm up is flight (a jump): no floating cost.
        let flight = standing(2) + Tensor::from_slice(&[0.0f32, 0.1, 0.0]);
        assert!((at(&rewards(&flight).floating, 0) - 1.0).abs() < 1e-6);
        // 3 cm down: the four foot joints (all on the floor) each 3 cm below it.
        let down = standing(2) - Tensor::from_slice(&[0.0f32, 0.03, 0.0]);
        let r = rewards(&down);
        assert!(
            (at(&r.penetration, 1) - (-0.12f64).exp()).abs() < 1e-5,
            "{}",
            r.penetration
        );
        assert!((at(&r.floating, 1) - 1.0).abs() < 1e-6);
    }

    #[test]
    fn a_low_flight_longer_than_its_limit_is_floating_a_jump_is_not() {
        // 10 frames airborne between two standing frames: at 8 cm (a hovering run) or rising
        // to 30 cm (a jump).
        let frames = 12i64;
        let mask = Tensor::ones([1, frames], (Kind::Float, tch::Device::Cpu));
        let flight = |peak: f32| {
            let lift: Vec<f32> = (0..frames)
                .map(|i| {
                    if (1..11).contains(&i) {
                        0.08 + (peak - 0.08) * (1.0 - ((i as f32 - 5.5) / 4.5).abs())
                    } else {
                        0.0
                    }
                })
                .collect();
            standing(frames) + Tensor::from_slice(&lift).view([1, frames, 1, 1])
        };
        let cost = |j: &Tensor, low_s: Option<f64>| {
            let cfg = RewardConfig {
                max_low_flight_s: low_s,
                ..Default::default()
            };
            frame_costs(j, None, &mask, &T2M, &cfg).floating
        };
        let (hover, jump) = (flight(0.08), flight(0.3));
        // Under the 1 s flight limit alone both are flight: free.
        for j in [&hover, &jump] {
            assert_eq!(cost(j, None).abs().sum(Kind::Float).double_value(&[]), 0.0);
        }
        // Low flights over 8 frames (0.4 s): the hover costs its height in each of its frames.
        let c = cost(&hover, Some(0.4));
        for i in 1..11 {
            assert!((c.double_value(&[0, i]) - 0.07).abs() < 1e-5, "{c}");
        }
        assert_eq!(c.double_value(&[0, 0]), 0.0);
        // The jump rises above LOW_FLIGHT_PEAK_M: still free; so is a hover within the limit.
        assert_eq!(
            cost(&jump, Some(0.4))
                .abs()
                .sum(Kind::Float)
                .double_value(&[]),
            0.0
        );
        assert_eq!(
            cost(&hover, Some(0.5))
                .abs()
                .sum(Kind::Float)
                .double_value(&[]),
            0.0
        );
    }

    #[test]
    fn hovering_longer_than_any_flight_is_floating_and_its_gradient_lands_it() {
        let fps = T2M.fps as usize;
        let frames = 2 * fps; // 2 s
        let mask = Tensor::ones([1, frames as i64], (Kind::Float, tch::Device::Cpu));
        let cost = |j: &Tensor, cfg: &RewardConfig| frame_costs(j, None, &mask, &T2M, cfg);
        // 2 s at 10 cm: floating in every frame, 9 cm above the snap tolerance.
        let up = (standing(frames as i64) + Tensor::from_slice(&[0.0f32, 0.1, 0.0]))
            .set_requires_grad(true);
        let c = cost(&up, &RewardConfig::default());
        assert!(
            (c.floating.double_value(&[0, fps as i64]) - 0.09).abs() < 1e-5,
            "{}",
            c.floating
        );
        c.floating.sum(Kind::Float).backward();
        assert!(
            up.grad().double_value(&[0, 3, 10, 1]) > 0.0,
            "descending lowers the cost"
        );
        // Without a flight limit, flight of any length is free.
        let free = RewardConfig {
            max_flight_s: None,
            ..Default::default()
        };
        assert_eq!(
            cost(&up.detach(), &free)
                .floating
                .abs()
                .sum(Kind::Float)
                .double_value(&[]),
            0.0
        );
        // A 0.5 s flight between standing frames stays free.
        let jump = standing(frames as i64);
        let lift: Vec<f32> = (0..frames)
            .map(|i| if (5..15).contains(&i) { 0.3 } else { 0.0 })
            .collect();
        let _ = jump
            .select(-1, 1)
            .g_add_(&Tensor::from_slice(&lift).view([1, frames as i64, 1]));
        let c = cost(&jump, &RewardConfig::default());
        assert_eq!(
            c.floating.abs().sum(Kind::Float).double_value(&[]),
            0.0,
            "{}",
            c.floating
        );
    }

    #[test]
    fn costs_have_gradients_that_lift_sinking_joints() {
        let j = (standing(2) - Tensor::from_slice(&[0.0f32, 0.02, 0.0])).set_requires_grad(true);
        let mask = Tensor::ones([1, 2], (Kind::Float, tch::Device::Cpu));
        let c = frame_costs(&j, None, &mask, &T2M, &RewardConfig::default());
        c.total.sum(Kind::Float).backward();
        let g = j.grad();
        // d cost / d y of a sinking foot joint is -1 (raising it lowers the cost); others 0.
        assert!((g.double_value(&[0, 0, 10, 1]) + 1.0).abs() < 1e-6, "{g}");
        assert_eq!(g.double_value(&[0, 0, 15, 1]), 0.0);
    }

    #[test]
    fn the_ramp_gate_lets_a_skimming_foot_lift_off_and_never_costs_more_than_the_hard_one() {
        // Left toe (10) 3 cm up, moving 2 cm per frame: gate (5 - 3) / (5 - 1) = 0.5 per frame.
        let j = standing(2);
        let _ = j.select(2, 10).select(-1, 1).fill_(0.03);
        let _ = j
            .select(2, 10)
            .select(-1, 0)
            .g_add_(&Tensor::from_slice(&[0.0f32, 0.02]).view([1, 2]));
        let j = j.set_requires_grad(true);
        let mask = Tensor::ones([1, 2], (Kind::Float, tch::Device::Cpu));
        let cost = |source| {
            let cfg = RewardConfig {
                contact_source: source,
                ..Default::default()
            };
            frame_costs(&j, None, &mask, &T2M, &cfg)
                .sliding
                .double_value(&[0, 1])
        };
        let (hard, ramp) = (cost(ContactSource::Height), cost(ContactSource::Ramp));
        assert!((hard - (0.02 - SLIDE_TOLERANCE_M)).abs() < 1e-6, "{hard}");
        assert!(
            (ramp - 0.25 * (0.02 - SLIDE_TOLERANCE_M)).abs() < 1e-6,
            "{ramp}"
        );
        let cfg = RewardConfig {
            contact_source: ContactSource::Ramp,
            ..Default::default()
        };
        frame_costs(&j, None, &mask, &T2M, &cfg)
            .sliding
            .sum(Kind::Float)
            .backward();
        let g = j.grad();
        // Raising the toe lowers the cost (the hard gate has no such gradient); so does slowing it.
        assert!(g.double_value(&[0, 1, 10, 1]) < 0.0, "{g}");
        assert!(g.double_value(&[0, 1, 10, 0]) > 0.0, "{g}");
        // Planted (at or below the snap tolerance) the ramp is the hard gate.
        let _ = j.detach().select(2, 10).select(-1, 1).fill_(0.0);
        let planted = (cost(ContactSource::Height), cost(ContactSource::Ramp));
        assert!((planted.0 - planted.1).abs() < 1e-9, "{planted:?}");
    }

    #[test]
    fn the_swing_ramp_lifts_the_swing_foot_but_not_the_stance_foot() {
        // The left foot (ankle 7, toe 10) at 3 cm, its toe sliding 2 cm per frame; the right
        // foot on the floor.
        let j = standing(2);
        for f in [7, 10] {
            let _ = j.select(2, f).select(-1, 1).fill_(0.03);
        }
        let _ = j
            .select(2, 10)
            .select(-1, 0)
            .g_add_(&Tensor::from_slice(&[0.0f32, 0.02]).view([1, 2]));
        let mask = Tensor::ones([1, 2], (Kind::Float, tch::Device::Cpu));
        let lift_grad = |j: &Tensor, source| {
            let j = j.detach().set_requires_grad(true);
            let cfg = RewardConfig {
                contact_source: source,
                ..Default::default()
            };
            frame_costs(&j, None, &mask, &T2M, &cfg)
                .sliding
                .sum(Kind::Float)
                .backward();
            j.grad().double_value(&[0, 1, 10, 1])
        };
        // The right foot is the stance foot: the sliding left toe is a swing foot and may lift.
        assert!(lift_grad(&j, ContactSource::SwingRamp) < 0.0);
        // The whole body 3 cm up: the left foot (ties go left) is the stance foot; the ramp
        // would lift it (and the body) off, the swing ramp only slows it.
        let up = &j + Tensor::from_slice(&[0.0f32, 0.03, 0.0]);
        let _ = up.select(2, 10).select(-1, 1).fill_(0.03);
        assert!(lift_grad(&up, ContactSource::Ramp) < 0.0);
        assert_eq!(lift_grad(&up, ContactSource::SwingRamp), 0.0);
    }

    #[test]
    fn clipping_grows_with_the_overlap_of_the_feet() {
        let j = standing(1);
        let close = j.copy();
        // Right toe 1 cm from the left toe, then exactly on it.
        let l = j.select(2, 10);
        close
            .select(2, 11)
            .copy_(&(&l + Tensor::from_slice(&[0.01f32, 0.0, 0.0])));
        let on = j.copy();
        on.select(2, 11).copy_(&l);
        let (c_close, c_on) = (
            at(&rewards(&close).clipping, 0),
            at(&rewards(&on).clipping, 0),
        );
        assert!((c_close - (-0.04f64).exp()).abs() < 1e-5, "{c_close}");
        assert!((c_on - (-0.05f64).exp()).abs() < 1e-5 && c_on < c_close);
        assert!((at(&rewards(&j).clipping, 0) - 1.0).abs() < 1e-6);
    }

    #[test]
    fn padded_frames_score_zero_and_predicted_contacts_gate_sliding() {
        let j = standing(3);
        let _ = j
            .select(2, 7)
            .select(-1, 2)
            .g_add_(&Tensor::from_slice(&[0.0f32, 0.1, 0.2]).view([1, 3]));
        let mask = Tensor::from_slice(&[1.0f32, 1.0, 0.0]).view([1, 3]);
        let cfg = RewardConfig {
            contact_source: ContactSource::Predicted,
            ..Default::default()
        };
        let none = Tensor::zeros([1, 3, 4], (Kind::Float, tch::Device::Cpu));
        let r = frame_rewards(&j, Some(&none), &mask, &T2M, &cfg);
        assert_eq!(at(&r.total, 2), 0.0);
        assert!(
            (at(&r.sliding, 1) - 1.0).abs() < 1e-6,
            "no predicted contact, no sliding"
        );
        let all = Tensor::ones([1, 3, 4], (Kind::Float, tch::Device::Cpu));
        let r = frame_rewards(&j, Some(&all), &mask, &T2M, &cfg);
        assert!((at(&r.sliding, 1) - (-(0.1 - SLIDE_TOLERANCE_M)).exp()).abs() < 1e-5);
    }
}
