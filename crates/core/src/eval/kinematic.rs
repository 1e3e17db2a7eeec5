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

/// Which side of the body.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Side {
    /// The left side.
    Left,
    /// The right side.
    Right,
    /// Both sides (or neither side more).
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
    /// Punches forward with one hand or both, standing.
    Punch(Side),
    /// Turns in place to one side.
    Turn(Side),
    /// Jogs or runs.
    Run,
    /// Walks (any direction, turning or circling).
    Walk,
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
            MotionClass::Other => "other",
        }
    }

    /// The side of a one-sided class (wave, kick, punch, turn).
    pub fn side(&self) -> Option<Side> {
        match self {
            MotionClass::Wave(s)
            | MotionClass::Kick(s)
            | MotionClass::Punch(s)
            | MotionClass::Turn(s) => Some(*s),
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

impl Side {
    /// `left`, `right`, `both`.
    pub fn name(&self) -> &'static str {
        match self {
            Side::Left => "left",
            Side::Right => "right",
            Side::Both => "both",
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
    })
}

/// The class of a motion from its features; the first rule that fires wins (a wave while
/// walking is a wave; running, whose flight phases also lift the pelvis, is told from jumping
/// by its speed; a jump forward is a jump, not a walk; a punch or a turn only standing).
pub fn classify(k: &KinematicFeatures) -> MotionClass {
    let (l, r) = (
        k.left_hand_raised_fraction >= WAVE_MIN_RAISED_FRACTION,
        k.right_hand_raised_fraction >= WAVE_MIN_RAISED_FRACTION,
    );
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
        return MotionClass::Kick(if k.left_ankle_rise_m >= k.right_ankle_rise_m {
            Side::Left
        } else {
            Side::Right
        });
    }
    if k.pelvis_drop_m >= CROUCH_MIN_DROP_M {
        return MotionClass::Crouch;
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
