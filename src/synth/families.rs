//! Motion families: parameter sampling, the motion itself (via [`super::locomotion`] and
//! [`super::actions`]) and caption predicates that say what was generated.
use super::actions::{self, Hands, Sway};
use super::caption::{number_word, times_word};
use super::locomotion::{locomote, Command, Gait, Obstacle, Start};
use super::rig::*;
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
}

impl Family {
    /// Every family, in CLI order.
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
        }
    }

    /// Parse a CLI name.
    pub fn from_name(s: &str) -> Option<Family> {
        Family::ALL.into_iter().find(|f| f.name() == s)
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

fn frames(s: f64) -> usize {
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

fn join(words: &[&str]) -> String {
    words
        .iter()
        .filter(|w| !w.is_empty())
        .cloned()
        .collect::<Vec<_>>()
        .join(" ")
}

fn choose<'a>(rng: &mut impl Rng, xs: &[&'a str]) -> &'a str {
    xs.choose(rng).copied().unwrap_or("")
}

/// A fair left/right draw. `mirror` swaps the outcome: a mirrored twin takes exactly the same
/// random draws as its original and so differs only in the side (`synth --mirror`).
fn draw_left(rng: &mut impl Rng, mirror: bool) -> bool {
    rng.random_bool(0.5) != mirror
}

/// [`draw_left`] as a side index.
fn draw_side(rng: &mut impl Rng, mirror: bool) -> usize {
    if draw_left(rng, mirror) {
        LEFT
    } else {
        RIGHT
    }
}

/// A draw of one hand or both; `mirror` swaps left and right as in [`draw_left`].
fn draw_hands(rng: &mut impl Rng, mirror: bool) -> Hands {
    match [Hands::Left, Hands::Right, Hands::Both][rng.random_range(0..3)] {
        Hands::Left if mirror => Hands::Right,
        Hands::Right if mirror => Hands::Left,
        h => h,
    }
}

fn lr(side: usize) -> &'static str {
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
    match family {
        Family::Walk | Family::WalkBackward | Family::WalkSideways | Family::Jog | Family::Run => {
            let (v, gait, dir_fwd, dir_left) = match family {
                Family::Walk => {
                    let v =
                        [0.75, 1.2, 1.65][rng.random_range(0..3)] * rng.random_range(0.88..1.12);
                    (v, Gait::walk(1.25 - 0.2 * v, lead_side), 1.0, 0.0)
                }
                Family::WalkBackward => {
                    let v = rng.random_range(0.45..0.85);
                    let mut g = Gait::walk(rng.random_range(1.05..1.2), lead_side);
                    g.lean = -0.03;
                    g.arm_swing = 0.35;
                    g.clearance_m = 0.09;
                    (v, g, -1.0, 0.0)
                }
                Family::WalkSideways => {
                    let v = rng.random_range(0.25..0.38);
                    let to_left = draw_left(rng, mirror);
                    let mut g = Gait::walk(
                        rng.random_range(0.95..1.1),
                        if to_left { LEFT } else { RIGHT },
                    );
                    g.width_m = 0.15;
                    g.arm_swing = 0.15;
                    g.lean = 0.0;
                    g.pelvis_rot = 0.02;
                    g.sway_m = 0.01;
                    (v, g, 0.0, if to_left { 1.0 } else { -1.0 })
                }
                Family::Jog => {
                    let v = rng.random_range(1.9..2.6);
                    (
                        v,
                        Gait::run(rng.random_range(0.74..0.8), 0.43, lead_side),
                        1.0,
                        0.0,
                    )
                }
                _ => {
                    let v = rng.random_range(2.8..3.8);
                    (
                        v,
                        Gait::run(rng.random_range(0.66..0.72), 0.35, lead_side),
                        1.0,
                        0.0,
                    )
                }
            };
            let runlike = gait.duty < 0.5;
            let ramp_s = if runlike { 1.2 } else { 0.7 };
            let dur = if stop {
                rng.random_range(2.5..4.5f64).min(max_s)
            } else {
                rng.random_range(2.5..max_s.max(2.6))
            };
            let t0 = lead;
            let t_dec = if stop {
                dur - ramp_s - 1.6 * gait.cycle_s
            } else {
                f64::INFINITY
            };
            let cmd = Command::from_fn(frames(dur), FPS, |t| {
                let r = ramp(t, t0 - 0.25, ramp_s) * (1.0 - ramp(t, t_dec, ramp_s));
                (dir_fwd * v * r, dir_left * v * r, 0.0)
            });
            let t_stop = if stop {
                t_dec + ramp_s + 0.9 * gait.cycle_s
            } else {
                f64::INFINITY
            };
            let loco = locomote(start, frames(dur), FPS, &cmd, &gait, t0, t_stop, None);
            let adv = choose(rng, speed_words(v));
            let n = loco.steps;
            let stopping = if stop { " and stops" } else { "" };
            let preds: Vec<String> = match family {
                Family::Walk => vec![
                    join(&["walks forward", adv]) + stopping,
                    join(&["walks straight ahead", adv]),
                    join(&["is walking forward", adv]),
                    format!("takes {} steps forward", number_word(n.min(10))),
                    join(&["walks", adv, "in a straight line"]),
                    join(&["moves forward", adv]),
                ],
                Family::WalkBackward => vec![
                    join(&["walks backward", adv]),
                    "walks backwards".into(),
                    format!("takes {} steps backward", number_word(n.min(10))),
                    join(&["is walking backwards", adv]),
                    "steps back carefully".into(),
                    "moves backward while facing forward".into(),
                ],
                Family::WalkSideways => {
                    let d = if dir_left > 0.0 { "left" } else { "right" };
                    vec![
                        format!("walks sideways to the {d}"),
                        format!("side steps to the {d}"),
                        format!("shuffles sideways to {{pos}} {d}"),
                        format!("steps sideways toward the {d}"),
                        format!("moves to the {d} with side steps"),
                    ]
                }
                Family::Jog => vec![
                    join(&["jogs forward", if v > 2.3 { "quickly" } else { "" }]),
                    "is jogging forward".into(),
                    "jogs straight ahead".into(),
                    "runs slowly forward".into(),
                    "does a light jog forward".into(),
                ],
                _ => vec![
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
                ],
            };
            seg(loco.poses, preds, loco.end)
        }
        Family::WalkTurn | Family::WalkCircle | Family::StepOver => {
            let v = if family == Family::StepOver {
                rng.random_range(0.8..1.1)
            } else {
                rng.random_range(0.8..1.45)
            };
            let mut gait = Gait::walk(1.25 - 0.2 * v, lead_side);
            let t0 = lead;
            let to_left = draw_left(rng, mirror);
            let sg = if to_left { 1.0 } else { -1.0 };
            let d = if to_left { "left" } else { "right" };
            let (dur, omega_fn, obstacle): (f64, Box<dyn Fn(f64) -> f64>, Option<Obstacle>) =
                match family {
                    Family::WalkTurn => {
                        let deg = [45.0, 90.0, 90.0, 135.0, 180.0][rng.random_range(0..5)];
                        let t_turn = t0 + rng.random_range(1.2..2.2);
                        let len = rng.random_range(1.2..2.0) * deg / 90.0f64.max(deg * 0.5);
                        let ang = sg * deg.to_radians();
                        let dur = (t_turn + len + rng.random_range(1.2..2.5))
                            .min(max_s)
                            .max(2.5);
                        (
                            dur,
                            Box::new(move |t| {
                                let u = ((t - t_turn) / len).clamp(0.0, 1.0);
                                ang / len * 6.0 * u * (1.0 - u)
                            }),
                            None,
                        )
                    }
                    Family::WalkCircle => {
                        let radius = rng.random_range(0.9..1.6);
                        let w = v / radius;
                        let dur = (t0 + 0.7 + rng.random_range(0.8..1.05) * 2.0 * PI / w)
                            .min(max_s)
                            .max(3.0);
                        (
                            dur,
                            Box::new(move |t| sg * w * ramp(t, t0 - 0.25, 0.7)),
                            None,
                        )
                    }
                    _ => {
                        let h = rng.random_range(0.15..0.32);
                        let dist = rng.random_range(1.3..2.2);
                        let ob = Obstacle {
                            at: start.root + (dist + 0.15) * fwd(start.yaw),
                            normal: fwd(start.yaw),
                            height_m: h,
                        };
                        gait.cycle_s += 0.1;
                        let dur = (t0 + 1.0 + (dist + 1.6) / v).min(max_s).max(3.0);
                        (dur, Box::new(|_| 0.0), Some(ob))
                    }
                };
            let t_dec = if stop {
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
            let t_stop = if stop {
                t_dec + 0.7 + 0.9 * gait.cycle_s
            } else {
                f64::INFINITY
            };
            let loco = locomote(
                start,
                frames(dur),
                FPS,
                &cmd,
                &gait,
                t0,
                t_stop,
                obstacle.as_ref(),
            );
            let adv = choose(rng, speed_words(v));
            let deg = loco.turned.to_degrees();
            let preds = match family {
                Family::WalkTurn => {
                    let mut p = vec![
                        format!("walks forward and turns {d}"),
                        join(&["walks", adv, "and then turns to the", d]),
                        format!("walks ahead, turning to {{pos}} {d}"),
                        format!("walks forward then changes direction to the {d}"),
                    ];
                    if deg.abs() > 150.0 {
                        p.push(format!(
                            "walks forward, turns around to the {d} and walks back"
                        ));
                    } else if let Some(dp) = degrees_phrase(deg) {
                        p.push(
                            format!("walks and makes a {dp} turn to the {d}")
                                .replace("degrees turn", "degree turn"),
                        );
                    } else {
                        p.push(format!("walks and curves to the {d}"));
                    }
                    p
                }
                Family::WalkCircle => {
                    let rot = if to_left {
                        "counterclockwise"
                    } else {
                        "clockwise"
                    };
                    vec![
                        "walks in a circle".into(),
                        format!("walks in a {rot} circle"),
                        format!("walks around in a circle to the {d}"),
                        join(&["walks", adv, "in a circle, turning", d]),
                        format!("circles {rot}"),
                    ]
                }
                _ => vec![
                    "steps over an obstacle".into(),
                    "walks forward and steps over something".into(),
                    "lifts {pos} legs high to step over a box".into(),
                    "walks and steps over an object on the ground".into(),
                    "walks forward, stepping over a low bar".into(),
                ],
            };
            seg(loco.poses, preds, loco.end)
        }
        Family::TurnInPlace => {
            let deg = [60.0, 90.0, 90.0, 135.0, 180.0, 180.0][rng.random_range(0..6)]
                * rng.random_range(0.95..1.05);
            let to_left = draw_left(rng, mirror);
            let sg = if to_left { 1.0 } else { -1.0 };
            let len = rng.random_range(1.4..2.0) * (deg / 90.0f64).max(0.9);
            let t0 = lead + 0.3;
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
                .min(max_s)
                .max(2.0);
            let cmd = Command::from_fn(frames(dur), FPS, |t| {
                let u = ((t - t0) / len).clamp(0.0, 1.0);
                (0.0, 0.0, ang / len * 6.0 * u * (1.0 - u))
            });
            let loco = locomote(
                start,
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
        Family::Idle => {
            let dur = rng.random_range(2.0..max_s.max(2.1));
            let scale = rng.random_range(0.6..1.5);
            let sway = Sway::sample(rng, scale);
            let look = rng.random_range(0.0..0.4);
            let poses = actions::idle(start, frames(dur), FPS, &sway, look);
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
            seg(poses, preds, *start)
        }
        Family::JumpInPlace | Family::JumpForward => {
            let fwd_jump = family == Family::JumpForward;
            let per = 0.45 + 0.26 + 0.3 + 0.45;
            let height = rng.random_range(0.12..0.32);
            let tau = 2.0 * (2.0 * 9.81 * height as f64).sqrt() / 9.81;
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
            let (poses, end) = actions::jump(start, frames(dur), FPS, &spec);
            let tw = times_word(count);
            let preds = if fwd_jump {
                vec![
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
                ]
            } else {
                vec![
                    format!("jumps up and down {tw}"),
                    format!("jumps in place {tw}"),
                    if height > 0.24 {
                        "jumps high into the air".into()
                    } else {
                        "does a small jump in place".into()
                    },
                    format!("jumps straight up {tw}"),
                    "bends {pos} knees and jumps up".into(),
                ]
            };
            seg(poses, preds, end)
        }
        Family::Squat => {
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
            let poses = actions::squat(start, frames(dur), FPS, &spec, &sway);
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
            seg(poses, preds, *start)
        }
        Family::SitStand => {
            let stand_up = stop || rng.random_bool(0.6);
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
            let need =
                lead + mv + if stand_up { seated + mv } else { 0.0 } + rng.random_range(0.3..1.0);
            let dur = need.min(max_s).max(2.0);
            let sway = Sway::sample(rng, 0.5);
            let poses = actions::sit(start, frames(dur), FPS, &spec, &sway);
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
            seg(poses, preds, *start)
        }
        Family::PickUp => {
            let hands = draw_hands(rng, mirror);
            let mv = rng.random_range(0.9..1.4);
            let put_back = !stop && rng.random_bool(0.3);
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
            let dur = need.min(max_s).max(2.0);
            let sway = Sway::sample(rng, 0.4);
            let poses = actions::pick_up(start, frames(dur), FPS, &spec, &sway);
            let with = if hands == Hands::Both {
                "with both hands".to_string()
            } else {
                format!("with {{pos}} {} hand", hands.word())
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
            seg(poses, preds, *start)
        }
        Family::Wave => {
            let hands = draw_hands(rng, mirror);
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
            let poses = actions::wave(start, frames(dur), FPS, &spec, &sway);
            let preds = if hands == Hands::Both {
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
                let h = hands.word();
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
            seg(poses, preds, *start)
        }
        Family::Kick => {
            let side = draw_side(rng, mirror);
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
            let poses = actions::kick(start, frames(dur), FPS, &spec, &sway);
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
            seg(poses, preds, *start)
        }
        Family::Punch => {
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
            let poses = actions::punch(start, frames(dur), FPS, &spec, &sway);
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
            seg(poses, preds, *start)
        }
        Family::Sequence => {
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
            let a_budget = (budget / 2).max(MIN_FRAMES + 10);
            let a = build(a_fam, start, a_budget, rng, true, mirror);
            let rest = budget.saturating_sub(a.poses.len()).max(MIN_FRAMES);
            let b = build(b_fam, &a.end, rest, rng, stop, mirror);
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
    }
}

fn seg(poses: Vec<Pose>, preds: Vec<String>, end: Start) -> Segment {
    Segment {
        poses,
        preds,
        end,
        parts: Vec::new(),
    }
}
