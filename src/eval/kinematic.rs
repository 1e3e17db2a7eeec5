//! Coarse motion classes from a handful of kinematic features of the joints.
//!
//! A model-free check that a text-to-motion model made the *kind* of motion a prompt asked for
//! ("someone hops twice" -> a jump, "the person waves with his right arm" -> a right-hand wave):
//! interpretable where the learned evaluator's retrieval is a black box, and independent of it.
//! Thresholds are set on the procedural corpus's families (`tests/eval_kinematic.rs`); the real
//! MDM output in `../shared` ("a person is running in circle") is locomotion too.
use crate::motion::skeleton::Skeleton;
use ndarray::ArrayView3;
use serde::{Deserialize, Serialize};
use std::fmt;

/// A hand counts as raised when the wrist is this far above its shoulder.
pub const HAND_RAISED_ABOVE_SHOULDER_M: f32 = 0.10;
/// A motion waves with a hand raised in at least this fraction of its frames.
pub const WAVE_MIN_RAISED_FRACTION: f32 = 0.25;
/// The pelvis rises this far above its median height in a jump (a run's bounce stays below).
pub const JUMP_MIN_RISE_M: f32 = 0.12;
/// Both feet (every foot joint) this far above the lowest foot height of the motion: airborne.
pub const AIRBORNE_FOOT_HEIGHT_M: f32 = 0.08;
/// An ankle raised this far above its lowest height while the other stays down: a kick.
pub const KICK_MIN_ANKLE_RISE_M: f32 = 0.35;
/// An ankle within this of its lowest height counts as down (the standing leg of a kick).
pub const ANKLE_DOWN_TOLERANCE_M: f32 = 0.05;
/// The pelvis drops this far below its starting height in a squat, sit or pick-up.
pub const CROUCH_MIN_DROP_M: f32 = 0.25;
/// Largest horizontal distance of the pelvis from its start above which a motion is locomotion.
pub const LOCOMOTION_MIN_TRAVEL_M: f32 = 0.5;
/// Mean pelvis speed separating walking from jogging and running.
pub const RUN_MIN_SPEED_M_S: f32 = 2.0;
/// Half-width of the moving average over the pelvis ground track before measuring speed.
pub const SPEED_SMOOTHING_FRAMES: usize = 4;

/// Which side of the body.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Side {
    Left,
    Right,
    Both,
}

/// What a motion does, coarsely.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MotionClass {
    /// Jumps or hops (in place or forward).
    Jump,
    /// Waves with one or both raised hands.
    Wave(Side),
    /// Kicks with one leg.
    Kick(Side),
    /// Squats, sits down or crouches to pick something up.
    Crouch,
    /// Jogs or runs.
    Run,
    /// Walks (any direction, turning or circling).
    Walk,
    /// None of the above (standing, turning in place, punching, ...).
    Other,
}

impl MotionClass {
    /// The class without its side (`wave`, `kick`, ...): what a prompt's family decides.
    pub fn family(&self) -> &'static str {
        match self {
            MotionClass::Jump => "jump",
            MotionClass::Wave(_) => "wave",
            MotionClass::Kick(_) => "kick",
            MotionClass::Crouch => "crouch",
            MotionClass::Run => "run",
            MotionClass::Walk => "walk",
            MotionClass::Other => "other",
        }
    }
}

impl fmt::Display for MotionClass {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let side = |s: &Side| match s {
            Side::Left => "left",
            Side::Right => "right",
            Side::Both => "both",
        };
        match self {
            MotionClass::Wave(s) | MotionClass::Kick(s) => write!(f, "{} ({})", self.family(), side(s)),
            _ => f.write_str(self.family()),
        }
    }
}

/// The features [`classify`] decides on.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct KinematicFeatures {
    /// Largest horizontal distance of the pelvis from where it started, metres (a walk in a
    /// circle travels its diameter).
    pub travel_m: f32,
    /// Length of the (smoothed) pelvis ground track over the duration, m/s.
    pub mean_speed_m_s: f32,
    /// Highest pelvis height minus its median height, metres.
    pub pelvis_rise_m: f32,
    /// Starting pelvis height minus the lowest pelvis height, metres.
    pub pelvis_drop_m: f32,
    /// Fraction of frames with every foot joint above [`AIRBORNE_FOOT_HEIGHT_M`].
    pub airborne_fraction: f32,
    /// Fraction of frames with the left / right wrist raised above its shoulder.
    pub left_hand_raised_fraction: f32,
    pub right_hand_raised_fraction: f32,
    /// Highest rise of the left / right ankle above its own lowest height, in frames where the
    /// other ankle is down ([`ANKLE_DOWN_TOLERANCE_M`]), metres.
    pub left_ankle_rise_m: f32,
    pub right_ankle_rise_m: f32,
}

/// Features of joints `[T, J, 3]` (metres, y up) of `skel` at `skel.fps`.
pub fn kinematic_features(joints: ArrayView3<f32>, skel: &Skeleton) -> anyhow::Result<KinematicFeatures> {
    let (t, j, c) = joints.dim();
    anyhow::ensure!(t >= 2, "need at least 2 frames, got {t}");
    anyhow::ensure!(j == skel.num_joints() && c == 3, "joints {:?} do not fit the {} skeleton", joints.dim(), skel.name);
    anyhow::ensure!(joints.iter().all(|v| v.is_finite()), "joints contain NaN or infinity");
    let idx = |n: &str| skel.joint_index(n).ok_or_else(|| anyhow::anyhow!("{} skeleton has no joint {n}", skel.name));
    let (pelvis, ls, rs) = (0usize, idx("left_shoulder")?, idx("right_shoulder")?);
    let (lw, rw) = (idx("left_wrist")?, idx("right_wrist")?);
    let (la, ra) = (skel.left_foot[0], skel.right_foot[0]);
    let y = |f: usize, k: usize| joints[[f, k, 1]];
    let frac = |pred: &dyn Fn(usize) -> bool| (0..t).filter(|&f| pred(f)).count() as f32 / t as f32;

    // Pelvis ground track, smoothed over +-SPEED_SMOOTHING_FRAMES: generated motions jitter
    // frame to frame, and that jitter would add path length (and make a walk look like a run).
    let track: Vec<(f32, f32)> = (0..t)
        .map(|f| {
            let (lo, hi) = (f.saturating_sub(SPEED_SMOOTHING_FRAMES), (f + SPEED_SMOOTHING_FRAMES).min(t - 1));
            let n = (hi - lo + 1) as f32;
            let sum = (lo..=hi).fold((0.0, 0.0), |a, g| (a.0 + joints[[g, pelvis, 0]], a.1 + joints[[g, pelvis, 2]]));
            (sum.0 / n, sum.1 / n)
        })
        .collect();
    let dist = |a: (f32, f32), b: (f32, f32)| ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
    let travel_m = track.iter().map(|&p| dist(track[0], p)).fold(0.0f32, f32::max);
    let path_m: f32 = track.windows(2).map(|w| dist(w[0], w[1])).sum();
    let mut heights: Vec<f32> = (0..t).map(|f| y(f, pelvis)).collect();
    let start_h = heights[0];
    heights.sort_by(f32::total_cmp);
    let foot_floor = skel.feet().iter().flat_map(|&k| (0..t).map(move |f| (f, k))).map(|(f, k)| y(f, k)).fold(f32::INFINITY, f32::min);
    let floor = |k: usize| (0..t).map(|f| y(f, k)).fold(f32::INFINITY, f32::min);
    let (la_floor, ra_floor) = (floor(la), floor(ra));
    let rise = |a: usize, a_floor: f32, other: usize, o_floor: f32| {
        (0..t).filter(|&f| y(f, other) - o_floor < ANKLE_DOWN_TOLERANCE_M).map(|f| y(f, a) - a_floor).fold(0.0f32, f32::max)
    };
    Ok(KinematicFeatures {
        travel_m,
        mean_speed_m_s: path_m * skel.fps / (t - 1) as f32,
        pelvis_rise_m: heights[t - 1] - heights[t / 2],
        pelvis_drop_m: start_h - heights[0],
        airborne_fraction: frac(&|f| skel.feet().iter().all(|&k| y(f, k) - foot_floor > AIRBORNE_FOOT_HEIGHT_M)),
        left_hand_raised_fraction: frac(&|f| y(f, lw) - y(f, ls) > HAND_RAISED_ABOVE_SHOULDER_M),
        right_hand_raised_fraction: frac(&|f| y(f, rw) - y(f, rs) > HAND_RAISED_ABOVE_SHOULDER_M),
        left_ankle_rise_m: rise(la, la_floor, ra, ra_floor),
        right_ankle_rise_m: rise(ra, ra_floor, la, la_floor),
    })
}

/// The class of a motion from its features; the first rule that fires wins (a wave while
/// walking is a wave; running, whose flight phases also lift the pelvis, is told from jumping
/// by its speed; a jump forward is a jump, not a walk).
pub fn classify(k: &KinematicFeatures) -> MotionClass {
    let (l, r) = (k.left_hand_raised_fraction >= WAVE_MIN_RAISED_FRACTION, k.right_hand_raised_fraction >= WAVE_MIN_RAISED_FRACTION);
    if l || r {
        return MotionClass::Wave(match (l, r) {
            (true, true) => Side::Both,
            (true, false) => Side::Left,
            _ => Side::Right,
        });
    }
    let moving = k.travel_m >= LOCOMOTION_MIN_TRAVEL_M;
    if moving && k.mean_speed_m_s >= RUN_MIN_SPEED_M_S {
        return MotionClass::Run;
    }
    if k.pelvis_rise_m >= JUMP_MIN_RISE_M && k.airborne_fraction > 0.0 {
        return MotionClass::Jump;
    }
    if moving {
        return MotionClass::Walk;
    }
    let kick = k.left_ankle_rise_m.max(k.right_ankle_rise_m);
    if kick >= KICK_MIN_ANKLE_RISE_M {
        return MotionClass::Kick(if k.left_ankle_rise_m >= k.right_ankle_rise_m { Side::Left } else { Side::Right });
    }
    if k.pelvis_drop_m >= CROUCH_MIN_DROP_M {
        return MotionClass::Crouch;
    }
    MotionClass::Other
}

/// [`kinematic_features`] then [`classify`].
pub fn classify_joints(joints: ArrayView3<f32>, skel: &Skeleton) -> anyhow::Result<MotionClass> {
    Ok(classify(&kinematic_features(joints, skel)?))
}
