//! The families robot users asked for (issue 35): parameter draws and caption predicates over
//! the motions of [`super::gestures`] (and, for crouch-walking, [`super::locomotion`]). Each
//! sided family draws its side with `families::draw_side` / `draw_hands`, so a mirrored twin
//! is the other side with the same draws, its captions saying so. Sides in captions: the hand
//! or arm that acts, the leg stood on (`stand_on_one_leg`), the leg that steps forward
//! (`lunge`).
use super::actions::Sway;
use super::caption::{number_word, times_word};
use super::families::{
    choose, draw_hands, draw_left, draw_side, frames, lr, seg, straight, Ctx, Family, Segment, FPS,
};
use super::gestures::{self, HoldSpec};
use super::locomotion::Gait;
use super::rig::*;
use crate::motion::side::Side;
use rand::Rng;

/// Builds a segment of one of [`Family::ADDED`] (`families::build` dispatches here).
pub(super) fn build(family: Family, c: &Ctx, rng: &mut impl Rng) -> Segment {
    match family {
        Family::Bow => bow(c, rng),
        Family::Clap => clap(c, rng),
        Family::Salute => salute(c, rng),
        Family::Point => point(c, rng),
        Family::RaiseArms => raise_arms(c, rng),
        Family::HandsOnHips => hands_on_hips(c, rng),
        Family::ShakeHands => shake_hands(c, rng),
        Family::Throw => throw(c, rng),
        Family::MarchInPlace => march_in_place(c, rng),
        Family::StandOnOneLeg => stand_on_one_leg(c, rng),
        Family::Lunge => lunge(c, rng),
        Family::Stretch => stretch(c, rng),
        Family::CrouchWalk => crouch_walk(c, rng),
        other => unreachable!("{} is not an added family", other.name()),
    }
}

/// Frames of a motion of `need_s` seconds, within the budget (at least 2 s).
fn n_frames(c: &Ctx, need_s: f64) -> usize {
    frames(need_s.min(c.max_s).max(2.0))
}

/// Bow once or a few times, shallow or deep.
fn bow(c: &Ctx, rng: &mut impl Rng) -> Segment {
    let down = rng.random_range(0.7..1.2);
    let hold = rng.random_range(0.3..1.2);
    let per = 2.0 * down + hold + 0.25;
    let max_reps = (((c.max_s - c.lead - 1.2) / per).floor() as usize).clamp(1, 3);
    let reps = rng.random_range(1..=max_reps);
    let deep = rng.random_bool(0.5);
    let spec = gestures::BowSpec {
        bend_rad: if deep {
            rng.random_range(1.0..1.3)
        } else {
            rng.random_range(0.6..0.9)
        },
        down_s: down,
        hold_s: hold,
        reps,
        hands_front: rng.random_bool(0.5),
        lead_s: c.lead,
    };
    let n = n_frames(
        c,
        c.lead + 0.7 + reps as f64 * per + rng.random_range(0.3..1.0),
    );
    let sway = Sway::sample(rng, 0.4);
    let poses = gestures::bow(c.start, n, FPS, &spec, &sway);
    let depth = if deep { "deeply" } else { "slightly" };
    let preds = vec![
        if reps == 1 {
            "bows".into()
        } else {
            format!("bows {}", times_word(reps))
        },
        format!("bows {depth} from the waist"),
        if reps == 1 {
            "takes a bow".into()
        } else {
            format!("takes {} bows", number_word(reps))
        },
        "bends forward at the waist in a bow and straightens up".into(),
        if spec.hands_front {
            "bows with {pos} hands folded in front".into()
        } else {
            "bows with {pos} arms at {pos} sides".into()
        },
    ];
    seg(poses, preds, *c.start)
}

/// Clap a few to a dozen times.
fn clap(c: &Ctx, rng: &mut impl Rng) -> Segment {
    let period = rng.random_range(0.35..0.6);
    let max_count = (((c.max_s - c.lead - 1.5) / period).floor() as usize).clamp(2, 12);
    let count = rng.random_range(2..=max_count);
    let spec = gestures::ClapSpec {
        count,
        period_s: period,
        height_m: rng.random_range(-0.28..-0.05),
        lead_s: c.lead,
    };
    let n = n_frames(
        c,
        c.lead + 0.95 + count as f64 * period + rng.random_range(0.3..1.0),
    );
    let sway = Sway::sample(rng, 0.5);
    let poses = gestures::clap(c.start, n, FPS, &spec, &sway);
    let preds = vec![
        "claps {pos} hands".into(),
        if count <= 10 {
            format!("claps {}", times_word(count))
        } else {
            "claps many times".into()
        },
        "claps {pos} hands together in front of {pos} chest".into(),
        if count > 5 {
            "applauds, clapping for a while".into()
        } else {
            "gives a short round of applause".into()
        },
        "stands and claps".into(),
    ];
    seg(poses, preds, *c.start)
}

/// A held one-arm gesture's timing: the arm drawn, raise and hold times, the frames.
fn hold_spec(c: &Ctx, rng: &mut impl Rng, hold: std::ops::Range<f64>) -> (HoldSpec, usize) {
    let side = draw_side(rng, c.mirror);
    let raise = rng.random_range(0.4..0.8);
    let longest = hold.end.min(c.max_s - c.lead - 2.0).max(hold.start + 0.1);
    let hold = rng.random_range(hold.start..longest);
    let spec = HoldSpec {
        side,
        raise_s: raise,
        hold_s: hold,
        lead_s: c.lead,
    };
    let n = n_frames(c, c.lead + 1.8 * raise + hold + rng.random_range(0.4..1.2));
    (spec, n)
}

/// A hand salute with the left or right hand.
fn salute(c: &Ctx, rng: &mut impl Rng) -> Segment {
    let (spec, n) = hold_spec(c, rng, 1.0..3.0);
    let sway = Sway::sample(rng, 0.3);
    let poses = gestures::salute(c.start, n, FPS, &spec, &sway);
    let s = lr(spec.side);
    let preds = vec![
        format!("salutes with the {s} hand"),
        format!("raises {{pos}} {s} hand to {{pos}} forehead in a salute"),
        format!("gives a military salute with {{pos}} {s} hand"),
        format!("stands at attention and salutes with {{pos}} {s} hand"),
        format!("brings {{pos}} {s} hand to {{pos}} brow and salutes"),
    ];
    seg(poses, preds, *c.start)
}

/// Point ahead (a little up, down or out) with the left or right hand.
fn point(c: &Ctx, rng: &mut impl Rng) -> Segment {
    let (spec, n) = hold_spec(c, rng, 1.2..3.0);
    let yaw = rng.random_range(-0.15..0.5);
    // Below ~0.15 rad up the wrist stays under "raised" (0.1 m above the shoulder).
    let elev = rng.random_range(-0.25..0.12);
    let sway = Sway::sample(rng, 0.3);
    let poses = gestures::point(c.start, n, FPS, &spec, yaw, elev, &sway);
    let s = lr(spec.side);
    let preds = vec![
        format!("points with the {s} hand"),
        format!("points forward with {{pos}} {s} arm"),
        format!("extends {{pos}} {s} arm and points at something"),
        format!("points into the distance with {{pos}} {s} index finger"),
        format!("raises {{pos}} {s} arm straight out and points ahead"),
    ];
    seg(poses, preds, *c.start)
}

/// Raise the left, right or both arms overhead, once or a few times.
fn raise_arms(c: &Ctx, rng: &mut impl Rng) -> Segment {
    let hands = draw_hands(rng, c.mirror);
    let raise = rng.random_range(0.5..0.9);
    let hold = rng
        .random_range(1.5..3.0f64)
        .min((c.max_s - c.lead - 2.2).max(1.5));
    let per = 2.0 * raise + hold + 0.3;
    let max_reps = (((c.max_s - c.lead - 0.3) / per).floor() as usize).clamp(1, 2);
    let reps = rng.random_range(1..=max_reps);
    let spec = gestures::RaiseSpec {
        hands,
        flex_rad: rng.random_range(2.45..2.8),
        abd_rad: rng.random_range(0.05..0.5),
        raise_s: raise,
        hold_s: hold,
        reps,
        lead_s: c.lead,
    };
    let n = n_frames(c, c.lead + reps as f64 * per + rng.random_range(0.3..1.0));
    let sway = Sway::sample(rng, 0.4);
    let poses = gestures::raise_arms(c.start, n, FPS, &spec, &sway);
    let again = if reps > 1 { " twice" } else { "" };
    let preds = if hands == Side::Both {
        vec![
            format!("raises both arms{again}"),
            "lifts both arms up above {pos} head".into(),
            "puts both hands up in the air".into(),
            "raises both hands over {pos} head and lowers them".into(),
        ]
    } else {
        let s = hands.name();
        vec![
            format!("raises {{pos}} {s} arm{again}"),
            format!("lifts {{pos}} {s} arm up above {{pos}} head"),
            format!("puts {{pos}} {s} hand up in the air"),
            format!("raises the {s} hand high and lowers it"),
            format!("holds {{pos}} {s} arm straight up"),
        ]
    };
    seg(poses, preds, *c.start)
}

/// Stand with the hands on the hips, shifting weight and looking around.
fn hands_on_hips(c: &Ctx, rng: &mut impl Rng) -> Segment {
    let mv = rng.random_range(0.5..0.9);
    let hold = rng.random_range(1.5..(c.max_s - c.lead - 2.0).max(1.6));
    let n = n_frames(c, c.lead + 2.0 * mv + hold + rng.random_range(0.3..1.0));
    let scale = rng.random_range(0.6..1.3);
    let sway = Sway::sample(rng, scale);
    let poses = gestures::hands_on_hips(c.start, n, FPS, mv, hold, c.lead, &sway);
    let preds = vec![
        "puts {pos} hands on {pos} hips".into(),
        "stands with {pos} hands on {pos} hips".into(),
        "stands akimbo".into(),
        "keeps both hands on {pos} hips and waits".into(),
        "rests {pos} hands on {pos} hips, elbows out".into(),
    ];
    seg(poses, preds, *c.start)
}

/// Hold out the left or right hand and shake hands.
fn shake_hands(c: &Ctx, rng: &mut impl Rng) -> Segment {
    let (spec, _) = hold_spec(c, rng, 0.3..0.8);
    let pumps = rng.random_range(2..=5);
    let hz = rng.random_range(1.8..2.8);
    let amp = rng.random_range(0.03..0.06);
    let need = c.lead + 1.8 * spec.raise_s + 0.2 + pumps as f64 / hz + spec.hold_s.min(0.6);
    let n = n_frames(c, need + rng.random_range(0.4..1.2));
    let sway = Sway::sample(rng, 0.3);
    let shake = gestures::ShakeSpec {
        hold: spec,
        pumps,
        pump_hz: hz,
        pump_m: amp,
    };
    let poses = gestures::shake_hands(c.start, n, FPS, &shake, &sway);
    let s = lr(spec.side);
    let preds = vec![
        format!("shakes hands with the {s} hand"),
        format!("reaches out {{pos}} {s} hand for a handshake"),
        format!("holds out {{pos}} {s} hand and shakes someone's hand"),
        format!("welcomes someone with a {s} handed handshake"),
        format!("offers {{pos}} {s} hand and shakes it up and down"),
    ];
    seg(poses, preds, *c.start)
}

/// One or two overhand throws with the left or right arm.
fn throw(c: &Ctx, rng: &mut impl Rng) -> Segment {
    let side = draw_side(rng, c.mirror);
    let windup = rng.random_range(0.5..0.8);
    let release = rng.random_range(0.24..0.32);
    let per = windup + 0.12 + release + 0.3 + 0.9;
    let max_count = (((c.max_s - c.lead - 0.5) / per).floor() as usize).clamp(1, 2);
    let count = rng.random_range(1..=max_count);
    let spec = gestures::ThrowSpec {
        side,
        count,
        windup_s: windup,
        release_s: release,
        lead_s: c.lead,
    };
    let n = n_frames(c, c.lead + count as f64 * per + rng.random_range(0.3..1.0));
    let sway = Sway::sample(rng, 0.3);
    let poses = gestures::throw(c.start, n, FPS, &spec, &sway);
    let s = lr(side);
    let tw = if count == 1 {
        String::new()
    } else {
        " twice".to_string()
    };
    let preds = vec![
        format!("throws a ball overhand with the {s} hand{tw}"),
        format!("winds up and throws something with {{pos}} {s} arm{tw}"),
        format!("makes an overhand throw with {{pos}} {s} arm"),
        format!("pitches a ball with {{pos}} {s} hand{tw}"),
        format!("draws {{pos}} {s} arm back over {{pos}} shoulder and throws"),
    ];
    seg(poses, preds, *c.start)
}

/// March in place, 4 to 12 steps.
fn march_in_place(c: &Ctx, rng: &mut impl Rng) -> Segment {
    let step = rng.random_range(0.45..0.65);
    let max_steps = (((c.max_s - c.lead - 0.6) / step).floor() as usize).clamp(4, 12);
    let steps = rng.random_range(4..=max_steps);
    let spec = gestures::MarchSpec {
        steps,
        step_s: step,
        lift_m: rng.random_range(0.16..0.26),
        first: c.lead_side,
        arm_swing: rng.random_range(0.4..0.8),
        lead_s: c.lead,
    };
    let n = n_frames(c, c.lead + steps as f64 * step + rng.random_range(0.5..1.0));
    let sway = Sway::sample(rng, 0.3);
    let poses = gestures::march(c.start, n, FPS, &spec, &sway);
    let preds = vec![
        "marches in place".into(),
        "marches on the spot, lifting {pos} knees high".into(),
        format!("marches in place for {} steps", number_word(steps.min(10))),
        "lifts {pos} knees one after the other, marching without moving".into(),
        "stamps {pos} feet marching in one place".into(),
    ];
    seg(poses, preds, *c.start)
}

/// Stand on the left or right leg, the other knee up or foot back.
fn stand_on_one_leg(c: &Ctx, rng: &mut impl Rng) -> Segment {
    let side = draw_side(rng, c.mirror);
    let knee_up = rng.random_bool(0.6);
    let hold = rng.random_range(1.6..(c.max_s - c.lead - 2.2).clamp(1.7, 5.0));
    let spec = gestures::OneLegSpec {
        stand_side: side,
        knee_up,
        lift_m: if knee_up {
            rng.random_range(0.16..0.24)
        } else {
            rng.random_range(0.2..0.26)
        },
        hold_s: hold,
        arms_out: rng.random_bool(0.5),
        lead_s: c.lead,
    };
    let n = n_frames(c, c.lead + 2.1 + hold + rng.random_range(0.3..1.0));
    let sway = Sway::sample(rng, 0.3);
    let poses = gestures::stand_on_one_leg(c.start, n, FPS, &spec, &sway);
    let s = lr(side);
    let preds = vec![
        format!("stands on {{pos}} {s} leg"),
        format!("balances on the {s} foot"),
        format!("stands on the {s} leg with the other foot raised"),
        format!("lifts one foot off the ground and balances on {{pos}} {s} leg"),
        if spec.arms_out {
            format!("balances on {{pos}} {s} leg with {{pos}} arms out")
        } else {
            format!("holds still standing on {{pos}} {s} foot")
        },
    ];
    seg(poses, preds, *c.start)
}

/// One to three forward lunges with the left or right leg.
fn lunge(c: &Ctx, rng: &mut impl Rng) -> Segment {
    let side = draw_side(rng, c.mirror);
    let down = rng.random_range(0.5..0.8);
    let hold = rng.random_range(0.2..0.8);
    let per = 0.65 + 2.0 * down + hold + 0.8;
    let max_reps = (((c.max_s - c.lead - 0.8) / per).floor() as usize).clamp(1, 3);
    let reps = rng.random_range(1..=max_reps);
    let spec = gestures::LungeSpec {
        side,
        reps,
        step_m: rng.random_range(0.55..0.8),
        drop_m: rng.random_range(0.2..0.32),
        down_s: down,
        hold_s: hold,
        hands_on_hips: rng.random_bool(0.5),
        lead_s: c.lead,
    };
    let n = n_frames(
        c,
        c.lead + 0.7 + reps as f64 * per + rng.random_range(0.3..0.8),
    );
    let sway = Sway::sample(rng, 0.2);
    let poses = gestures::lunge(c.start, n, FPS, &spec, &sway);
    let s = lr(side);
    let preds = vec![
        if reps == 1 {
            format!("lunges forward with the {s} leg")
        } else {
            format!("lunges forward with the {s} leg {}", times_word(reps))
        },
        format!("steps forward into a lunge on {{pos}} {s} leg and steps back"),
        format!("does a forward lunge with {{pos}} {s} foot in front"),
        if reps == 1 {
            format!("does a {s} leg lunge")
        } else {
            format!("does {} {s} leg lunges", number_word(reps))
        },
        format!("steps out with {{pos}} {s} foot and sinks into a lunge"),
    ];
    seg(poses, preds, *c.start)
}

/// Stretch both arms overhead and bend to one side (or both).
fn stretch(c: &Ctx, rng: &mut impl Rng) -> Segment {
    let first = draw_side(rng, c.mirror);
    let mv = rng.random_range(0.6..1.0);
    let hold = rng.random_range(0.5..1.5);
    let both = c.max_s - c.lead > 5.0 * mv + 2.0 * hold + 0.5 && rng.random_bool(0.7);
    let spec = gestures::StretchSpec {
        first,
        bend_rad: rng.random_range(0.6..0.85),
        move_s: mv,
        hold_s: hold,
        both_sides: both,
        lead_s: c.lead,
    };
    let sides = if both { 2.0 } else { 1.0 };
    let n = n_frames(
        c,
        c.lead + 2.0 * mv + 0.3 + sides * (2.0 * mv + hold) + rng.random_range(0.3..0.8),
    );
    let sway = Sway::sample(rng, 0.3);
    let poses = gestures::stretch(c.start, n, FPS, &spec, &sway);
    let f = lr(first);
    let mut preds = vec![
        "stretches {pos} arms over {pos} head".into(),
        "reaches both arms up and stretches".into(),
        "does a standing stretch with {pos} arms overhead".into(),
    ];
    if both {
        preds.push(format!(
            "stretches with arms overhead, leaning to the {f} and then to the other side"
        ));
        preds.push("stretches {pos} arms up and bends to each side".into());
    } else {
        preds.push(format!("stretches with arms overhead, leaning to the {f}"));
        preds.push(format!("reaches overhead and bends sideways to the {f}"));
    }
    seg(poses, preds, *c.start)
}

/// Walk forward crouched low, slowly.
fn crouch_walk(c: &Ctx, rng: &mut impl Rng) -> Segment {
    let v = rng.random_range(0.45..0.8);
    let mut gait = Gait::walk(rng.random_range(1.15..1.35), c.lead_side);
    gait.clearance_m = 0.08;
    gait.arm_swing = 0.25;
    gait.lean = 0.1;
    gait.sway_m = 0.02;
    // Drawn like the other walking families' turn side (unused: a straight line).
    let _ = draw_left(rng, c.mirror);
    let (mut loco, adv) = straight(c, rng, v, &gait, 1.0, 0.0);
    let drop = rng.random_range(0.2..0.3);
    let t_down = (c.lead - 0.3).max(0.0);
    let n = loco.poses.len();
    let t_up = if c.stop {
        (n - 1) as f64 / FPS - 0.7
    } else {
        f64::INFINITY
    };
    for (i, p) in loco.poses.iter_mut().enumerate() {
        let t = i as f64 / FPS;
        let w = smoothstep((t - t_down) / 0.6) * (1.0 - smoothstep((t - t_up) / 0.6));
        p.pelvis.y -= w * drop;
        p.pitch += w * 0.2;
        p.spine_bend += w * 0.25;
        p.head_pitch -= w * 0.35;
        p.knee_out += w * 0.15;
        for s in [LEFT, RIGHT] {
            p.arms[s] = p.arms[s].lerp(&ArmPose::from_angles(s, 0.5, 0.25, 0.9), 0.6 * w);
        }
        p.pelvis.y = p.pelvis.y.min(p.max_pelvis_y(0.985));
    }
    let adv = choose(rng, &[adv, "slowly", "carefully", "quietly"]);
    let preds = vec![
        super::families::join(&["walks forward crouched low", adv]),
        "crouch walks forward".into(),
        super::families::join(&["sneaks forward in a crouch", adv]),
        "walks bent over with {pos} knees bent".into(),
        "moves forward in a low crouching walk".into(),
    ];
    seg(loco.poses, preds, loco.end)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::families::{build, MAX_FRAMES, MIN_FRAMES};
    use crate::synth::locomotion::Start;
    use rand::SeedableRng;

    #[test]
    fn every_added_family_fits_any_budget() {
        let start = Start::neutral(V3::zeros(), 0.3, 0.1, 0.15);
        for fam in Family::ADDED {
            for budget in [MIN_FRAMES, 80, MAX_FRAMES] {
                for seed in 0..8 {
                    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
                    let s = build(fam, &start, budget, &mut rng, seed % 2 == 0, seed % 3 == 0);
                    // Walking families (crouch-walk too) take at least 2.5 s, whatever the
                    // budget, as `families::straight` draws it.
                    let most = if fam == Family::CrouchWalk {
                        budget.max(frames(2.6))
                    } else {
                        budget
                    };
                    assert!(
                        (MIN_FRAMES..=most).contains(&s.poses.len()),
                        "{} budget {budget}: {} frames",
                        fam.name(),
                        s.poses.len()
                    );
                    assert!(s.preds.len() >= 4, "{}: {:?}", fam.name(), s.preds);
                }
            }
        }
    }
}
