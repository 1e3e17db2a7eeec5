//! Motion families: parameter sampling, the motion itself (via [`super::locomotion`] and
//! [`super::actions`]) and caption predicates that say what was generated.
use super::actions::{self, Sway};
use super::caption::{number_word, times_word};
use super::locomotion::{locomote, Command, Gait, Locomotion, Obstacle, Start};
use super::rig::*;
use crate::motion::side::Side;
use rand::seq::IndexedRandom;
use rand::Rng;
use std::f64::consts::PI;

/// Frames per second of the corpus (t2m).
pub const FPS: f64 = crate::motion::skeleton::T2M_FPS as f64;
/// Longest motion in joint frames: HumanML3D clips are at most
/// [`crate::motion::padding::MAX_FRAMES`] = 196 feature frames, and features drop one frame.
pub const MAX_FRAMES: usize = crate::motion::padding::MAX_FRAMES + 1;
/// Shortest motion in frames (2 s).
pub const MIN_FRAMES: usize = 41;

/// A motion family.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Family {
    /// Walk forward, slow / normal / fast.
    Walk,
    /// Walk backward.
    WalkBackward,
    /// Side-step left or right.
    WalkSideways,
    /// Walk forward with a turn.
    WalkTurn,
    /// Walk in a circle.
    WalkCircle,
    /// Jog forward (short flight phases).
    Jog,
    /// Run forward (flight phases).
    Run,
    /// Jump up and down in place.
    JumpInPlace,
    /// Jump forward.
    JumpForward,
    /// Squats.
    Squat,
    /// Sit down (and stand up).
    SitStand,
    /// Crouch and pick something up.
    PickUp,
    /// Wave left / right / both hands.
    Wave,
    /// Kick with the left / right leg.
    Kick,
    /// Punch.
    Punch,
    /// Turn in place.
    TurnInPlace,
    /// Stand idle with sway.
    Idle,
    /// Walk and step over an obstacle.
    StepOver,
    /// Two families one after the other.
    Sequence,
    // The families robot users asked for (issue 35), in `synth::gesture_families`; only in the
    // extended corpus (`synth --families extended`).
    /// Bow from the hips.
    Bow,
    /// Clap the hands.
    Clap,
    /// Salute with the left / right hand.
    Salute,
    /// Point with the left / right hand.
    Point,
    /// Raise the left / right / both arms.
    RaiseArms,
    /// Stand with the hands on the hips.
    HandsOnHips,
    /// Hold out the left / right hand and shake hands.
    ShakeHands,
    /// Throw overhand with the left / right arm.
    Throw,
    /// March in place.
    MarchInPlace,
    /// Stand on the left / right leg.
    StandOnOneLeg,
    /// Lunge forward with the left / right leg.
    Lunge,
    /// Stretch both arms overhead and bend to the sides.
    Stretch,
    /// Walk forward crouched.
    CrouchWalk,
}

impl Family {
    /// The families of the default corpus (`synth` without `--families`: the shipped default's,
    /// generator 1.0), in CLI order. Drawing from another list changes every motion, so this
    /// one stays as it is until the default is retrained on [`Family::EXTENDED`].
    pub const ALL: [Family; 19] = [
        Family::Walk,
        Family::WalkBackward,
        Family::WalkSideways,
        Family::WalkTurn,
        Family::WalkCircle,
        Family::Jog,
        Family::Run,
        Family::JumpInPlace,
        Family::JumpForward,
        Family::Squat,
        Family::SitStand,
        Family::PickUp,
        Family::Wave,
        Family::Kick,
        Family::Punch,
        Family::TurnInPlace,
        Family::Idle,
        Family::StepOver,
        Family::Sequence,
    ];

    /// The families issue 35 adds (robot users' requests), in CLI order.
    pub const ADDED: [Family; 13] = [
        Family::Bow,
        Family::Clap,
        Family::Salute,
        Family::Point,
        Family::RaiseArms,
        Family::HandsOnHips,
        Family::ShakeHands,
        Family::Throw,
        Family::MarchInPlace,
        Family::StandOnOneLeg,
        Family::Lunge,
        Family::Stretch,
        Family::CrouchWalk,
    ];

    /// Every family: [`Family::ALL`] then [`Family::ADDED`] (`synth --families extended`, the
    /// corpus of the retrained default).
    pub const EXTENDED: [Family; 32] = {
        let mut out = [Family::Walk; 32];
        let mut i = 0;
        while i < 19 {
            out[i] = Family::ALL[i];
            i += 1;
        }
        while i < 32 {
            out[i] = Family::ADDED[i - 19];
            i += 1;
        }
        out
    };

    /// The CLI / manifest name.
    pub fn name(&self) -> &'static str {
        match self {
            Family::Walk => "walk",
            Family::WalkBackward => "walk_backward",
            Family::WalkSideways => "walk_sideways",
            Family::WalkTurn => "walk_turn",
            Family::WalkCircle => "walk_circle",
            Family::Jog => "jog",
            Family::Run => "run",
            Family::JumpInPlace => "jump_in_place",
            Family::JumpForward => "jump_forward",
            Family::Squat => "squat",
            Family::SitStand => "sit_stand",
            Family::PickUp => "pick_up",
            Family::Wave => "wave",
            Family::Kick => "kick",
            Family::Punch => "punch",
            Family::TurnInPlace => "turn_in_place",
            Family::Idle => "idle",
            Family::StepOver => "step_over",
            Family::Sequence => "sequence",
            Family::Bow => "bow",
            Family::Clap => "clap",
            Family::Salute => "salute",
            Family::Point => "point",
            Family::RaiseArms => "raise_arms",
            Family::HandsOnHips => "hands_on_hips",
            Family::ShakeHands => "shake_hands",
            Family::Throw => "throw",
            Family::MarchInPlace => "march_in_place",
            Family::StandOnOneLeg => "stand_on_one_leg",
            Family::Lunge => "lunge",
            Family::Stretch => "stretch",
            Family::CrouchWalk => "crouch_walk",
        }
    }

    /// The kinematic classes (`eval::kinematic::MotionClass::family`) a motion of this family
    /// is classified as, as `tests/eval_kinematic.rs` checks them on the corpus: a jog may be
    /// told as a walk or a run; a sequence of actions has none (it is each of its parts).
    pub fn kinematic_classes(&self) -> &'static [&'static str] {
        match self {
            Family::Walk
            | Family::WalkBackward
            | Family::WalkSideways
            | Family::WalkTurn
            | Family::WalkCircle
            | Family::StepOver => &["walk"],
            Family::Jog => &["walk", "run"],
            Family::Run => &["run"],
            Family::JumpInPlace | Family::JumpForward => &["jump"],
            Family::Squat | Family::SitStand | Family::PickUp => &["crouch"],
            Family::Wave => &["wave"],
            Family::Kick => &["kick"],
            Family::Punch => &["punch"],
            Family::TurnInPlace => &["turn"],
            Family::Idle => &["other"],
            Family::Sequence => &[],
            Family::Bow => &["bow"],
            Family::Clap => &["clap"],
            Family::Salute => &["salute"],
            Family::Point => &["point"],
            Family::RaiseArms => &["raise"],
            Family::HandsOnHips => &["hands_on_hips"],
            Family::ShakeHands => &["handshake"],
            Family::Throw => &["throw"],
            Family::MarchInPlace => &["march"],
            Family::StandOnOneLeg => &["one_leg"],
            Family::Lunge => &["lunge"],
            Family::Stretch => &["stretch"],
            Family::CrouchWalk => &["crouch_walk"],
        }
    }

    /// Parse a CLI name.
    pub fn from_name(s: &str) -> Option<Family> {
        Family::EXTENDED.into_iter().find(|f| f.name() == s)
    }
}

/// A generated segment: poses, caption predicates (verb phrases without a subject; `{pos}`
/// stands for the possessive matching the subject) and the state after it.
#[derive(Debug, Clone)]
pub struct Segment {
    /// One pose per frame.
    pub poses: Vec<Pose>,
    /// Paraphrases of what it does.
    pub preds: Vec<String>,
    /// Where it ends.
    pub end: Start,
    /// For sequences: each part's frame span `[from, to)` and a predicate for it.
    pub parts: Vec<(usize, usize, String)>,
}

pub(super) fn frames(s: f64) -> usize {
    (s * FPS).round() as usize + 1
}

fn speed_words(v: f64) -> &'static [&'static str] {
    if v < 0.95 {
        &[
            "slowly",
            "at a slow pace",
            "leisurely",
            "slowly and carefully",
        ]
    } else if v < 1.45 {
        &["", "at a normal pace", "steadily", "at a steady pace"]
    } else {
        &["quickly", "briskly", "at a fast pace", "fast"]
    }
}

pub(super) fn join(words: &[&str]) -> String {
    words
        .iter()
        .filter(|w| !w.is_empty())
        .cloned()
        .collect::<Vec<_>>()
        .join(" ")
}

pub(super) fn choose<'a>(rng: &mut impl Rng, xs: &[&'a str]) -> &'a str {
    xs.choose(rng).copied().unwrap_or("")
}

/// A fair left/right draw. `mirror` swaps the outcome: a mirrored twin takes exactly the same
/// random draws as its original and so differs only in the side (`synth --mirror`).
pub(super) fn draw_left(rng: &mut impl Rng, mirror: bool) -> bool {
    rng.random_bool(0.5) != mirror
}

/// [`draw_left`] as a side index.
pub(super) fn draw_side(rng: &mut impl Rng, mirror: bool) -> usize {
    if draw_left(rng, mirror) {
        LEFT
    } else {
        RIGHT
    }
}

/// A draw of one hand or both; `mirror` swaps left and right as in [`draw_left`].
pub(super) fn draw_hands(rng: &mut impl Rng, mirror: bool) -> Side {
    match [Side::Left, Side::Right, Side::Both][rng.random_range(0..3)] {
        Side::Left if mirror => Side::Right,
        Side::Right if mirror => Side::Left,
        h => h,
    }
}

pub(super) fn lr(side: usize) -> &'static str {
    if side == LEFT {
        "left"
    } else {
        "right"
    }
}

fn degrees_phrase(deg: f64) -> Option<&'static str> {
    let d = deg.abs();
    if (80.0..100.0).contains(&d) {
        Some("ninety degrees")
    } else if (40.0..50.0).contains(&d) {
        Some("forty-five degrees")
    } else {
        None
    }
}

/// Speed ramp: 0 before `t0`, `v` after `t0 + ramp`, eased.
fn ramp(t: f64, t0: f64, ramp_s: f64) -> f64 {
    smoothstep((t - t0) / ramp_s)
}

/// What every family function gets: the request and the draws `build` makes for all families.
pub(super) struct Ctx<'a> {
    pub(super) start: &'a Start,
    /// Frame cap, already clamped to [`MIN_FRAMES`, `MAX_FRAMES`].
    pub(super) budget: usize,
    /// Longest duration in seconds.
    pub(super) max_s: f64,
    /// Seconds before the motion starts.
    pub(super) lead: f64,
    /// The foot (or side) that leads.
    pub(super) lead_side: usize,
    /// Come to rest with both feet planted at the end.
    pub(super) stop: bool,
    /// Swap every left/right choice.
    pub(super) mirror: bool,
}

/// Build a motion segment of `family` from `start`. `budget` caps its frames; `stop` asks
/// locomotion to come to rest with both feet planted (needed before a second segment).
/// `mirror` swaps every left/right choice (limb, turn, side step, circle direction) and nothing
/// else.
pub fn build(
    family: Family,
    start: &Start,
    budget: usize,
    rng: &mut impl Rng,
    stop: bool,
    mirror: bool,
) -> Segment {
    let budget = budget.clamp(MIN_FRAMES, MAX_FRAMES);
    let max_s = (budget - 1) as f64 / FPS;
    let lead = rng.random_range(0.0..0.5f64);
    let lead_side = draw_side(rng, mirror);
    let c = Ctx {
        start,
        budget,
        max_s,
        lead,
        lead_side,
        stop,
        mirror,
    };
    match family {
        Family::Walk => walk(&c, rng),
        Family::WalkBackward => walk_backward(&c, rng),
        Family::WalkSideways => walk_sideways(&c, rng),
        Family::WalkTurn => walk_turn(&c, rng),
        Family::WalkCircle => walk_circle(&c, rng),
        Family::Jog => jog(&c, rng),
        Family::Run => run(&c, rng),
        Family::JumpInPlace => jump_in_place(&c, rng),
        Family::JumpForward => jump_forward(&c, rng),
        Family::Squat => squat(&c, rng),
        Family::SitStand => sit_stand(&c, rng),
        Family::PickUp => pick_up(&c, rng),
        Family::Wave => wave(&c, rng),
        Family::Kick => kick(&c, rng),
        Family::Punch => punch(&c, rng),
        Family::TurnInPlace => turn_in_place(&c, rng),
        Family::Idle => idle(&c, rng),
        Family::StepOver => step_over(&c, rng),
        Family::Sequence => sequence(&c, rng),
        added => super::gesture_families::build(added, &c, rng),
    }
}

/// Straight-line locomotion at speed `v` along (`dir_fwd`, `dir_left`): draws the duration,
/// then (after moving) the speed adverb.
pub(super) fn straight(
    c: &Ctx,
    rng: &mut impl Rng,
    v: f64,
    gait: &Gait,
    dir_fwd: f64,
    dir_left: f64,
) -> (Locomotion, &'static str) {
    let runlike = gait.duty < 0.5;
    let ramp_s = if runlike { 1.2 } else { 0.7 };
    let dur = if c.stop {
        rng.random_range(2.5..4.5f64).min(c.max_s)
    } else {
        rng.random_range(2.5..c.max_s.max(2.6))
    };
    let t0 = c.lead;
    let t_dec = if c.stop {
        dur - ramp_s - 1.6 * gait.cycle_s
    } else {
        f64::INFINITY
    };
    let cmd = Command::from_fn(frames(dur), FPS, |t| {
        let r = ramp(t, t0 - 0.25, ramp_s) * (1.0 - ramp(t, t_dec, ramp_s));
        (dir_fwd * v * r, dir_left * v * r, 0.0)
    });
    let t_stop = if c.stop {
        t_dec + ramp_s + 0.9 * gait.cycle_s
    } else {
        f64::INFINITY
    };
    let loco = locomote(c.start, frames(dur), FPS, &cmd, gait, t0, t_stop, None);
    let adv = choose(rng, speed_words(v));
    (loco, adv)
}

/// Walk forward at a slow, normal or fast pace.
fn walk(c: &Ctx, rng: &mut impl Rng) -> Segment {
    let v = [0.75, 1.2, 1.65][rng.random_range(0..3)] * rng.random_range(0.88..1.12);
    let gait = Gait::walk(1.25 - 0.2 * v, c.lead_side);
    let (loco, adv) = straight(c, rng, v, &gait, 1.0, 0.0);
    let n = loco.steps;
    let stopping = if c.stop { " and stops" } else { "" };
    let preds = vec![
        join(&["walks forward", adv]) + stopping,
        join(&["walks straight ahead", adv]),
        join(&["is walking forward", adv]),
        format!("takes {} steps forward", number_word(n.min(10))),
        join(&["walks", adv, "in a straight line"]),
        join(&["moves forward", adv]),
    ];
    seg(loco.poses, preds, loco.end)
}

/// Walk backward.
fn walk_backward(c: &Ctx, rng: &mut impl Rng) -> Segment {
    let v = rng.random_range(0.45..0.85);
    let mut gait = Gait::walk(rng.random_range(1.05..1.2), c.lead_side);
    gait.lean = -0.03;
    gait.arm_swing = 0.35;
    gait.clearance_m = 0.09;
    let (loco, adv) = straight(c, rng, v, &gait, -1.0, 0.0);
    let n = loco.steps;
    let preds = vec![
        join(&["walks backward", adv]),
        "walks backwards".into(),
        format!("takes {} steps backward", number_word(n.min(10))),
        join(&["is walking backwards", adv]),
        "steps back carefully".into(),
        "moves backward while facing forward".into(),
    ];
    seg(loco.poses, preds, loco.end)
}

/// Side-step to the left or right.
fn walk_sideways(c: &Ctx, rng: &mut impl Rng) -> Segment {
    let v = rng.random_range(0.25..0.38);
    let to_left = draw_left(rng, c.mirror);
    let mut gait = Gait::walk(
        rng.random_range(0.95..1.1),
        if to_left { LEFT } else { RIGHT },
    );
    gait.width_m = 0.15;
    gait.arm_swing = 0.15;
    gait.lean = 0.0;
    gait.pelvis_rot = 0.02;
    gait.sway_m = 0.01;
    let dir_left = if to_left { 1.0 } else { -1.0 };
    let (loco, _) = straight(c, rng, v, &gait, 0.0, dir_left);
    let d = if dir_left > 0.0 { "left" } else { "right" };
    let preds = vec![
        format!("walks sideways to the {d}"),
        format!("side steps to the {d}"),
        format!("shuffles sideways to {{pos}} {d}"),
        format!("steps sideways toward the {d}"),
        format!("moves to the {d} with side steps"),
    ];
    seg(loco.poses, preds, loco.end)
}

/// Jog forward (short flight phases).
fn jog(c: &Ctx, rng: &mut impl Rng) -> Segment {
    let v = rng.random_range(1.9..2.6);
    let gait = Gait::run(rng.random_range(0.74..0.8), 0.43, c.lead_side);
    let (loco, _) = straight(c, rng, v, &gait, 1.0, 0.0);
    let preds = vec![
        join(&["jogs forward", if v > 2.3 { "quickly" } else { "" }]),
        "is jogging forward".into(),
        "jogs straight ahead".into(),
        "runs slowly forward".into(),
        "does a light jog forward".into(),
    ];
    seg(loco.poses, preds, loco.end)
}

/// Run forward (flight phases).
fn run(c: &Ctx, rng: &mut impl Rng) -> Segment {
    let v = rng.random_range(2.8..3.8);
    let gait = Gait::run(rng.random_range(0.66..0.72), 0.35, c.lead_side);
    let (loco, _) = straight(c, rng, v, &gait, 1.0, 0.0);
    let preds = vec![
        join(&[
            "runs forward",
            if v > 3.4 { "very fast" } else { "quickly" },
        ]),
        "is running forward".into(),
        "runs straight ahead".into(),
        if v > 3.4 {
            "sprints forward".into()
        } else {
            "runs ahead fast".into()
        },
        "runs in a straight line".into(),
    ];
    seg(loco.poses, preds, loco.end)
}

/// Forward walking at speed `v` for `dur` seconds with yaw rate `omega_fn` (faded out while
/// stopping), optionally over `obstacle`; then draws the speed adverb.
fn steered(
    c: &Ctx,
    rng: &mut impl Rng,
    v: f64,
    gait: &Gait,
    dur: f64,
    omega_fn: impl Fn(f64) -> f64,
    obstacle: Option<&Obstacle>,
) -> (Locomotion, &'static str) {
    let t0 = c.lead;
    let t_dec = if c.stop {
        dur - 0.7 - 1.6 * gait.cycle_s
    } else {
        f64::INFINITY
    };
    let cmd = Command::from_fn(frames(dur), FPS, |t| {
        let r = ramp(t, t0 - 0.25, 0.7) * (1.0 - ramp(t, t_dec, 0.7));
        (
            v * r,
            0.0,
            omega_fn(t)
                * if t > t_dec {
                    1.0 - ramp(t, t_dec, 0.7)
                } else {
                    1.0
                },
        )
    });
    let t_stop = if c.stop {
        t_dec + 0.7 + 0.9 * gait.cycle_s
    } else {
        f64::INFINITY
    };
    let loco = locomote(c.start, frames(dur), FPS, &cmd, gait, t0, t_stop, obstacle);
    let adv = choose(rng, speed_words(v));
    (loco, adv)
}

/// Walk forward with a turn to the left or right.
fn walk_turn(c: &Ctx, rng: &mut impl Rng) -> Segment {
    let v = rng.random_range(0.8..1.45);
    let gait = Gait::walk(1.25 - 0.2 * v, c.lead_side);
    let t0 = c.lead;
    let to_left = draw_left(rng, c.mirror);
    let sg = if to_left { 1.0 } else { -1.0 };
    let d = if to_left { "left" } else { "right" };
    let deg = [45.0, 90.0, 90.0, 135.0, 180.0][rng.random_range(0..5)];
    let t_turn = t0 + rng.random_range(1.2..2.2);
    let len = rng.random_range(1.2..2.0) * deg / 90.0f64.max(deg * 0.5);
    let ang = sg * deg.to_radians();
    let dur = (t_turn + len + rng.random_range(1.2..2.5))
        .min(c.max_s)
        .max(2.5);
    let omega = move |t: f64| {
        let u = ((t - t_turn) / len).clamp(0.0, 1.0);
        ang / len * 6.0 * u * (1.0 - u)
    };
    let (loco, adv) = steered(c, rng, v, &gait, dur, omega, None);
    let deg = loco.turned.to_degrees();
    let mut preds = vec![
        format!("walks forward and turns {d}"),
        join(&["walks", adv, "and then turns to the", d]),
        format!("walks ahead, turning to {{pos}} {d}"),
        format!("walks forward then changes direction to the {d}"),
    ];
    if deg.abs() > 150.0 {
        preds.push(format!(
            "walks forward, turns around to the {d} and walks back"
        ));
    } else if let Some(dp) = degrees_phrase(deg) {
        preds.push(
            format!("walks and makes a {dp} turn to the {d}")
                .replace("degrees turn", "degree turn"),
        );
    } else {
        preds.push(format!("walks and curves to the {d}"));
    }
    seg(loco.poses, preds, loco.end)
}

/// Walk in a clockwise or counterclockwise circle.
fn walk_circle(c: &Ctx, rng: &mut impl Rng) -> Segment {
    let v = rng.random_range(0.8..1.45);
    let gait = Gait::walk(1.25 - 0.2 * v, c.lead_side);
    let t0 = c.lead;
    let to_left = draw_left(rng, c.mirror);
    let sg = if to_left { 1.0 } else { -1.0 };
    let d = if to_left { "left" } else { "right" };
    let radius = rng.random_range(0.9..1.6);
    let w = v / radius;
    let dur = (t0 + 0.7 + rng.random_range(0.8..1.05) * 2.0 * PI / w)
        .min(c.max_s)
        .max(3.0);
    let omega = move |t| sg * w * ramp(t, t0 - 0.25, 0.7);
    let (loco, adv) = steered(c, rng, v, &gait, dur, omega, None);
    let rot = if to_left {
        "counterclockwise"
    } else {
        "clockwise"
    };
    let preds = vec![
        "walks in a circle".into(),
        format!("walks in a {rot} circle"),
        format!("walks around in a circle to the {d}"),
        join(&["walks", adv, "in a circle, turning", d]),
        format!("circles {rot}"),
    ];
    seg(loco.poses, preds, loco.end)
}

/// Walk forward and step over a low obstacle.
fn step_over(c: &Ctx, rng: &mut impl Rng) -> Segment {
    let v = rng.random_range(0.8..1.1);
    let mut gait = Gait::walk(1.25 - 0.2 * v, c.lead_side);
    let t0 = c.lead;
    // Drawn (and unused) like the other walking families' turn side.
    let _to_left = draw_left(rng, c.mirror);
    let h = rng.random_range(0.15..0.32);
    let dist = rng.random_range(1.3..2.2);
    let ob = Obstacle {
        at: c.start.root + (dist + 0.15) * fwd(c.start.yaw),
        normal: fwd(c.start.yaw),
        height_m: h,
    };
    gait.cycle_s += 0.1;
    let dur = (t0 + 1.0 + (dist + 1.6) / v).min(c.max_s).max(3.0);
    let (loco, _) = steered(c, rng, v, &gait, dur, |_| 0.0, Some(&ob));
    let preds = vec![
        "steps over an obstacle".into(),
        "walks forward and steps over something".into(),
        "lifts {pos} legs high to step over a box".into(),
        "walks and steps over an object on the ground".into(),
        "walks forward, stepping over a low bar".into(),
    ];
    seg(loco.poses, preds, loco.end)
}

/// Turn in place to the left or right.
fn turn_in_place(c: &Ctx, rng: &mut impl Rng) -> Segment {
    let deg = [60.0, 90.0, 90.0, 135.0, 180.0, 180.0][rng.random_range(0..6)]
        * rng.random_range(0.95..1.05);
    let to_left = draw_left(rng, c.mirror);
    let sg = if to_left { 1.0 } else { -1.0 };
    let len = rng.random_range(1.4..2.0) * (deg / 90.0f64).max(0.9);
    let t0 = c.lead + 0.3;
    let ang = sg * f64::to_radians(deg);
    let mut gait = Gait::walk(
        rng.random_range(0.75..0.9),
        if to_left { LEFT } else { RIGHT },
    );
    gait.arc_swing = true;
    gait.width_m = 0.12;
    gait.clearance_m = 0.08;
    gait.arm_swing = 0.1;
    gait.sway_m = 0.015;
    gait.pelvis_rot = 0.0;
    let dur = (t0 + len + 1.5 * gait.cycle_s + rng.random_range(0.3..1.5))
        .min(c.max_s)
        .max(2.0);
    let cmd = Command::from_fn(frames(dur), FPS, |t| {
        let u = ((t - t0) / len).clamp(0.0, 1.0);
        (0.0, 0.0, ang / len * 6.0 * u * (1.0 - u))
    });
    let loco = locomote(
        c.start,
        frames(dur),
        FPS,
        &cmd,
        &gait,
        t0 - 0.1,
        t0 + len + 0.8 * gait.cycle_s,
        None,
    );
    let d = if to_left { "left" } else { "right" };
    let mut preds = vec![
        format!("turns to the {d}"),
        format!("turns {d} in place"),
        format!("rotates in place to {{pos}} {d}"),
        format!("stands and turns {d}"),
    ];
    if deg > 150.0 {
        preds.push(format!("turns around to the {d}"));
        preds.push("turns around to face the opposite direction".into());
    } else if let Some(dp) = degrees_phrase(deg) {
        preds.push(format!("turns {dp} to the {d}"));
    }
    seg(loco.poses, preds, loco.end)
}

/// Stand idle with sway (and perhaps look around).
fn idle(c: &Ctx, rng: &mut impl Rng) -> Segment {
    let dur = rng.random_range(2.0..c.max_s.max(2.1));
    let scale = rng.random_range(0.6..1.5);
    let sway = Sway::sample(rng, scale);
    let look = rng.random_range(0.0..0.4);
    let poses = actions::idle(c.start, frames(dur), FPS, &sway, look);
    let mut preds = vec![
        "stands still".to_string(),
        "stands in place and sways slightly".into(),
        "is standing idle, shifting {pos} weight".into(),
        "waits while standing".into(),
        "stands in one spot".into(),
    ];
    if look > 0.2 {
        preds.push("stands and looks around".into());
    }
    seg(poses, preds, *c.start)
}

/// One to four jumps, forward if `fwd_jump`: the poses, the end state, the count and the height.
fn jumps(c: &Ctx, rng: &mut impl Rng, fwd_jump: bool) -> (Vec<Pose>, Start, usize, f64) {
    let (lead, max_s) = (c.lead, c.max_s);
    let per = 0.45 + 0.26 + 0.3 + 0.45;
    let height: f64 = rng.random_range(0.12..0.32);
    let tau = 2.0 * (2.0 * 9.81 * height).sqrt() / 9.81;
    let max_count = (((max_s - lead - 0.4) / (per + tau)).floor() as usize).clamp(1, 4);
    let count = rng.random_range(1..=max_count.min(if fwd_jump { 3 } else { 4 }));
    let spec = actions::JumpSpec {
        count,
        height_m: height,
        distance_m: if fwd_jump {
            rng.random_range(0.35..0.9)
        } else {
            0.0
        },
        crouch_m: rng.random_range(0.12..0.24),
        lead_s: lead,
    };
    let dur = (lead + count as f64 * (per + tau) + rng.random_range(0.2..0.8))
        .min(max_s)
        .max(2.0);
    let (poses, end) = actions::jump(c.start, frames(dur), FPS, &spec);
    (poses, end, count, height)
}

/// Jump up and down in place.
fn jump_in_place(c: &Ctx, rng: &mut impl Rng) -> Segment {
    let (poses, end, count, height) = jumps(c, rng, false);
    let tw = times_word(count);
    let preds = vec![
        format!("jumps up and down {tw}"),
        format!("jumps in place {tw}"),
        if height > 0.24 {
            "jumps high into the air".into()
        } else {
            "does a small jump in place".into()
        },
        format!("jumps straight up {tw}"),
        "bends {pos} knees and jumps up".into(),
    ];
    seg(poses, preds, end)
}

/// Jump forward with both feet.
fn jump_forward(c: &Ctx, rng: &mut impl Rng) -> Segment {
    let (poses, end, count, _) = jumps(c, rng, true);
    let tw = times_word(count);
    let preds = vec![
        if count == 1 {
            "jumps forward".into()
        } else {
            format!("jumps forward {tw}")
        },
        format!("leaps forward {tw}"),
        "jumps ahead with both feet".into(),
        if count == 1 {
            "does a broad jump forward".into()
        } else {
            format!("does {} jumps forward", number_word(count))
        },
        "hops forward with feet together".into(),
    ];
    seg(poses, preds, end)
}

/// Deep or shallow squats with one of three arm poses.
fn squat(c: &Ctx, rng: &mut impl Rng) -> Segment {
    let (lead, max_s) = (c.lead, c.max_s);
    let down = rng.random_range(0.7..1.3);
    let hold = rng.random_range(0.0..0.5);
    let per = 2.0 * down + hold + 0.15;
    let max_reps = (((max_s - lead - 1.0) / per).floor() as usize).clamp(1, 5);
    let reps = rng.random_range(1..=max_reps);
    let deep = rng.random_bool(0.5);
    let spec = actions::SquatSpec {
        reps,
        depth_m: if deep {
            rng.random_range(0.33..0.42)
        } else {
            rng.random_range(0.18..0.28)
        },
        down_s: down,
        hold_s: hold,
        arms: rng.random_range(0..3),
        lead_s: lead,
    };
    let dur = (lead + 0.9 + reps as f64 * per + rng.random_range(0.1..0.6))
        .min(max_s)
        .max(2.0);
    let sway = Sway::sample(rng, 0.5);
    let poses = actions::squat(c.start, frames(dur), FPS, &spec, &sway);
    let arms = match spec.arms {
        0 => "with {pos} arms stretched forward",
        1 => "with {pos} hands on {pos} hips",
        _ => "with {pos} hands behind {pos} head",
    };
    let preds = vec![
        if reps == 1 {
            "squats down and stands back up".into()
        } else {
            format!("squats down {}", times_word(reps))
        },
        if reps == 1 {
            "does a squat".into()
        } else {
            format!("does {} squats", number_word(reps))
        },
        format!(
            "performs {} squats {arms}",
            if deep { "deep" } else { "shallow" }
        ),
        "bends {pos} knees to squat and then stands up".into(),
        format!("squats {} {arms}", times_word(reps)),
    ];
    seg(poses, preds, *c.start)
}

/// Sit down on a chair (and stand up again, always when `stop`).
fn sit_stand(c: &Ctx, rng: &mut impl Rng) -> Segment {
    let lead = c.lead;
    let stand_up = c.stop || rng.random_bool(0.6);
    let mv = rng.random_range(1.0..1.6);
    let seated = rng.random_range(0.5..2.0);
    let spec = actions::SitSpec {
        seat_pelvis_m: rng.random_range(0.52..0.6),
        back_m: rng.random_range(0.33..0.42),
        move_s: mv,
        seated_s: seated,
        stand_up,
        lead_s: lead,
    };
    let need = lead + mv + if stand_up { seated + mv } else { 0.0 } + rng.random_range(0.3..1.0);
    let dur = need.min(c.max_s).max(2.0);
    let sway = Sway::sample(rng, 0.5);
    let poses = actions::sit(c.start, frames(dur), FPS, &spec, &sway);
    let preds = if stand_up {
        vec![
            "sits down and then stands back up".into(),
            "sits on a chair and gets up again".into(),
            "lowers {pos} body into a seat, then stands up".into(),
            "sits down for a moment and stands up".into(),
        ]
    } else {
        vec![
            "sits down".into(),
            "sits down on a chair".into(),
            "lowers {pos} body and sits down".into(),
            "takes a seat".into(),
        ]
    };
    seg(poses, preds, *c.start)
}

/// Crouch and pick something up with one or both hands (and perhaps put it back).
fn pick_up(c: &Ctx, rng: &mut impl Rng) -> Segment {
    let lead = c.lead;
    let hands = draw_hands(rng, c.mirror);
    let mv = rng.random_range(0.9..1.4);
    let put_back = !c.stop && rng.random_bool(0.3);
    let spec = actions::PickSpec {
        hands,
        dist_m: rng.random_range(0.2..0.4),
        height_m: rng.random_range(0.12..0.25),
        depth_m: rng.random_range(0.32..0.42),
        move_s: mv,
        lead_s: lead,
        put_back,
    };
    let need = lead
        + 2.0 * mv
        + 0.35
        + if put_back { 0.95 + 2.0 * mv } else { 0.0 }
        + rng.random_range(0.3..1.0);
    let dur = need.min(c.max_s).max(2.0);
    let sway = Sway::sample(rng, 0.4);
    let poses = actions::pick_up(c.start, frames(dur), FPS, &spec, &sway);
    let with = if hands == Side::Both {
        "with both hands".to_string()
    } else {
        format!("with {{pos}} {} hand", hands.name())
    };
    let back = if put_back {
        " and puts it back down"
    } else {
        ""
    };
    let preds = vec![
        format!("bends down and picks something up {with}{back}"),
        format!("crouches to pick up an object from the floor {with}"),
        format!("reaches down to the ground {with} and lifts something{back}"),
        format!("picks up an item from the floor {with}"),
        format!("squats down and grabs something {with}"),
    ];
    seg(poses, preds, *c.start)
}

/// Wave with the left, right or both hands, high or at shoulder height.
fn wave(c: &Ctx, rng: &mut impl Rng) -> Segment {
    let (lead, max_s) = (c.lead, c.max_s);
    let hands = draw_hands(rng, c.mirror);
    let high = rng.random_bool(0.5);
    let wave_s = rng.random_range(1.2..(max_s - lead - 0.8).clamp(1.3, 4.0));
    let spec = actions::WaveSpec {
        hands,
        high,
        freq_hz: rng.random_range(1.2..2.2),
        dur_s: wave_s,
        lead_s: lead + 0.2,
    };
    let dur = (lead + wave_s + rng.random_range(1.0..2.0))
        .min(max_s)
        .max(2.0);
    let sway = Sway::sample(rng, 0.6);
    let poses = actions::wave(c.start, frames(dur), FPS, &spec, &sway);
    let preds = if hands == Side::Both {
        vec![
            "waves with both hands".into(),
            if high {
                "waves both hands above {pos} head".into()
            } else {
                "raises both hands and waves".into()
            },
            "waves both arms in greeting".into(),
            "lifts both arms and waves hello".into(),
        ]
    } else {
        let h = hands.name();
        vec![
            format!("waves with the {h} hand"),
            format!("raises {{pos}} {h} hand and waves"),
            format!("waves hello with {{pos}} {h} arm"),
            if high {
                format!("waves {{pos}} {h} hand above {{pos}} head")
            } else {
                format!("lifts the {h} hand to shoulder height and waves")
            },
            format!("waves {{pos}} {h} hand"),
        ]
    };
    seg(poses, preds, *c.start)
}

/// One to three front kicks with the left or right leg, high or low.
fn kick(c: &Ctx, rng: &mut impl Rng) -> Segment {
    let (lead, max_s) = (c.lead, c.max_s);
    let side = draw_side(rng, c.mirror);
    let snap = rng.random_range(0.15..0.25);
    let per = 0.7 + snap;
    let max_count = (((max_s - lead - 1.6) / per).floor() as usize).clamp(1, 3);
    let count = rng.random_range(1..=max_count);
    let high = rng.random_bool(0.4);
    let spec = actions::KickSpec {
        side,
        count,
        depression: if high {
            rng.random_range(0.2..0.45)
        } else {
            rng.random_range(0.6..0.9)
        },
        snap_s: snap,
        lead_s: lead,
    };
    let dur = (lead + 1.6 + count as f64 * per + rng.random_range(0.2..0.8))
        .min(max_s)
        .max(2.0);
    let sway = Sway::sample(rng, 0.4);
    let poses = actions::kick(c.start, frames(dur), FPS, &spec, &sway);
    let s = lr(side);
    let tw = if count == 1 {
        String::new()
    } else {
        format!(" {}", times_word(count))
    };
    let preds = vec![
        format!("kicks with the {s} leg{tw}"),
        format!("kicks forward with {{pos}} {s} foot{tw}"),
        format!(
            "does a {}front kick with the {s} leg",
            if high { "high " } else { "" }
        ),
        format!("lifts {{pos}} {s} leg and kicks{tw}"),
        format!(
            "kicks {}with {{pos}} {s} leg",
            if high { "high " } else { "" }
        ),
    ];
    seg(poses, preds, *c.start)
}

/// One to six punches: one hand, alternating or a random pattern.
fn punch(c: &Ctx, rng: &mut impl Rng) -> Segment {
    let (lead, max_s, mirror) = (c.lead, c.max_s, c.mirror);
    let snap = rng.random_range(0.12..0.2);
    let gap = rng.random_range(0.05..0.4);
    let per = snap + 0.25 + gap;
    let max_count = (((max_s - lead - 1.0) / per).floor() as usize).clamp(1, 6);
    let count = rng.random_range(1..=max_count);
    let kind = rng.random_range(0..3); // 0 one hand, 1 alternating, 2 random
    let first = draw_side(rng, mirror);
    let pattern: Vec<usize> = (0..count)
        .map(|i| match kind {
            0 => first,
            1 => (first + i) % 2,
            _ => {
                if i == 0 {
                    first
                } else {
                    rng.random_range(0..2) ^ mirror as usize
                }
            }
        })
        .collect();
    let spec = actions::PunchSpec {
        pattern: pattern.clone(),
        snap_s: snap,
        gap_s: gap,
        lead_s: lead,
    };
    let dur = (lead + 1.0 + count as f64 * per + rng.random_range(0.2..0.8))
        .min(max_s)
        .max(2.0);
    let sway = Sway::sample(rng, 0.4);
    let poses = actions::punch(c.start, frames(dur), FPS, &spec, &sway);
    let nl = pattern.iter().filter(|&&s| s == LEFT).count();
    let preds = if nl == 0 || nl == count {
        let s = lr(first);
        let tw = if count == 1 {
            String::new()
        } else {
            format!(" {}", times_word(count))
        };
        vec![
            format!("punches with the {s} hand{tw}"),
            format!(
                "throws {} {s} {}",
                if count == 1 {
                    "a".to_string()
                } else {
                    number_word(count).to_string()
                },
                if count == 1 { "punch" } else { "punches" }
            ),
            format!("punches forward with {{pos}} {s} fist{tw}"),
            format!("jabs with {{pos}} {s} arm{tw}"),
        ]
    } else {
        let f = lr(first);
        vec![
            format!("throws punches with both hands, starting with the {f}"),
            format!("punches {} times alternating hands", number_word(count)),
            format!(
                "boxes, throwing {} punches starting with {{pos}} {f} hand",
                number_word(count)
            ),
            "punches forward with both fists".into(),
        ]
    };
    seg(poses, preds, *c.start)
}

/// Two different families one after the other, cross-faded.
fn sequence(c: &Ctx, rng: &mut impl Rng) -> Segment {
    const FIRST: &[Family] = &[
        Family::Walk,
        Family::WalkBackward,
        Family::WalkSideways,
        Family::Jog,
        Family::JumpInPlace,
        Family::JumpForward,
        Family::Squat,
        Family::Wave,
        Family::Kick,
        Family::Punch,
        Family::TurnInPlace,
        Family::Idle,
        Family::PickUp,
        Family::WalkTurn,
    ];
    const SECOND: &[Family] = &[
        Family::Walk,
        Family::WalkBackward,
        Family::WalkSideways,
        Family::Jog,
        Family::Run,
        Family::JumpInPlace,
        Family::JumpForward,
        Family::Squat,
        Family::SitStand,
        Family::PickUp,
        Family::Wave,
        Family::Kick,
        Family::Punch,
        Family::TurnInPlace,
        Family::Idle,
        Family::WalkTurn,
        Family::WalkCircle,
    ];
    let a_fam = *FIRST.choose(rng).unwrap();
    let mut b_fam = *SECOND.choose(rng).unwrap();
    while b_fam == a_fam {
        b_fam = *SECOND.choose(rng).unwrap();
    }
    let a_budget = (c.budget / 2).max(MIN_FRAMES + 10);
    let a = build(a_fam, c.start, a_budget, rng, true, c.mirror);
    let rest = c.budget.saturating_sub(a.poses.len()).max(MIN_FRAMES);
    let b = build(b_fam, &a.end, rest, rng, c.stop, c.mirror);
    let na = a.poses.len();
    let mut poses = a.poses.clone();
    // Cross-fade the first frames of B from A's last pose (both stand on the same feet).
    let k = 6.min(b.poses.len());
    let last = *a.poses.last().unwrap();
    for (i, p) in b.poses.iter().enumerate() {
        if i < k {
            let mut q = last.lerp(p, smoothstep((i + 1) as f64 / (k + 1) as f64));
            q.feet = p.feet;
            q.pelvis.y = q.pelvis.y.min(q.max_pelvis_y(0.985));
            poses.push(q);
        } else {
            poses.push(*p);
        }
    }
    poses.truncate(MAX_FRAMES);
    let mut preds = Vec::new();
    for (i, (pa, pb)) in a
        .preds
        .iter()
        .zip(b.preds.iter().cycle().skip(1))
        .enumerate()
    {
        let s = match i % 4 {
            0 => format!("{pa} and then {pb}"),
            1 => format!("{pa}, then {pb}"),
            2 => format!("first {pa} and then {pb}"),
            _ => format!("{pa} and afterwards {pb}"),
        };
        preds.push(s);
    }
    let total = poses.len();
    let mut s = seg(poses, preds, b.end);
    s.parts = vec![
        (0, na.min(total), a.preds[0].clone()),
        (na.min(total), total, b.preds[0].clone()),
    ];
    s
}

pub(super) fn seg(poses: Vec<Pose>, preds: Vec<String>, end: Start) -> Segment {
    Segment {
        poses,
        preds,
        end,
        parts: Vec::new(),
    }
}
