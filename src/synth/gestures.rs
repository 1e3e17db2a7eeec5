//! The motions of the families robot users asked for (issue 35): bowing, clapping, saluting,
//! pointing, raising arms, hands on hips, shaking hands, overhand throws, stretching, standing
//! on one leg, marching in place and lunges. Like [`super::actions`], each is a timeline of key
//! poses blended with ease-in/out plus standing sway, with the pelvis kept within reach of the
//! supporting legs, so planted feet stay exactly on their footholds; a foot that leaves the
//! ground lifts straight up before it travels and travels before it sets down (no sliding by
//! `eval::physical`'s skate rule: a toe under 5 cm moves slower than 0.5 m/s). Crouch-walking is
//! [`super::locomotion`] with a lowered pelvis (`families::crouch_walk`).
use super::actions::{arms, clamp_reach, keyframes, lift_air_foot, play, stand, Sway};
use super::locomotion::Start;
use super::rig::*;
use crate::motion::side::Side;

/// Height a swinging foot is lifted to before it moves sideways or forward, metres (above the
/// 5 cm contact band of the skate metric).
const FOOT_CLEAR_M: f64 = 0.07;

/// An arm whose wrist sits at `off` from the midpoint of the shoulders of `p`, in its chest
/// frame (left, up, forward), the elbow bending toward `pole` (chest frame).
fn arm_at_chest(p: &Pose, side: usize, off: V3, pole: V3) -> ArmPose {
    let (rc, sh) = p.chest();
    let mid = 0.5 * (sh[0] + sh[1]);
    ArmPose {
        wrist: rc.inverse() * (mid - sh[side]) + off,
        pole,
    }
}

/// An arm straight along `dir` (chest frame), elbow a touch bent.
fn arm_along(side: usize, dir: V3) -> ArmPose {
    let len = 0.99 * (bone(j::ELBOW[side]) + bone(j::WRIST[side]));
    ArmPose {
        wrist: len * dir.normalize(),
        pole: V3::new(side_sign(side) * 0.3, -1.0, -0.2),
    }
}

/// `base` with the weight shifted `frac` of the way over the `sup` foot, the pelvis as high as
/// that leg allows.
fn shift_onto(start: &Start, base: &Pose, sup: usize, frac: f64) -> Pose {
    let l = left(start.yaw);
    let a = start.feet[sup].ankle(sup);
    let lat = (V3::new(a.x, 0.0, a.z) - V3::new(base.pelvis.x, 0.0, base.pelvis.z)).dot(&l);
    let mut s = *base;
    s.pelvis += frac * lat * l;
    s.roll = -side_sign(sup) * 0.05 * frac;
    s.spine_side = -0.5 * s.roll;
    s.pelvis.y = s.max_pelvis_y_for(sup, 0.955);
    s
}

/// [`play`] for timelines where feet leave the ground: in a frame where a foot is up (its toe
/// above the floor) only the other leg bounds the pelvis and the raised foot is lifted further
/// if its leg cannot reach it.
fn play_lifting(keys: &[(f64, Pose)], n: usize, fps: f64, sway: &Sway, weight: f64) -> Vec<Pose> {
    (0..n)
        .map(|i| {
            let t = i as f64 / fps;
            let mut p = keyframes(keys, t);
            sway.apply(&mut p, t, weight);
            let air: Vec<usize> = [LEFT, RIGHT]
                .into_iter()
                .filter(|&s| p.feet[s].toe.y > 1e-6)
                .collect();
            match air.as_slice() {
                [k] => {
                    clamp_reach(&mut p, &[1 - k]);
                    lift_air_foot(&mut p, *k);
                }
                _ => clamp_reach(&mut p, &[LEFT, RIGHT]),
            }
            p
        })
        .collect()
}

/// The foot `f` lifted `by_m` straight up.
fn raised(f: FootPose, by_m: f64) -> FootPose {
    FootPose {
        toe: f.toe + V3::new(0.0, by_m, 0.0),
        ..f
    }
}

/// Bowing.
#[derive(Debug, Clone, Copy)]
pub struct BowSpec {
    /// Forward bend of the trunk at the bottom, rad (hips and spine together).
    pub bend_rad: f64,
    /// Seconds down (and up).
    pub down_s: f64,
    /// Seconds held at the bottom.
    pub hold_s: f64,
    /// Number of bows.
    pub reps: usize,
    /// Hands clasped in front (else along the sides).
    pub hands_front: bool,
    /// Idle before.
    pub lead_s: f64,
}

/// Bows from the hips, the head following the trunk, hips moving back over the heels.
pub fn bow(start: &Start, n: usize, fps: f64, spec: &BowSpec, sway: &Sway) -> Vec<Pose> {
    let mut up = stand(start);
    if spec.hands_front {
        for s in [LEFT, RIGHT] {
            up.arms[s] = arm_at_chest(
                &up,
                s,
                V3::new(side_sign(s) * 0.04, -0.44, 0.14),
                V3::new(side_sign(s) * 0.3, 0.0, -1.0),
            );
        }
    }
    let f = fwd(start.yaw);
    let mut down = up;
    down.pitch = 0.55 * spec.bend_rad;
    down.spine_bend = 0.45 * spec.bend_rad;
    down.head_pitch = 0.1;
    down.pelvis -= 0.1 * spec.bend_rad * f;
    let mut keys = vec![(0.0, stand(start)), (spec.lead_s, stand(start))];
    let mut t = spec.lead_s + 0.3;
    keys.push((t, up));
    for _ in 0..spec.reps {
        keys.push((t + spec.down_s, down));
        keys.push((t + spec.down_s + spec.hold_s, down));
        t += 2.0 * spec.down_s + spec.hold_s;
        keys.push((t, up));
        t += 0.25;
        keys.push((t, up));
    }
    keys.push((t + 0.4, stand(start)));
    play(&keys, n, fps, sway, 0.4)
}

/// Clapping.
#[derive(Debug, Clone, Copy)]
pub struct ClapSpec {
    /// Number of claps.
    pub count: usize,
    /// Seconds per clap.
    pub period_s: f64,
    /// Height of the hands relative to the shoulders, metres (negative: below).
    pub height_m: f64,
    /// Idle before.
    pub lead_s: f64,
}

/// Claps in front of the chest: the hands meet and part `count` times.
pub fn clap(start: &Start, n: usize, fps: f64, spec: &ClapSpec, sway: &Sway) -> Vec<Pose> {
    let base = stand(start);
    let hands = |half: f64| {
        let mut p = base;
        for s in [LEFT, RIGHT] {
            p.arms[s] = arm_at_chest(
                &base,
                s,
                V3::new(side_sign(s) * half, spec.height_m, 0.3),
                V3::new(side_sign(s) * 0.6, -0.6, -0.2),
            );
        }
        p
    };
    let (open, shut) = (hands(0.2), hands(0.035));
    let mut keys = vec![(0.0, base), (spec.lead_s, base)];
    let mut t = spec.lead_s + 0.45;
    keys.push((t, open));
    for _ in 0..spec.count {
        keys.push((t + 0.45 * spec.period_s, shut));
        keys.push((t + 0.55 * spec.period_s, shut));
        t += spec.period_s;
        keys.push((t, open));
    }
    keys.push((t + 0.5, base));
    play(&keys, n, fps, sway, 0.5)
}

/// A one-arm gesture held for a while: saluting, pointing, shaking hands.
#[derive(Debug, Clone, Copy)]
pub struct HoldSpec {
    /// The arm.
    pub side: usize,
    /// Seconds to bring the arm up (and, a little faster, down).
    pub raise_s: f64,
    /// Seconds held.
    pub hold_s: f64,
    /// Idle before.
    pub lead_s: f64,
}

/// `base`, the gesture `up` reached after `spec.raise_s`, held, and back.
fn hold_keys(base: Pose, up: Pose, spec: &HoldSpec) -> Vec<(f64, Pose)> {
    let t1 = spec.lead_s + spec.raise_s;
    let t2 = t1 + spec.hold_s;
    vec![
        (0.0, base),
        (spec.lead_s, base),
        (t1, up),
        (t2, up),
        (t2 + 0.8 * spec.raise_s, base),
    ]
}

/// A hand salute: the hand to the brow, the elbow out to the side, held, and down.
pub fn salute(start: &Start, n: usize, fps: f64, spec: &HoldSpec, sway: &Sway) -> Vec<Pose> {
    let base = stand(start);
    let s = spec.side;
    let sg = side_sign(s);
    let head = base.solve()[j::HEAD];
    let (rc, _) = base.chest();
    let mut up = base;
    up.arms[s] = base.arm_to_world(
        s,
        head + rc * V3::new(sg * 0.11, 0.08, 0.11),
        V3::new(sg * 1.0, -0.3, 0.1),
    );
    up.head_pitch = -0.05;
    play(&hold_keys(base, up, spec), n, fps, sway, 0.25)
}

/// Pointing with a straight arm, `yaw_rad` out to the arm's side and `elev_rad` up from
/// shoulder height, the head turning toward it.
pub fn point(
    start: &Start,
    n: usize,
    fps: f64,
    spec: &HoldSpec,
    yaw_rad: f64,
    elev_rad: f64,
    sway: &Sway,
) -> Vec<Pose> {
    let base = stand(start);
    let s = spec.side;
    let sg = side_sign(s);
    let mut up = base;
    up.arms[s] = arm_along(
        s,
        V3::new(
            sg * yaw_rad.sin() * elev_rad.cos(),
            elev_rad.sin(),
            yaw_rad.cos() * elev_rad.cos(),
        ),
    );
    up.head_yaw = 0.7 * sg * yaw_rad;
    up.spine_twist = -0.15 * sg;
    play(&hold_keys(base, up, spec), n, fps, sway, 0.3)
}

/// A handshake: the hand of `hold.side` held out forward at waist height and pumped.
#[derive(Debug, Clone, Copy)]
pub struct ShakeSpec {
    /// The arm and its timing (`hold_s`: how long the hand stays out after the pumps, at most
    /// 0.6 s).
    pub hold: HoldSpec,
    /// Number of up-and-down pumps.
    pub pumps: usize,
    /// Pumps per second.
    pub pump_hz: f64,
    /// Pump amplitude, metres.
    pub pump_m: f64,
}

/// Shakes hands: reaches the hand out, pumps it `pumps` times, brings it back.
pub fn shake_hands(start: &Start, n: usize, fps: f64, spec: &ShakeSpec, sway: &Sway) -> Vec<Pose> {
    let base = stand(start);
    let h = &spec.hold;
    let s = h.side;
    let sg = side_sign(s);
    let out = |dy: f64| {
        let mut p = base;
        p.arms[s] = ArmPose {
            wrist: V3::new(-sg * 0.06, -0.28 + dy, 0.36),
            pole: V3::new(sg * 0.3, -1.0, 0.0),
        };
        p.spine_bend = 0.1;
        p.head_pitch = 0.05;
        p
    };
    let (t1, half) = (h.lead_s + h.raise_s, 0.5 / spec.pump_hz);
    let mut keys = vec![(0.0, base), (h.lead_s, base), (t1, out(0.0))];
    let mut t = t1 + 0.2;
    keys.push((t, out(0.0)));
    for _ in 0..spec.pumps {
        keys.push((t + 0.5 * half, out(spec.pump_m)));
        keys.push((t + 1.5 * half, out(-spec.pump_m)));
        t += 2.0 * half;
    }
    keys.push((t + 0.5 * half, out(0.0)));
    let t = t + 0.5 * half + h.hold_s.min(0.6);
    keys.push((t, out(0.0)));
    keys.push((t + 0.8 * h.raise_s, base));
    play(&keys, n, fps, sway, 0.3)
}

/// Raising one or both arms.
#[derive(Debug, Clone, Copy)]
pub struct RaiseSpec {
    /// Which arm(s).
    pub hands: Side,
    /// Shoulder flexion up, rad (pi/2 forward, about 2.8 overhead).
    pub flex_rad: f64,
    /// Abduction, rad.
    pub abd_rad: f64,
    /// Seconds up (and down).
    pub raise_s: f64,
    /// Seconds held up.
    pub hold_s: f64,
    /// Number of raises.
    pub reps: usize,
    /// Idle before.
    pub lead_s: f64,
}

/// Raises the arm(s) straight up, holds, lowers them; `reps` times.
pub fn raise_arms(start: &Start, n: usize, fps: f64, spec: &RaiseSpec, sway: &Sway) -> Vec<Pose> {
    let base = stand(start);
    let mut up = base;
    for s in spec.hands.indices().iter().copied() {
        up.arms[s] = ArmPose::from_angles(s, spec.flex_rad, spec.abd_rad, 0.05);
        up.head_pitch = -0.1;
    }
    let mut keys = vec![(0.0, base), (spec.lead_s, base)];
    let mut t = spec.lead_s;
    for _ in 0..spec.reps {
        keys.push((t + spec.raise_s, up));
        keys.push((t + spec.raise_s + spec.hold_s, up));
        t += 2.0 * spec.raise_s + spec.hold_s;
        keys.push((t, base));
        t += 0.3;
        keys.push((t, base));
    }
    play(&keys, n, fps, sway, 0.5)
}

/// Hands on the hips, elbows out, held while standing (weight shifts, looking around).
pub fn hands_on_hips(
    start: &Start,
    n: usize,
    fps: f64,
    move_s: f64,
    hold_s: f64,
    lead_s: f64,
    sway: &Sway,
) -> Vec<Pose> {
    let base = stand(start);
    let l = left(start.yaw);
    let mut on = base;
    for s in [LEFT, RIGHT] {
        let sg = side_sign(s);
        let target = base.hip(s) + sg * 0.085 * l + V3::new(0.0, 0.07, 0.0);
        on.arms[s] = base.arm_to_world(s, target, V3::new(sg * 1.0, 0.0, -0.5));
    }
    on.spine_bend = -0.04;
    let t1 = lead_s + move_s;
    let t2 = t1 + hold_s;
    let keys = vec![
        (0.0, base),
        (lead_s, base),
        (t1, on),
        (t2, on),
        (t2 + move_s, base),
    ];
    play(&keys, n, fps, sway, 1.0)
}

/// Overhand throwing.
#[derive(Debug, Clone, Copy)]
pub struct ThrowSpec {
    /// Throwing arm.
    pub side: usize,
    /// Number of throws.
    pub count: usize,
    /// Seconds of the wind-up.
    pub windup_s: f64,
    /// Seconds from the cocked arm to the release in front.
    pub release_s: f64,
    /// Idle before.
    pub lead_s: f64,
}

/// Overhand throws: the arm cocked back above the shoulder with the chest turned away, brought
/// over the top to a release in front, following through down across the body.
pub fn throw(start: &Start, n: usize, fps: f64, spec: &ThrowSpec, sway: &Sway) -> Vec<Pose> {
    let base = stand(start);
    let s = spec.side;
    let o = 1 - s;
    let sg = side_sign(s);
    let f = fwd(start.yaw);
    let pose = |wrist: V3, twist: f64, bend: f64, other_flex: f64, shift: f64| {
        let mut p = base;
        p.arms[s] = ArmPose {
            wrist,
            pole: V3::new(sg * 0.6, -0.5, -0.3),
        };
        p.arms[o] = ArmPose::from_angles(o, other_flex, 0.25, 0.7);
        p.spine_twist = twist;
        p.spine_bend = bend;
        p.head_yaw = -0.6 * twist;
        p.pelvis += shift * f;
        p
    };
    let cocked = pose(V3::new(sg * 0.12, 0.18, -0.28), sg * 0.45, -0.1, 0.9, -0.04);
    let over = pose(V3::new(sg * 0.05, 0.45, 0.05), sg * 0.1, 0.0, 0.6, 0.0);
    let release = pose(V3::new(-sg * 0.05, 0.15, 0.45), -sg * 0.3, 0.15, 0.1, 0.04);
    let follow = pose(
        V3::new(-sg * 0.25, -0.35, 0.25),
        -sg * 0.45,
        0.35,
        -0.2,
        0.05,
    );
    let mut keys = vec![(0.0, base), (spec.lead_s, base)];
    let mut t = spec.lead_s;
    for _ in 0..spec.count {
        keys.push((t + spec.windup_s, cocked));
        keys.push((t + spec.windup_s + 0.12, cocked));
        t += spec.windup_s + 0.12;
        keys.push((t + 0.5 * spec.release_s, over));
        keys.push((t + spec.release_s, release));
        keys.push((t + spec.release_s + 0.3, follow));
        t += spec.release_s + 0.3;
        keys.push((t + 0.7, base));
        t += 0.9;
    }
    play(&keys, n, fps, sway, 0.3)
}

/// An overhead stretch with side bends.
#[derive(Debug, Clone, Copy)]
pub struct StretchSpec {
    /// The side bent to first.
    pub first: usize,
    /// Sideways bend of the spine, rad.
    pub bend_rad: f64,
    /// Seconds per move (up, over, back).
    pub move_s: f64,
    /// Seconds each bend is held.
    pub hold_s: f64,
    /// Bend to the other side too.
    pub both_sides: bool,
    /// Idle before.
    pub lead_s: f64,
}

/// Both arms straight overhead, a side bend (then the other), back up and down.
pub fn stretch(start: &Start, n: usize, fps: f64, spec: &StretchSpec, sway: &Sway) -> Vec<Pose> {
    let base = stand(start);
    let l = left(start.yaw);
    let mut up = base;
    up.arms = arms(2.85, 0.15, 0.0);
    up.head_pitch = -0.15;
    let bent = |s: usize| {
        let mut p = up;
        let sg = side_sign(s);
        p.spine_side = sg * spec.bend_rad;
        p.roll = -sg * 0.05;
        p.pelvis -= sg * 0.05 * l;
        p
    };
    let mut keys = vec![(0.0, base), (spec.lead_s, base)];
    let mut t = spec.lead_s + spec.move_s;
    keys.push((t, up));
    let sides = if spec.both_sides {
        vec![spec.first, 1 - spec.first]
    } else {
        vec![spec.first]
    };
    for s in sides {
        keys.push((t + spec.move_s, bent(s)));
        keys.push((t + spec.move_s + spec.hold_s, bent(s)));
        t += 2.0 * spec.move_s + spec.hold_s;
        keys.push((t, up));
    }
    keys.push((t + 0.3, up));
    keys.push((t + 0.3 + spec.move_s, base));
    play(&keys, n, fps, sway, 0.3)
}

/// Standing on one leg.
#[derive(Debug, Clone, Copy)]
pub struct OneLegSpec {
    /// The leg stood on.
    pub stand_side: usize,
    /// Knee raised in front (else the foot lifted behind).
    pub knee_up: bool,
    /// Height of the raised toe, metres.
    pub lift_m: f64,
    /// Seconds balanced.
    pub hold_s: f64,
    /// Arms out to the sides for balance (else hanging, a little out).
    pub arms_out: bool,
    /// Idle before.
    pub lead_s: f64,
}

/// Weight onto one foot, the other lifted (knee up in front or the foot behind), balanced,
/// set back down on its foothold.
pub fn stand_on_one_leg(
    start: &Start,
    n: usize,
    fps: f64,
    spec: &OneLegSpec,
    sway: &Sway,
) -> Vec<Pose> {
    let sup = spec.stand_side;
    let k = 1 - sup;
    let f = fwd(start.yaw);
    let base = stand(start);
    let mut shift = shift_onto(start, &base, sup, 0.9);
    shift.arms = if spec.arms_out {
        arms(0.15, 1.25, 0.15)
    } else {
        arms(0.0, 0.35, 0.3)
    };
    let foothold = start.feet[k];
    let mut above = shift;
    above.feet[k] = raised(foothold, FOOT_CLEAR_M);
    let mut up = shift;
    up.feet[k] = if spec.knee_up {
        FootPose {
            toe: V3::new(foothold.toe.x, spec.lift_m, foothold.toe.z) + 0.12 * f,
            yaw: foothold.yaw,
            pitch: 0.8,
        }
    } else {
        FootPose {
            toe: V3::new(foothold.toe.x, spec.lift_m, foothold.toe.z) - 0.3 * f,
            yaw: foothold.yaw,
            pitch: 0.9,
        }
    };
    let t0 = spec.lead_s;
    let t_up = t0 + 0.5 + 0.15 + 0.45;
    let t_down = t_up + spec.hold_s;
    let keys = vec![
        (0.0, base),
        (t0, base),
        (t0 + 0.5, shift),
        (t0 + 0.65, above),
        (t_up, up),
        (t_down, up),
        (t_down + 0.45, above),
        (t_down + 0.6, shift),
        (t_down + 1.0, base),
    ];
    play_lifting(&keys, n, fps, sway, 0.25)
}

/// Marching in place.
#[derive(Debug, Clone, Copy)]
pub struct MarchSpec {
    /// Number of steps (knee lifts, alternating).
    pub steps: usize,
    /// Seconds per step.
    pub step_s: f64,
    /// Height of the raised toe, metres.
    pub lift_m: f64,
    /// The foot lifted first.
    pub first: usize,
    /// Arm swing, rad of shoulder flexion.
    pub arm_swing: f64,
    /// Idle before.
    pub lead_s: f64,
}

/// High-knee steps in place, alternating, the arms swinging opposite; every foot comes back
/// to its own foothold.
pub fn march(start: &Start, n: usize, fps: f64, spec: &MarchSpec, sway: &Sway) -> Vec<Pose> {
    let base = stand(start);
    let f = fwd(start.yaw);
    let mut keys = vec![(0.0, base), (spec.lead_s, base)];
    let mut t = spec.lead_s;
    for i in 0..spec.steps {
        let k = if i % 2 == 0 {
            spec.first
        } else {
            1 - spec.first
        };
        let sup = 1 - k;
        let mut down = shift_onto(start, &base, sup, 0.45);
        let a = spec.arm_swing;
        down.arms[sup] = ArmPose::from_angles(sup, 0.5 * a, 0.12, 1.1);
        down.arms[k] = ArmPose::from_angles(k, -0.3 * a, 0.12, 0.9);
        let mut up = down;
        up.feet[k] = FootPose {
            toe: V3::new(start.feet[k].toe.x, spec.lift_m, start.feet[k].toe.z) + 0.06 * f,
            yaw: start.feet[k].yaw,
            pitch: 0.75,
        };
        up.arms[sup] = ArmPose::from_angles(sup, a, 0.12, 1.3);
        up.arms[k] = ArmPose::from_angles(k, -0.6 * a, 0.12, 0.8);
        let mut above = down;
        above.feet[k] = raised(start.feet[k], FOOT_CLEAR_M);
        keys.push((t + 0.15 * spec.step_s, down));
        keys.push((t + 0.25 * spec.step_s, above));
        keys.push((t + 0.5 * spec.step_s, up));
        keys.push((t + 0.8 * spec.step_s, above));
        keys.push((t + 0.92 * spec.step_s, down));
        t += spec.step_s;
    }
    keys.push((t + 0.4, base));
    play_lifting(&keys, n, fps, sway, 0.2)
}

/// Lunges.
#[derive(Debug, Clone, Copy)]
pub struct LungeSpec {
    /// The leg that steps forward.
    pub side: usize,
    /// Number of lunges.
    pub reps: usize,
    /// Step length, metres.
    pub step_m: f64,
    /// Pelvis drop at the bottom, metres.
    pub drop_m: f64,
    /// Seconds down (and up).
    pub down_s: f64,
    /// Seconds held at the bottom.
    pub hold_s: f64,
    /// Hands on the hips (else hanging).
    pub hands_on_hips: bool,
    /// Idle before.
    pub lead_s: f64,
}

/// Forward lunges with one leg: step out (lift, carry, set down on the new foothold), sink
/// with the back heel up, rise, step back onto the old foothold.
pub fn lunge(start: &Start, n: usize, fps: f64, spec: &LungeSpec, sway: &Sway) -> Vec<Pose> {
    let k = spec.side;
    let b = 1 - k;
    let f = fwd(start.yaw);
    let l = left(start.yaw);
    let mut base = stand(start);
    if spec.hands_on_hips {
        for s in [LEFT, RIGHT] {
            let sg = side_sign(s);
            let target = base.hip(s) + sg * 0.085 * l + V3::new(0.0, 0.07, 0.0);
            base.arms[s] = base.arm_to_world(s, target, V3::new(sg * 1.0, 0.0, -0.5));
        }
    }
    let home = start.feet[k];
    let out_foot = FootPose {
        toe: home.toe + spec.step_m * f,
        ..home
    };
    let with_foot = |p: &Pose, foot: FootPose, fwd_m: f64| {
        let mut q = *p;
        q.feet[k] = foot;
        q.pelvis = base.pelvis + fwd_m * f;
        q
    };
    let lift = with_foot(&base, raised(home, FOOT_CLEAR_M), -0.02);
    let carry = with_foot(&base, raised(out_foot, FOOT_CLEAR_M), 0.15 * spec.step_m);
    let mut landed = with_foot(&base, out_foot, 0.35 * spec.step_m);
    landed.feet[b].pitch = flat_pitch(b) + 0.35;
    let mut low = landed;
    low.pelvis = base.pelvis + 0.45 * spec.step_m * f - V3::new(0.0, spec.drop_m, 0.0);
    low.feet[b].pitch = flat_pitch(b) + 0.8;
    low.spine_bend = 0.05;
    low.knee_out = 0.05;
    let mut keys = vec![(0.0, stand(start)), (spec.lead_s, stand(start))];
    let mut t = spec.lead_s + 0.3;
    keys.push((t, base));
    for _ in 0..spec.reps {
        keys.push((t + 0.2, lift));
        keys.push((t + 0.5, carry));
        keys.push((t + 0.65, landed));
        t += 0.65;
        keys.push((t + spec.down_s, low));
        keys.push((t + spec.down_s + spec.hold_s, low));
        t += 2.0 * spec.down_s + spec.hold_s;
        keys.push((t, landed));
        keys.push((t + 0.15, carry));
        keys.push((t + 0.45, lift));
        keys.push((t + 0.6, base));
        t += 0.8;
        keys.push((t, base));
    }
    keys.push((t + 0.4, stand(start)));
    play_lifting(&keys, n, fps, sway, 0.2)
}
