//! Coarse motion classes from a handful of kinematic features of the joints.
//!
//! A model-free check that a text-to-motion model made the *kind* of motion a prompt asked for
//! ("someone hops twice" -> a jump, "the person waves with his right arm" -> a right-hand wave):
//! interpretable where the learned evaluator's retrieval is a black box, and independent of it.
//! Thresholds are set on the procedural corpus's families (`tests/eval_kinematic.rs`); the real
//! MDM output in `../shared` ("a person is running in circle") is locomotion too.
pub use crate::motion::side::Side;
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
/// A wrist this far ahead of its shoulder (horizontally, along the body's facing) reaches
/// forward: a punch (the corpus's punches reach ~0.45 m, arms hanging ~0.05 m).
pub const PUNCH_MIN_REACH_M: f32 = 0.35;
/// Both wrists reaching within this of each other: both hands punched.
pub const PUNCH_BOTH_MARGIN_M: f32 = 0.08;
/// A heading change this large (radians, 30 degrees) is a turn (the corpus's smallest turns are
/// 45 degrees, its straight walks stay within a few).
pub const TURN_MIN_RAD: f32 = std::f32::consts::FRAC_PI_6;
/// Frames averaged at each end when measuring heading and displacement (smooths generated jitter).
pub const END_AVERAGE_FRAMES: usize = 5;

// The classes of the families robot users asked for (issue 35), set on the corpus's own motions
// of them (`tests/eval_kinematic.rs`) with margins to the other families'.
/// A raised wrist within this of the head joint is at the brow: a salute (arms hanging are
/// ~0.6 m away, a wave's hand ~0.35 m, a boxing guard's fist ~0.2 m but not raised).
pub const SALUTE_MAX_WRIST_HEAD_M: f32 = 0.24;
/// A salute holds a hand at the brow in at least this fraction of the frames.
pub const SALUTE_MIN_FRACTION: f32 = 0.25;
/// A raised hand moving slower than this (mean speed relative to its shoulder while it is up,
/// [`RAISE_EDGE_S`] in from either end of each time it is up) is held up, not waving (the
/// corpus's waves swing the hand at 0.6-1.3 m/s, the shipped default's at 0.4-1.0 m/s; a held
/// arm sways at a few cm/s).
pub const RAISE_MAX_WRIST_SPEED_M_S: f32 = 0.3;
/// Seconds left out at either end of each stretch of frames a hand is raised when measuring
/// how still it is (the hand going up and coming down).
pub const RAISE_EDGE_S: f32 = 0.4;
/// A raised arm is held up high: the wrist this far above its shoulder (median over the same
/// frames as the speed; the corpus's raised arms 0.38-0.47 m, its low waves ~0.15 m).
pub const RAISE_MIN_HEIGHT_M: f32 = 0.3;
/// ... and straight: the elbow bent less than this (median angle between upper arm and forearm
/// over those frames, rad; the corpus's raised arms ~0.05, the shipped default's waves, whose
/// hand is held up rather than swung, 0.43-0.52).
pub const RAISE_MAX_ELBOW_BEND_RAD: f32 = 0.3;
/// Clapping hands stay this close to the body: each wrist less far ahead of its shoulder than
/// this (a punch reaches farther, [`PUNCH_MIN_REACH_M`]; the corpus's claps ~0.3 m).
pub const CLAP_MAX_REACH_M: f32 = PUNCH_MIN_REACH_M;
/// Wrists closer than this have met (a clap; the wrist joints of pressed palms are ~7 cm apart,
/// of a boxing guard's fists ~12 cm).
pub const CLAP_MAX_WRIST_GAP_M: f32 = 0.1;
/// Wrists farther apart than this have parted again between claps.
pub const CLAP_MIN_OPEN_GAP_M: f32 = 0.3;
/// A motion claps when its hands meet at least this many times.
pub const CLAP_MIN_COUNT: u32 = 2;
/// Forward torso tilt (pelvis to neck, max minus min over the motion) of a bow, rad (26 deg).
pub const BOW_MIN_TORSO_BEND_RAD: f32 = 0.45;
/// Sideways torso tilt range of a side stretch, rad.
pub const STRETCH_MIN_TORSO_SIDE_RAD: f32 = 0.25;
/// A pointing arm reaches at least this far ahead of its shoulder...
pub const POINT_MIN_REACH_M: f32 = 0.35;
/// ... within this of shoulder height ...
pub const POINT_MAX_HEIGHT_OFF_M: f32 = 0.25;
/// ... for at least this long without a break, seconds (the corpus's punches are out ~0.3 s, the
/// shipped default's up to 0.75 s; its points 1.2 s and more).
pub const POINT_MIN_HOLD_S: f32 = 1.0;
/// A hand held out for a handshake reaches at least this far ahead of its shoulder...
pub const SHAKE_MIN_REACH_M: f32 = 0.22;
/// ... and hangs between these depths below the shoulder, metres ...
pub const SHAKE_DEPTH_RANGE_M: (f32, f32) = (0.15, 0.45);
/// ... for at least this long without a break, seconds.
pub const SHAKE_MIN_HOLD_S: f32 = 1.0;
/// A throw's wind-up: the wrist at least this far behind its shoulder...
pub const THROW_MIN_WINDUP_BEHIND_M: f32 = 0.12;
/// ... and above it by at least this ...
pub const THROW_MIN_WINDUP_ABOVE_M: f32 = 0.05;
/// ... then at least this far ahead of it within [`THROW_MAX_RELEASE_S`].
pub const THROW_MIN_RELEASE_REACH_M: f32 = 0.2;
/// See [`THROW_MIN_RELEASE_REACH_M`], seconds.
pub const THROW_MAX_RELEASE_S: f32 = 0.8;
/// Hands on hips: each elbow at least this far out from its shoulder (along the body's left)...
pub const AKIMBO_MIN_ELBOW_OUT_M: f32 = 0.08;
/// ... bent at least this much (the angle between upper arm and forearm, rad: arms hanging a
/// little out are bent ~0.3) ...
pub const AKIMBO_MIN_ELBOW_BEND_RAD: f32 = 1.0;
/// ... each wrist between these depths below its shoulder ...
pub const AKIMBO_WRIST_DEPTH_RANGE_M: (f32, f32) = (0.2, 0.55);
/// ... and within this of its shoulder along the facing (neither forward nor back) ...
pub const AKIMBO_MAX_WRIST_REACH_M: f32 = 0.2;
/// ... in at least this fraction of the frames.
pub const AKIMBO_MIN_FRACTION: f32 = 0.35;
/// An ankle this far above its lowest height while the other ankle is down is lifted (a march
/// step, a leg held up; a turning step lifts it ~8 cm).
pub const LIFT_MIN_ANKLE_RISE_M: f32 = 0.12;
/// A march lifts each foot at least this many times.
pub const MARCH_MIN_LIFTS: u32 = 2;
/// Standing on one leg holds the other foot lifted for at least this long, seconds.
pub const ONE_LEG_MIN_HOLD_S: f32 = 1.2;
/// A lunge's feet apart along the facing, both toes down, metres (a stance is ~0.05 m).
pub const LUNGE_MIN_SPLIT_M: f32 = 0.45;
/// A lunge lowers the pelvis at least this far below its start, metres (a brisk walk's double
/// support ~0.17).
pub const LUNGE_MIN_DROP_M: f32 = 0.2;
/// A lunge stays in place: the pelvis never this far from where it started, metres (half a
/// step out and back; a circle walked travels its diameter).
pub const LUNGE_MAX_TRAVEL_M: f32 = 0.8;
/// A crouched pelvis is below this many leg lengths (hip-knee-ankle) above the floor (standing
/// ~1.12, walking >= 1.0, running >= 0.89 in the corpus, its crouch-walk ~0.8).
pub const CROUCH_WALK_MAX_PELVIS_LEGS: f32 = 0.88;
/// A crouch-walk is crouched in at least this fraction of its frames.
pub const CROUCH_WALK_MIN_FRACTION: f32 = 0.6;
/// A crouch-walk is slower than this (the corpus's: 0.45-0.8 m/s; its runs are >= 2 m/s).
pub const CROUCH_WALK_MAX_SPEED_M_S: f32 = 1.3;
/// The standing gestures (bow, clap, salute, point, raise, hands on hips, handshake, throw,
/// stretch, one leg) keep the pelvis within this of its starting height, metres (a shallow
/// squat drops it 0.18 m and more).
pub const STANDING_MAX_DROP_M: f32 = 0.12;
/// A toe within this of the lowest foot height is down (lunge stances).
pub const TOE_DOWN_TOLERANCE_M: f32 = 0.05;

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
    /// Punches forward with one hand or both, standing.
    Punch(Side),
    /// Turns in place to one side.
    Turn(Side),
    /// Jogs or runs.
    Run,
    /// Walks (any direction, turning or circling).
    Walk,
    /// Bows from the waist.
    Bow,
    /// Claps the hands.
    Clap,
    /// Salutes with one hand at the brow.
    Salute(Side),
    /// Points with one straight arm, held.
    Point(Side),
    /// Raises one or both arms and holds them up.
    Raise(Side),
    /// Stands with the hands on the hips.
    HandsOnHips,
    /// Holds one hand out low in front (a handshake).
    Handshake(Side),
    /// Throws overhand with one arm.
    Throw(Side),
    /// Marches in place, lifting each foot in turn.
    March,
    /// Stands on one leg (the side is the leg stood on).
    OneLeg(Side),
    /// Lunges forward (the side is the leg in front).
    Lunge(Side),
    /// Stretches both arms overhead, bending to the side.
    Stretch,
    /// Walks crouched.
    CrouchWalk,
    /// None of the above (standing, swaying, ...).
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
            MotionClass::Punch(_) => "punch",
            MotionClass::Turn(_) => "turn",
            MotionClass::Run => "run",
            MotionClass::Walk => "walk",
            MotionClass::Bow => "bow",
            MotionClass::Clap => "clap",
            MotionClass::Salute(_) => "salute",
            MotionClass::Point(_) => "point",
            MotionClass::Raise(_) => "raise",
            MotionClass::HandsOnHips => "hands_on_hips",
            MotionClass::Handshake(_) => "handshake",
            MotionClass::Throw(_) => "throw",
            MotionClass::March => "march",
            MotionClass::OneLeg(_) => "one_leg",
            MotionClass::Lunge(_) => "lunge",
            MotionClass::Stretch => "stretch",
            MotionClass::CrouchWalk => "crouch_walk",
            MotionClass::Other => "other",
        }
    }

    /// The side of a one-sided class (wave, kick, punch, turn, salute, point, raise,
    /// handshake, throw, one leg, lunge).
    pub fn side(&self) -> Option<Side> {
        match self {
            MotionClass::Wave(s)
            | MotionClass::Kick(s)
            | MotionClass::Punch(s)
            | MotionClass::Turn(s)
            | MotionClass::Salute(s)
            | MotionClass::Point(s)
            | MotionClass::Raise(s)
            | MotionClass::Handshake(s)
            | MotionClass::Throw(s)
            | MotionClass::OneLeg(s)
            | MotionClass::Lunge(s) => Some(*s),
            _ => None,
        }
    }
}

impl fmt::Display for MotionClass {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.side() {
            Some(s) => write!(f, "{} ({})", self.family(), s.name()),
            None => f.write_str(self.family()),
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
    /// The right wrist's, as `left_hand_raised_fraction`.
    pub right_hand_raised_fraction: f32,
    /// Highest rise of the left / right ankle above its own lowest height, in frames where the
    /// other ankle is down ([`ANKLE_DOWN_TOLERANCE_M`]), metres.
    pub left_ankle_rise_m: f32,
    /// The right ankle's, as `left_ankle_rise_m`, metres.
    pub right_ankle_rise_m: f32,
    /// Farthest the left / right wrist gets ahead of its shoulder, horizontally along the body's
    /// facing of that frame, metres (a punch's reach).
    pub left_reach_m: f32,
    /// The right wrist's, as `left_reach_m`, metres.
    pub right_reach_m: f32,
    /// Signed change of the body's heading from the first to the last frames, radians,
    /// accumulated frame to frame (a full circle is ~2 pi); positive turns left
    /// (counter-clockwise seen from above, y up).
    pub heading_change_rad: f32,
    /// Pelvis displacement from the first to the last frames along the starting facing
    /// (negative: backwards) and along the starting left, metres.
    pub forward_m: f32,
    /// Displacement along the starting left, metres (see `forward_m`).
    pub leftward_m: f32,
    // Issue 35's gestures; absent (0) in features written before them.
    /// Fraction of frames with the left wrist raised and at the brow ([`SALUTE_MAX_WRIST_HEAD_M`]).
    #[serde(default)]
    pub left_wrist_at_head_fraction: f32,
    /// The right wrist's, as `left_wrist_at_head_fraction`.
    #[serde(default)]
    pub right_wrist_at_head_fraction: f32,
    /// Mean speed of the left wrist relative to its shoulder while it is raised, the first and
    /// last [`RAISE_EDGE_S`] of each time it is up left out, m/s.
    #[serde(default)]
    pub left_raised_wrist_speed_m_s: f32,
    /// The right wrist's, as `left_raised_wrist_speed_m_s`.
    #[serde(default)]
    pub right_raised_wrist_speed_m_s: f32,
    /// Median height of the left wrist above its shoulder over the frames of
    /// `left_raised_wrist_speed_m_s`, metres (0 when never raised).
    #[serde(default)]
    pub left_raised_height_m: f32,
    /// The right wrist's, as `left_raised_height_m`.
    #[serde(default)]
    pub right_raised_height_m: f32,
    /// Median bend of the left elbow over the frames of `left_raised_wrist_speed_m_s`, rad.
    #[serde(default)]
    pub left_raised_elbow_rad: f32,
    /// The right elbow's, as `left_raised_elbow_rad`.
    #[serde(default)]
    pub right_raised_elbow_rad: f32,
    /// Times the wrists met ([`CLAP_MAX_WRIST_GAP_M`]) after parting ([`CLAP_MIN_OPEN_GAP_M`]).
    #[serde(default)]
    pub claps: u32,
    /// Forward torso tilt (pelvis to neck from vertical along the facing), max minus min, rad.
    #[serde(default)]
    pub torso_bend_rad: f32,
    /// Sideways torso tilt (along the body's left), max minus min, rad.
    #[serde(default)]
    pub torso_side_rad: f32,
    /// Longest hold of the left arm pointing ([`POINT_MIN_REACH_M`] ahead at shoulder height), s.
    #[serde(default)]
    pub left_point_hold_s: f32,
    /// The right arm's, as `left_point_hold_s`.
    #[serde(default)]
    pub right_point_hold_s: f32,
    /// Longest hold of the left hand out low in front ([`SHAKE_MIN_REACH_M`]), s.
    #[serde(default)]
    pub left_shake_hold_s: f32,
    /// The right hand's, as `left_shake_hold_s`.
    #[serde(default)]
    pub right_shake_hold_s: f32,
    /// Overhand throws of the left arm: wind-ups behind and above the shoulder followed by a
    /// reach ahead ([`THROW_MIN_RELEASE_REACH_M`]).
    #[serde(default)]
    pub left_throws: u32,
    /// The right arm's, as `left_throws`.
    #[serde(default)]
    pub right_throws: u32,
    /// Fraction of frames with both hands on the hips ([`AKIMBO_MIN_ELBOW_OUT_M`]).
    #[serde(default)]
    pub akimbo_fraction: f32,
    /// Times the left ankle was lifted [`LIFT_MIN_ANKLE_RISE_M`] while the right stayed down.
    #[serde(default)]
    pub left_ankle_lifts: u32,
    /// The right ankle's, as `left_ankle_lifts`.
    #[serde(default)]
    pub right_ankle_lifts: u32,
    /// Longest time the left ankle stayed lifted while the right was down, s.
    #[serde(default)]
    pub left_lift_hold_s: f32,
    /// The right ankle's, as `left_lift_hold_s`.
    #[serde(default)]
    pub right_lift_hold_s: f32,
    /// Largest fore-aft distance of the left toe ahead of the right, both down, metres.
    #[serde(default)]
    pub left_ahead_split_m: f32,
    /// The right toe's ahead of the left, as `left_ahead_split_m`.
    #[serde(default)]
    pub right_ahead_split_m: f32,
    /// Fraction of frames with the pelvis crouched ([`CROUCH_WALK_MAX_PELVIS_LEGS`]).
    #[serde(default)]
    pub crouched_fraction: f32,
}

/// Which way a locomotion went relative to where the body faced at its start.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Direction {
    /// Along the starting facing.
    Forward,
    /// Against the starting facing.
    Backward,
    /// To the starting left.
    Left,
    /// To the starting right.
    Right,
}

impl Direction {
    /// `forward`, `backward`, `left`, `right`.
    pub fn name(&self) -> &'static str {
        match self {
            Direction::Forward => "forward",
            Direction::Backward => "backward",
            Direction::Left => "left",
            Direction::Right => "right",
        }
    }
}

impl KinematicFeatures {
    /// The side the body turned to, when it turned at least [`TURN_MIN_RAD`] (a circle walked
    /// counter-clockwise turns left).
    pub fn turn_side(&self) -> Option<Side> {
        if self.heading_change_rad >= TURN_MIN_RAD {
            Some(Side::Left)
        } else if self.heading_change_rad <= -TURN_MIN_RAD {
            Some(Side::Right)
        } else {
            None
        }
    }

    /// The dominant direction of the net displacement relative to the starting facing, when the
    /// pelvis ended at least [`LOCOMOTION_MIN_TRAVEL_M`] from where it started.
    pub fn travel_direction(&self) -> Option<Direction> {
        let (f, l) = (self.forward_m, self.leftward_m);
        if f.hypot(l) < LOCOMOTION_MIN_TRAVEL_M {
            return None;
        }
        Some(if f.abs() >= l.abs() {
            if f > 0.0 {
                Direction::Forward
            } else {
                Direction::Backward
            }
        } else if l > 0.0 {
            Direction::Left
        } else {
            Direction::Right
        })
    }
}

/// Features of joints `[T, J, 3]` (metres, y up) of `skel` at `skel.fps`.
// Over 120 lines: each feature is a few lines over the same per-frame facing and ground track
// computed once at the top; apart they would recompute or pass them around.
pub fn kinematic_features(
    joints: ArrayView3<f32>,
    skel: &Skeleton,
) -> anyhow::Result<KinematicFeatures> {
    let (t, j, c) = joints.dim();
    anyhow::ensure!(t >= 2, "need at least 2 frames, got {t}");
    anyhow::ensure!(
        j == skel.num_joints() && c == 3,
        "joints {:?} do not fit the {} skeleton",
        joints.dim(),
        skel.name
    );
    anyhow::ensure!(
        joints.iter().all(|v| v.is_finite()),
        "joints contain NaN or infinity"
    );
    let idx = |n: &str| {
        skel.joint_index(n)
            .ok_or_else(|| anyhow::anyhow!("{} skeleton has no joint {n}", skel.name))
    };
    let (pelvis, ls, rs) = (0usize, idx("left_shoulder")?, idx("right_shoulder")?);
    let (lw, rw) = (idx("left_wrist")?, idx("right_wrist")?);
    let (la, ra) = (skel.left_foot[0], skel.right_foot[0]);
    let (lh, rh) = (idx("left_hip")?, idx("right_hip")?);
    let y = |f: usize, k: usize| joints[[f, k, 1]];
    let xz = |f: usize, k: usize| (joints[[f, k, 0]], joints[[f, k, 2]]);
    // Facing of each frame, (x, z): the left-pointing hip + shoulder axis turned by -90 degrees
    // about y (left x up = forward; with y up, a body facing +z has its left at +x).
    let facing: Vec<(f32, f32)> = (0..t)
        .map(|f| {
            let (a, b, c, d) = (xz(f, lh), xz(f, rh), xz(f, ls), xz(f, rs));
            let (lx, lz) = (a.0 - b.0 + c.0 - d.0, a.1 - b.1 + c.1 - d.1);
            let n = lx.hypot(lz).max(1e-6);
            (-lz / n, lx / n)
        })
        .collect();
    let yaw: Vec<f32> = facing.iter().map(|&(fx, fz)| fx.atan2(fz)).collect();
    let wrap = |a: f32| {
        (a + std::f32::consts::PI).rem_euclid(std::f32::consts::TAU) - std::f32::consts::PI
    };
    let mut heading = vec![0.0f32; t];
    for f in 1..t {
        heading[f] = heading[f - 1] + wrap(yaw[f] - yaw[f - 1]);
    }
    let ends = END_AVERAGE_FRAMES.min(t / 2).max(1);
    let avg = |xs: &[f32]| xs.iter().sum::<f32>() / xs.len() as f32;
    let heading_change_rad = avg(&heading[t - ends..]) - avg(&heading[..ends]);
    let reach = |w: usize, sh: usize| {
        (0..t)
            .map(|f| {
                let ((wx, wz), (sx, sz), (fx, fz)) = (xz(f, w), xz(f, sh), facing[f]);
                (wx - sx) * fx + (wz - sz) * fz
            })
            .fold(f32::NEG_INFINITY, f32::max)
    };
    let frac = |pred: &dyn Fn(usize) -> bool| (0..t).filter(|&f| pred(f)).count() as f32 / t as f32;

    // Pelvis ground track, smoothed over +-SPEED_SMOOTHING_FRAMES: generated motions jitter
    // frame to frame, and that jitter would add path length (and make a walk look like a run).
    let track: Vec<(f32, f32)> = (0..t)
        .map(|f| {
            let (lo, hi) = (
                f.saturating_sub(SPEED_SMOOTHING_FRAMES),
                (f + SPEED_SMOOTHING_FRAMES).min(t - 1),
            );
            let n = (hi - lo + 1) as f32;
            let sum = (lo..=hi).fold((0.0, 0.0), |a, g| {
                (a.0 + joints[[g, pelvis, 0]], a.1 + joints[[g, pelvis, 2]])
            });
            (sum.0 / n, sum.1 / n)
        })
        .collect();
    let dist = |a: (f32, f32), b: (f32, f32)| ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
    let mean_xz = |ps: &[(f32, f32)]| {
        let n = ps.len() as f32;
        ps.iter()
            .fold((0.0, 0.0), |a, p| (a.0 + p.0 / n, a.1 + p.1 / n))
    };
    let (p0, p1, f0) = (
        mean_xz(&track[..ends]),
        mean_xz(&track[t - ends..]),
        mean_xz(&facing[..ends]),
    );
    let f0n = f0.0.hypot(f0.1).max(1e-6);
    let (fx, fz) = (f0.0 / f0n, f0.1 / f0n);
    let (dx, dz) = (p1.0 - p0.0, p1.1 - p0.1);
    let travel_m = track
        .iter()
        .map(|&p| dist(track[0], p))
        .fold(0.0f32, f32::max);
    let path_m: f32 = track.windows(2).map(|w| dist(w[0], w[1])).sum();
    let mut heights: Vec<f32> = (0..t).map(|f| y(f, pelvis)).collect();
    let start_h = heights[0];
    heights.sort_by(f32::total_cmp);
    let foot_floor = skel
        .feet()
        .iter()
        .flat_map(|&k| (0..t).map(move |f| (f, k)))
        .map(|(f, k)| y(f, k))
        .fold(f32::INFINITY, f32::min);
    let floor = |k: usize| (0..t).map(|f| y(f, k)).fold(f32::INFINITY, f32::min);
    let (la_floor, ra_floor) = (floor(la), floor(ra));
    let rise = |a: usize, a_floor: f32, other: usize, o_floor: f32| {
        (0..t)
            .filter(|&f| y(f, other) - o_floor < ANKLE_DOWN_TOLERANCE_M)
            .map(|f| y(f, a) - a_floor)
            .fold(0.0f32, f32::max)
    };
    let g = gesture_features(joints, skel, &facing)?;
    Ok(KinematicFeatures {
        travel_m,
        mean_speed_m_s: path_m * skel.fps / (t - 1) as f32,
        pelvis_rise_m: heights[t - 1] - heights[t / 2],
        pelvis_drop_m: start_h - heights[0],
        airborne_fraction: frac(&|f| {
            skel.feet()
                .iter()
                .all(|&k| y(f, k) - foot_floor > AIRBORNE_FOOT_HEIGHT_M)
        }),
        left_hand_raised_fraction: frac(&|f| y(f, lw) - y(f, ls) > HAND_RAISED_ABOVE_SHOULDER_M),
        right_hand_raised_fraction: frac(&|f| y(f, rw) - y(f, rs) > HAND_RAISED_ABOVE_SHOULDER_M),
        left_ankle_rise_m: rise(la, la_floor, ra, ra_floor),
        right_ankle_rise_m: rise(ra, ra_floor, la, la_floor),
        left_reach_m: reach(lw, ls),
        right_reach_m: reach(rw, rs),
        heading_change_rad,
        forward_m: dx * fx + dz * fz,
        // Left of a facing (fx, fz) is (fz, -fx): facing +z has its left at +x.
        leftward_m: dx * fz - dz * fx,
        ..g
    })
}

/// The longest run of consecutive `true`s in `xs`.
fn longest_run(xs: impl Iterator<Item = bool>) -> usize {
    let (mut best, mut cur) = (0, 0);
    for x in xs {
        cur = if x { cur + 1 } else { 0 };
        best = best.max(cur);
    }
    best
}

/// Times `xs` enters `hit` after having been in `reset` (or at the start) since the last entry:
/// a count of events with hysteresis.
fn count_events(xs: impl Iterator<Item = (bool, bool)>) -> u32 {
    let (mut n, mut armed) = (0, true);
    for (hit, reset) in xs {
        if armed && hit {
            n += 1;
            armed = false;
        } else if reset {
            armed = true;
        }
    }
    n
}

/// The features of issue 35's gestures (bow, clap, salute, point, raise, hands on hips,
/// handshake, throw, march, one leg, lunge, stretch, crouch-walk): every other field of the
/// result is 0. `facing` is each frame's horizontal facing (x, z) as `kinematic_features` has it.
// Over 120 lines: one per-frame pass per feature over the same body-frame vectors.
fn gesture_features(
    joints: ArrayView3<f32>,
    skel: &Skeleton,
    facing: &[(f32, f32)],
) -> anyhow::Result<KinematicFeatures> {
    let t = joints.dim().0;
    let idx = |n: &str| {
        skel.joint_index(n)
            .ok_or_else(|| anyhow::anyhow!("{} skeleton has no joint {n}", skel.name))
    };
    let (neck, head) = (idx("neck")?, idx("head")?);
    let sh = [idx("left_shoulder")?, idx("right_shoulder")?];
    let el = [idx("left_elbow")?, idx("right_elbow")?];
    let wr = [idx("left_wrist")?, idx("right_wrist")?];
    let ank = [skel.left_foot[0], skel.right_foot[0]];
    let toe = [skel.left_foot[1], skel.right_foot[1]];
    let knee = [idx("left_knee")?, idx("right_knee")?];
    let p = |f: usize, k: usize| [joints[[f, k, 0]], joints[[f, k, 1]], joints[[f, k, 2]]];
    let sub = |a: [f32; 3], b: [f32; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    let norm = |a: [f32; 3]| (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    // (left, up, forward) components of a world vector in frame f's body frame.
    let body = |f: usize, v: [f32; 3]| {
        let (fx, fz) = facing[f];
        (v[0] * fz - v[2] * fx, v[1], v[0] * fx + v[2] * fz)
    };
    let dt = 1.0 / skel.fps;
    let secs = |frames: usize| frames as f32 * dt;
    let frac = |n: usize| n as f32 / t as f32;
    // The angle between upper arm and forearm of side s in frame f (0: straight).
    let elbow_bend = |f: usize, s: usize| {
        let upper = sub(p(f, el[s]), p(f, sh[s]));
        let fore = sub(p(f, wr[s]), p(f, el[s]));
        let dot = upper[0] * fore[0] + upper[1] * fore[1] + upper[2] * fore[2];
        (dot / (norm(upper) * norm(fore)).max(1e-6))
            .clamp(-1.0, 1.0)
            .acos()
    };
    let mut g = KinematicFeatures::default();
    let mut wrist_head = [0.0f32; 2];
    let mut raised_speed = [0.0f32; 2];
    let mut raised_height = [0.0f32; 2];
    let mut raised_elbow = [0.0f32; 2];
    let mut point_hold = [0.0f32; 2];
    let mut shake_hold = [0.0f32; 2];
    let mut throws = [0u32; 2];
    for s in 0..2 {
        let rel = |f: usize| body(f, sub(p(f, wr[s]), p(f, sh[s])));
        wrist_head[s] = frac(
            (0..t)
                .filter(|&f| {
                    rel(f).1 > HAND_RAISED_ABOVE_SHOULDER_M
                        && norm(sub(p(f, wr[s]), p(f, head))) < SALUTE_MAX_WRIST_HEAD_M
                })
                .count(),
        );
        let raised: Vec<usize> = (0..t)
            .filter(|&f| rel(f).1 > HAND_RAISED_ABOVE_SHOULDER_M)
            .collect();
        // The raised frames without the first and last RAISE_EDGE_S of each stretch of them
        // (all of them where every stretch is shorter).
        let edge = (RAISE_EDGE_S / dt).round() as usize;
        let mut inner = Vec::new();
        let mut a = 0;
        while a < raised.len() {
            let mut b = a + 1;
            while b < raised.len() && raised[b] == raised[b - 1] + 1 {
                b += 1;
            }
            if b - a > 2 * edge {
                inner.extend_from_slice(&raised[a + edge..b - edge]);
            }
            a = b;
        }
        let held = if inner.is_empty() { &raised } else { &inner };
        let moved: f32 = held
            .iter()
            .filter(|&&f| f + 1 < t)
            .map(|&f| {
                let (a, b) = (
                    sub(p(f, wr[s]), p(f, sh[s])),
                    sub(p(f + 1, wr[s]), p(f + 1, sh[s])),
                );
                norm(sub(b, a)) / dt
            })
            .sum();
        raised_speed[s] = moved / held.len().max(1) as f32;
        let mut heights: Vec<f32> = held.iter().map(|&f| rel(f).1).collect();
        heights.sort_by(f32::total_cmp);
        raised_height[s] = heights.get(heights.len() / 2).copied().unwrap_or(0.0);
        let mut bends: Vec<f32> = held.iter().map(|&f| elbow_bend(f, s)).collect();
        bends.sort_by(f32::total_cmp);
        raised_elbow[s] = bends.get(bends.len() / 2).copied().unwrap_or(0.0);
        point_hold[s] = secs(longest_run((0..t).map(|f| {
            let (_, up, ahead) = rel(f);
            ahead >= POINT_MIN_REACH_M && up.abs() <= POINT_MAX_HEIGHT_OFF_M
        })));
        shake_hold[s] = secs(longest_run((0..t).map(|f| {
            let (_, up, ahead) = rel(f);
            ahead >= SHAKE_MIN_REACH_M
                && (SHAKE_DEPTH_RANGE_M.0..=SHAKE_DEPTH_RANGE_M.1).contains(&-up)
        })));
        let window = (THROW_MAX_RELEASE_S / dt).round() as usize;
        let mut f = 0;
        while f < t {
            let (_, up, ahead) = rel(f);
            if up >= THROW_MIN_WINDUP_ABOVE_M && ahead <= -THROW_MIN_WINDUP_BEHIND_M {
                if let Some(r) =
                    (f + 1..(f + window).min(t)).find(|&r| rel(r).2 >= THROW_MIN_RELEASE_REACH_M)
                {
                    throws[s] += 1;
                    f = r;
                }
            }
            f += 1;
        }
    }
    g.left_wrist_at_head_fraction = wrist_head[0];
    g.right_wrist_at_head_fraction = wrist_head[1];
    g.left_raised_wrist_speed_m_s = raised_speed[0];
    g.right_raised_wrist_speed_m_s = raised_speed[1];
    g.left_raised_height_m = raised_height[0];
    g.right_raised_height_m = raised_height[1];
    g.left_raised_elbow_rad = raised_elbow[0];
    g.right_raised_elbow_rad = raised_elbow[1];
    g.left_point_hold_s = point_hold[0];
    g.right_point_hold_s = point_hold[1];
    g.left_shake_hold_s = shake_hold[0];
    g.right_shake_hold_s = shake_hold[1];
    g.left_throws = throws[0];
    g.right_throws = throws[1];
    g.claps = count_events((0..t).map(|f| {
        let gap = norm(sub(p(f, wr[0]), p(f, wr[1])));
        (gap < CLAP_MAX_WRIST_GAP_M, gap > CLAP_MIN_OPEN_GAP_M)
    }));
    // Torso tilt: the pelvis -> neck vector's angle from vertical, forward and sideways.
    let (mut bend, mut side) = (Vec::with_capacity(t), Vec::with_capacity(t));
    for f in 0..t {
        let (l, u, a) = body(f, sub(p(f, neck), p(f, 0)));
        bend.push(a.atan2(u));
        side.push(l.atan2(u));
    }
    let range = |xs: &[f32]| {
        xs.iter().cloned().fold(f32::NEG_INFINITY, f32::max)
            - xs.iter().cloned().fold(f32::INFINITY, f32::min)
    };
    g.torso_bend_rad = range(&bend);
    g.torso_side_rad = range(&side);
    g.akimbo_fraction = frac(
        (0..t)
            .filter(|&f| {
                (0..2).all(|s| {
                    let sg = if s == 0 { 1.0 } else { -1.0 };
                    let (el_out, _, _) = body(f, sub(p(f, el[s]), p(f, sh[s])));
                    let (_, up, ahead) = body(f, sub(p(f, wr[s]), p(f, sh[s])));
                    sg * el_out >= AKIMBO_MIN_ELBOW_OUT_M
                        && elbow_bend(f, s) >= AKIMBO_MIN_ELBOW_BEND_RAD
                        && (AKIMBO_WRIST_DEPTH_RANGE_M.0..=AKIMBO_WRIST_DEPTH_RANGE_M.1)
                            .contains(&-up)
                        && ahead.abs() <= AKIMBO_MAX_WRIST_REACH_M
                })
            })
            .count(),
    );
    // Feet: lifts with the other ankle down, and splits with both toes down.
    let floor = |k: usize| (0..t).map(|f| p(f, k)[1]).fold(f32::INFINITY, f32::min);
    let ank_floor = [floor(ank[0]), floor(ank[1])];
    let toe_floor = floor(toe[0]).min(floor(toe[1]));
    let up = |f: usize, s: usize, by: f32| p(f, ank[s])[1] - ank_floor[s] >= by;
    let down = |f: usize, s: usize| p(f, ank[s])[1] - ank_floor[s] < ANKLE_DOWN_TOLERANCE_M;
    let mut lifts = [0u32; 2];
    let mut holds = [0.0f32; 2];
    for s in 0..2 {
        let o = 1 - s;
        lifts[s] = count_events(
            (0..t).map(|f| (up(f, s, LIFT_MIN_ANKLE_RISE_M) && down(f, o), down(f, s))),
        );
        holds[s] = secs(longest_run(
            (0..t).map(|f| up(f, s, LIFT_MIN_ANKLE_RISE_M) && down(f, o)),
        ));
    }
    g.left_ankle_lifts = lifts[0];
    g.right_ankle_lifts = lifts[1];
    g.left_lift_hold_s = holds[0];
    g.right_lift_hold_s = holds[1];
    let (mut l_ahead, mut r_ahead) = (0.0f32, 0.0f32);
    for f in 0..t {
        if (0..2).all(|s| p(f, toe[s])[1] - toe_floor < TOE_DOWN_TOLERANCE_M) {
            let (_, _, a) = body(f, sub(p(f, toe[0]), p(f, toe[1])));
            l_ahead = l_ahead.max(a);
            r_ahead = r_ahead.max(-a);
        }
    }
    g.left_ahead_split_m = l_ahead;
    g.right_ahead_split_m = r_ahead;
    let leg_m = skel.bone_lengths_m[knee[0]] + skel.bone_lengths_m[ank[0]];
    g.crouched_fraction = frac(
        (0..t)
            .filter(|&f| p(f, 0)[1] - toe_floor < CROUCH_WALK_MAX_PELVIS_LEGS * leg_m)
            .count(),
    );
    Ok(g)
}

/// `Left`, `Right` or `Both` from which of two sides holds.
fn sides(l: bool, r: bool) -> Side {
    match (l, r) {
        (true, true) => Side::Both,
        (true, false) => Side::Left,
        _ => Side::Right,
    }
}

/// The side whose value is larger (`Left` on a tie).
fn larger(l: f32, r: f32) -> Side {
    if l >= r {
        Side::Left
    } else {
        Side::Right
    }
}

/// The class of a motion from its features; the first rule that fires wins (a wave while
/// walking is a wave; running, whose flight phases also lift the pelvis, is told from jumping
/// by its speed; a jump forward is a jump, not a walk; a punch or a turn only standing).
/// Raised hands are told apart before waving (a throw's wind-up, a side stretch, a hand at the
/// brow, a hand held still), a lunge before locomotion (its step forward and back travels), a
/// crouched walk before walking, marching and a leg held up after kicking, a bow, hands on hips,
/// claps (hands that meet close to the chest, not reaching out as a punch does), a handshake and
/// pointing after crouching and before punching.
// Over 120 lines: one rule after another, in the order they must be tried.
pub fn classify(k: &KinematicFeatures) -> MotionClass {
    let standing_tall = k.pelvis_drop_m < STANDING_MAX_DROP_M;
    let (l, r) = (
        k.left_hand_raised_fraction >= WAVE_MIN_RAISED_FRACTION,
        k.right_hand_raised_fraction >= WAVE_MIN_RAISED_FRACTION,
    );
    if standing_tall && (k.left_throws > 0) != (k.right_throws > 0) {
        return MotionClass::Throw(sides(k.left_throws > 0, k.right_throws > 0));
    }
    if standing_tall && l && r && k.torso_side_rad >= STRETCH_MIN_TORSO_SIDE_RAD {
        return MotionClass::Stretch;
    }
    let (hl, hr) = (
        k.left_wrist_at_head_fraction >= SALUTE_MIN_FRACTION,
        k.right_wrist_at_head_fraction >= SALUTE_MIN_FRACTION,
    );
    if standing_tall && hl != hr {
        return MotionClass::Salute(sides(hl, hr));
    }
    if l || r {
        let held = |raised: bool, speed: f32, height: f32, elbow: f32| {
            !raised
                || (speed < RAISE_MAX_WRIST_SPEED_M_S
                    && height >= RAISE_MIN_HEIGHT_M
                    && elbow < RAISE_MAX_ELBOW_BEND_RAD)
        };
        let (ls, rs) = (
            k.left_raised_wrist_speed_m_s,
            k.right_raised_wrist_speed_m_s,
        );
        if standing_tall
            && held(l, ls, k.left_raised_height_m, k.left_raised_elbow_rad)
            && held(r, rs, k.right_raised_height_m, k.right_raised_elbow_rad)
        {
            return MotionClass::Raise(sides(l, r));
        }
        return MotionClass::Wave(sides(l, r));
    }
    let split = k.left_ahead_split_m.max(k.right_ahead_split_m);
    if split >= LUNGE_MIN_SPLIT_M
        && k.pelvis_drop_m >= LUNGE_MIN_DROP_M
        && k.travel_m < LUNGE_MAX_TRAVEL_M
    {
        return MotionClass::Lunge(larger(k.left_ahead_split_m, k.right_ahead_split_m));
    }
    let moving = k.travel_m >= LOCOMOTION_MIN_TRAVEL_M;
    if moving
        && k.crouched_fraction >= CROUCH_WALK_MIN_FRACTION
        && k.mean_speed_m_s < CROUCH_WALK_MAX_SPEED_M_S
    {
        return MotionClass::CrouchWalk;
    }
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
        return MotionClass::Kick(if k.left_ankle_rise_m >= k.right_ankle_rise_m {
            Side::Left
        } else {
            Side::Right
        });
    }
    let turning = k.turn_side().is_some();
    if !turning && k.left_ankle_lifts.min(k.right_ankle_lifts) >= MARCH_MIN_LIFTS {
        return MotionClass::March;
    }
    let hold = k.left_lift_hold_s.max(k.right_lift_hold_s);
    if standing_tall && hold >= ONE_LEG_MIN_HOLD_S {
        // The leg stood on is the one not lifted.
        return MotionClass::OneLeg(larger(k.right_lift_hold_s, k.left_lift_hold_s));
    }
    if k.pelvis_drop_m >= CROUCH_MIN_DROP_M {
        return MotionClass::Crouch;
    }
    if standing_tall && k.torso_bend_rad >= BOW_MIN_TORSO_BEND_RAD {
        return MotionClass::Bow;
    }
    if standing_tall && k.akimbo_fraction >= AKIMBO_MIN_FRACTION {
        return MotionClass::HandsOnHips;
    }
    let close = k.left_reach_m.max(k.right_reach_m) < CLAP_MAX_REACH_M;
    if standing_tall && close && k.claps >= CLAP_MIN_COUNT {
        return MotionClass::Clap;
    }
    let shake = k.left_shake_hold_s.max(k.right_shake_hold_s);
    if standing_tall && shake >= SHAKE_MIN_HOLD_S {
        return MotionClass::Handshake(larger(k.left_shake_hold_s, k.right_shake_hold_s));
    }
    let point = k.left_point_hold_s.max(k.right_point_hold_s);
    if standing_tall && point >= POINT_MIN_HOLD_S {
        return MotionClass::Point(larger(k.left_point_hold_s, k.right_point_hold_s));
    }
    let (l, r) = (k.left_reach_m, k.right_reach_m);
    if l.max(r) >= PUNCH_MIN_REACH_M {
        return MotionClass::Punch(if (l - r).abs() <= PUNCH_BOTH_MARGIN_M {
            Side::Both
        } else if l > r {
            Side::Left
        } else {
            Side::Right
        });
    }
    if let Some(side) = k.turn_side() {
        return MotionClass::Turn(side);
    }
    MotionClass::Other
}

/// [`kinematic_features`] then [`classify`].
pub fn classify_joints(joints: ArrayView3<f32>, skel: &Skeleton) -> anyhow::Result<MotionClass> {
    Ok(classify(&kinematic_features(joints, skel)?))
}

/// What a prompt asks of a motion, as `tests/data/heldout_sides.tsv` writes it: a family
/// ([`MotionClass::family`]) and a check, `side=S` (the class's side), `turn=S`
/// ([`KinematicFeatures::turn_side`]), `travel=D` ([`KinematicFeatures::travel_direction`]) or `-`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Expectation {
    /// The motion family the prompt asks for.
    pub family: String,
    /// `(kind, value)` of the check (`("side", "left")`), `None` for `-`.
    pub check: Option<(String, String)>,
}

impl Expectation {
    /// Parses `family` and `check` columns; unknown check keys are an error.
    pub fn parse(family: &str, check: &str) -> anyhow::Result<Self> {
        let check = match check.trim() {
            "" | "-" => None,
            c => {
                let (k, v) = c
                    .split_once('=')
                    .ok_or_else(|| anyhow::anyhow!("check {c:?}: expected key=value or -"))?;
                anyhow::ensure!(
                    matches!(k, "side" | "turn" | "travel"),
                    "check {c:?}: key must be side, turn or travel"
                );
                Some((k.to_string(), v.to_string()))
            }
        };
        Ok(Expectation {
            family: family.trim().to_string(),
            check,
        })
    }

    /// Whether a motion of class `class` with features `k` is what was asked for.
    pub fn is_met(&self, class: MotionClass, k: &KinematicFeatures) -> bool {
        class.family() == self.family
            && match self.check.as_ref().map(|(k, v)| (k.as_str(), v.as_str())) {
                None => true,
                Some(("side", s)) => class.side().is_some_and(|g| g.name() == s),
                Some(("turn", s)) => k.turn_side().is_some_and(|g| g.name() == s),
                Some((_, d)) => k.travel_direction().is_some_and(|g| g.name() == d),
            }
    }
}

/// Reads a prompt list, `prompt<TAB>family[<TAB>check]` per line (`#` comments and blank lines
/// skipped; a missing check is `-`): `tests/data/paraphrases.tsv`, `tests/data/heldout_sides.tsv`.
pub fn read_prompt_list(
    path: impl AsRef<std::path::Path>,
) -> anyhow::Result<Vec<(String, Expectation)>> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path)
        .map_err(|e| anyhow::anyhow!("reading {}: {e}", path.display()))?;
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| {
            let c: Vec<&str> = l.split('\t').collect();
            anyhow::ensure!(
                (2..=3).contains(&c.len()),
                "{}: expected prompt<TAB>family[<TAB>check]: {l:?}",
                path.display()
            );
            Ok((
                c[0].to_string(),
                Expectation::parse(c[1], c.get(2).unwrap_or(&"-"))?,
            ))
        })
        .collect()
}
