//! In-place actions on planted feet (or with one foot / both feet leaving the ground and
//! landing again): idle, jump, squat, sit, pick up, wave, kick, punch. Each is a timeline of
//! key poses blended with ease-in/out, plus body sway; the pelvis is always kept within reach of
//! the supporting legs so planted feet stay exactly on their footholds.
use super::locomotion::{Start, GRAVITY_M_S2};
use super::rig::*;
use crate::motion::side::Side;
use rand::Rng;

/// Small standing sway: weight shifts and a little forward/back drift.
#[derive(Debug, Clone, Copy)]
pub struct Sway {
    /// Lateral amplitude, metres.
    pub lateral_m: f64,
    /// Fore-aft amplitude, metres.
    pub fore_m: f64,
    /// Frequency, Hz.
    pub freq_hz: f64,
    /// Phase, rad.
    pub phase: f64,
}

impl Sway {
    /// A random sway of the given scale.
    pub fn sample(rng: &mut impl Rng, scale: f64) -> Sway {
        Sway {
            lateral_m: scale * rng.random_range(0.01..0.035),
            fore_m: scale * rng.random_range(0.003..0.012),
            freq_hz: rng.random_range(0.15..0.4),
            phase: rng.random_range(0.0..std::f64::consts::TAU),
        }
    }
    /// (lateral, forward) offset at time `t`.
    pub fn at(&self, t: f64) -> (f64, f64) {
        let w = std::f64::consts::TAU * self.freq_hz * t + self.phase;
        (self.lateral_m * w.sin(), self.fore_m * (1.7 * w).sin())
    }
    /// Add the sway to a pose (pelvis shift and a matching arm/head drift).
    pub fn apply(&self, p: &mut Pose, t: f64, weight: f64) {
        let (l, f) = self.at(t);
        p.pelvis += weight * (l * left(p.yaw) + f * fwd(p.yaw));
        p.roll += weight * 1.5 * l;
        p.spine_side -= weight * 2.0 * l;
        p.head_yaw += weight * 4.0 * f;
    }
}

/// Keep the pelvis low enough that the given legs reach their feet.
pub fn clamp_reach(p: &mut Pose, legs: &[usize]) {
    for &side in legs {
        p.pelvis.y = p.pelvis.y.min(p.max_pelvis_y_for(side, 0.985));
    }
}

/// Lift an airborne foot until its leg reaches it.
pub fn lift_air_foot(p: &mut Pose, side: usize) {
    for _ in 0..8 {
        let need = p.max_pelvis_y_for(side, 0.985);
        if p.pelvis.y <= need {
            break;
        }
        p.feet[side].toe.y += p.pelvis.y - need + 0.002;
    }
}

/// `n` frames of a key-pose timeline at `fps`, with `weight` of the body sway, pelvis kept low
/// enough for both legs to reach their feet.
pub(crate) fn play(
    keys: &[(f64, Pose)],
    n: usize,
    fps: f64,
    sway: &Sway,
    weight: f64,
) -> Vec<Pose> {
    (0..n)
        .map(|i| {
            let t = i as f64 / fps;
            let mut p = keyframes(keys, t);
            sway.apply(&mut p, t, weight);
            clamp_reach(&mut p, &[LEFT, RIGHT]);
            p
        })
        .collect()
}

/// Interpolate a key-pose timeline with ease-in/out per segment (holds the ends).
pub fn keyframes(keys: &[(f64, Pose)], t: f64) -> Pose {
    if t <= keys[0].0 {
        return keys[0].1;
    }
    for w in keys.windows(2) {
        let (t0, a) = &w[0];
        let (t1, b) = &w[1];
        if t <= *t1 {
            return a.lerp(b, smoothstep((t - t0) / (t1 - t0).max(1e-9)));
        }
    }
    keys.last().unwrap().1
}

/// Standing pose of a start state.
pub fn stand(start: &Start) -> Pose {
    let mut p = Pose::standing(start.feet, start.yaw);
    p.pelvis.x = start.root.x;
    p.pelvis.z = start.root.z;
    p.pelvis.y = p.max_pelvis_y(0.955);
    p
}

/// `n` frames standing with sway (and the head looking around a little).
pub fn idle(start: &Start, n: usize, fps: f64, sway: &Sway, look: f64) -> Vec<Pose> {
    let base = stand(start);
    (0..n)
        .map(|i| {
            let t = i as f64 / fps;
            let mut p = base;
            sway.apply(&mut p, t, 1.0);
            p.head_yaw += look * (0.4 * t + sway.phase).sin();
            let a = 0.04 * (std::f64::consts::TAU * sway.freq_hz * t).sin();
            p.arms = [
                ArmPose::from_angles(LEFT, a, 0.12, 0.25),
                ArmPose::from_angles(RIGHT, -a, 0.12, 0.25),
            ];
            clamp_reach(&mut p, &[LEFT, RIGHT]);
            p
        })
        .collect()
}

/// Jump parameters.
#[derive(Debug, Clone, Copy)]
pub struct JumpSpec {
    /// Number of jumps.
    pub count: usize,
    /// Pelvis rise above take-off height at the apex, metres.
    pub height_m: f64,
    /// Horizontal distance of each jump, metres (0 = in place).
    pub distance_m: f64,
    /// Countermovement depth, metres.
    pub crouch_m: f64,
    /// Idle time before the first jump, s.
    pub lead_s: f64,
}

/// Jumps: countermovement, push-off onto the toes, ballistic flight, landing on the toes and
/// absorbing. Returns the poses and the state after the last landing.
// Over 120 lines: the jump's phases (countermovement, push-off, flight, landing, absorbing)
// advance one shared state frame by frame; split like `locomote`, with the corpus check.
pub fn jump(start: &Start, n: usize, fps: f64, spec: &JumpSpec) -> (Vec<Pose>, Start) {
    let mut out: Vec<Pose> = Vec::with_capacity(n);
    let mut st = *start;
    let mut t_cur = spec.lead_s;
    let base0 = stand(start);
    let v0 = (2.0 * GRAVITY_M_S2 * spec.height_m).sqrt();
    let tau = 2.0 * v0 / GRAVITY_M_S2;
    let (t_crouch, t_push, t_abs, t_rec) = (0.45, 0.26, 0.3, 0.45);
    let heel = 1.05;
    // Timeline of jumps (start time, start state).
    let mut jumps = Vec::new();
    for _ in 0..spec.count {
        jumps.push((t_cur, st));
        let d = spec.distance_m * fwd(st.yaw);
        st = Start {
            root: st.root + d,
            yaw: st.yaw,
            feet: [moved(st.feet[0], d), moved(st.feet[1], d)],
        };
        t_cur += t_crouch + t_push + tau + t_abs + t_rec;
    }
    for i in 0..n {
        let t = i as f64 / fps;
        // The jump this frame belongs to (the last one started).
        let Some(&(t0, s0)) = jumps.iter().rev().find(|(t0, _)| t >= *t0) else {
            let mut p = base0;
            clamp_reach(&mut p, &[LEFT, RIGHT]);
            out.push(p);
            continue;
        };
        let stand0 = stand(&s0);
        let f = fwd(s0.yaw);
        let d = spec.distance_m;
        let landing = Start {
            root: s0.root + d * f,
            yaw: s0.yaw,
            feet: [moved(s0.feet[0], d * f), moved(s0.feet[1], d * f)],
        };
        let stand1 = stand(&landing);
        let y_stand = stand0.pelvis.y;
        let y_low = y_stand - spec.crouch_m;
        // Take-off height: legs nearly straight with the heels up.
        let mut toes = stand0;
        toes.feet[0].pitch = heel;
        toes.feet[1].pitch = heel;
        toes.pelvis += 0.1 * d * f;
        let y_to = toes.max_pelvis_y(0.975);
        let (a1, a2, a3) = (
            t0 + t_crouch,
            t0 + t_crouch + t_push,
            t0 + t_crouch + t_push + tau,
        );
        let a4 = a3 + t_abs;
        let vx = 0.8 * d / tau;
        let mut p = stand0;
        let (x, y, bend, arm_flex, elbow);
        if t < a1 {
            let u = smoothstep((t - t0) / t_crouch);
            x = -0.06 * u;
            y = lerp(y_stand, y_low, u);
            bend = 0.55 * u;
            arm_flex = -0.6 * u;
            elbow = 0.25;
        } else if t < a2 {
            let u = (t - a1) / t_push;
            x = hermite(-0.06, 0.0, 0.1 * d, vx, t_push, u);
            y = hermite(y_low, 0.0, y_to, v0, t_push, u);
            bend = 0.55 * (1.0 - smoothstep(u));
            arm_flex = lerp(-0.6, 1.5, smoothstep(u));
            elbow = 0.25;
            let h = smoothstep((u - 0.3) / 0.7);
            for s in [LEFT, RIGHT] {
                p.feet[s].pitch = lerp(flat_pitch(s), heel, h);
            }
        } else if t < a3 {
            let s = t - a2;
            let u = s / tau;
            x = 0.1 * d + vx * s;
            y = y_to + v0 * s - 0.5 * GRAVITY_M_S2 * s * s;
            bend = 0.15 * (std::f64::consts::PI * u).sin();
            arm_flex = lerp(1.5, 0.6, smoothstep(u));
            elbow = 0.3;
            for side in [LEFT, RIGHT] {
                let a = s0.feet[side].toe;
                let b = landing.feet[side].toe;
                let xz = a.lerp(&b, smoothstep(u));
                let lift = 0.9 * (y - y_to) + 0.12 * (std::f64::consts::PI * u).sin();
                p.feet[side] = FootPose {
                    toe: V3::new(xz.x, lift.max(0.0), xz.z),
                    yaw: s0.feet[side].yaw,
                    pitch: lerp(heel, 0.75, u),
                };
            }
        } else if t < a4 {
            let u = (t - a3) / t_abs;
            x = hermite(0.9 * d, vx, d, 0.0, t_abs, u);
            y = hermite(y_to, -v0, y_stand - 0.8 * spec.crouch_m, 0.0, t_abs, u);
            bend = 0.45 * smoothstep(u * 2.0);
            arm_flex = lerp(0.6, 0.5, u);
            elbow = 0.5;
            p = stand1;
            for s in [LEFT, RIGHT] {
                p.feet[s].pitch = lerp(0.75, flat_pitch(s), smoothstep(u * 2.5));
            }
        } else {
            let u = smoothstep((t - a4) / t_rec);
            x = d;
            y = lerp(y_stand - 0.8 * spec.crouch_m, stand1.pelvis.y, u);
            bend = 0.45 * (1.0 - u);
            arm_flex = 0.5 * (1.0 - u);
            elbow = lerp(0.5, 0.25, u);
            p = stand1;
        }
        p.pelvis = s0.root + x * f + V3::new(0.0, y, 0.0);
        p.spine_bend = bend;
        p.pitch = 0.4 * bend;
        p.head_pitch = -0.7 * bend;
        p.knee_out = 0.25;
        for s in [LEFT, RIGHT] {
            p.arms[s] = ArmPose::from_angles(s, arm_flex, 0.2, elbow);
        }
        let airborne = t >= a2 && t < a3;
        if airborne {
            lift_air_foot(&mut p, LEFT);
            lift_air_foot(&mut p, RIGHT);
        } else {
            clamp_reach(&mut p, &[LEFT, RIGHT]);
        }
        out.push(p);
    }
    (out, st)
}

fn moved(f: FootPose, d: V3) -> FootPose {
    FootPose {
        toe: f.toe + V3::new(d.x, 0.0, d.z),
        ..f
    }
}

/// Cubic Hermite from (p0, v0) to (p1, v1) over `dur` seconds, at fraction `u`.
pub fn hermite(p0: f64, v0: f64, p1: f64, v1: f64, dur: f64, u: f64) -> f64 {
    let u = u.clamp(0.0, 1.0);
    let (u2, u3) = (u * u, u * u * u);
    (2.0 * u3 - 3.0 * u2 + 1.0) * p0
        + (u3 - 2.0 * u2 + u) * dur * v0
        + (-2.0 * u3 + 3.0 * u2) * p1
        + (u3 - u2) * dur * v1
}

/// Arms of a pose, both from angles.
pub(crate) fn arms(flex: f64, abd: f64, elbow: f64) -> [ArmPose; 2] {
    [
        ArmPose::from_angles(LEFT, flex, abd, elbow),
        ArmPose::from_angles(RIGHT, flex, abd, elbow),
    ]
}

/// Squat parameters.
#[derive(Debug, Clone, Copy)]
pub struct SquatSpec {
    /// Repetitions.
    pub reps: usize,
    /// Pelvis drop, metres (0.2 half squat .. 0.45 deep).
    pub depth_m: f64,
    /// Seconds down (and up).
    pub down_s: f64,
    /// Seconds held at the bottom.
    pub hold_s: f64,
    /// Arms: 0 straight forward, 1 hands on hips, 2 hands behind the head.
    pub arms: u8,
    /// Idle before the first rep.
    pub lead_s: f64,
}

/// Squats on planted feet.
pub fn squat(start: &Start, n: usize, fps: f64, spec: &SquatSpec, sway: &Sway) -> Vec<Pose> {
    let up = stand(start);
    let mut down = up;
    let f = fwd(start.yaw);
    down.pelvis.y -= spec.depth_m;
    down.pelvis -= 0.45 * spec.depth_m * f;
    down.spine_bend = 1.1 * spec.depth_m + 0.1;
    down.pitch = 0.8 * spec.depth_m;
    down.head_pitch = -0.8 * (down.spine_bend + down.pitch);
    down.knee_out = 0.45;
    let (uarm, darm) = match spec.arms {
        0 => (arms(0.0, 0.12, 0.25), arms(1.45, 0.1, 0.05)),
        1 => (arms(-0.2, 0.65, 1.9), arms(-0.2, 0.65, 1.9)),
        _ => (arms(1.2, 1.3, 2.6), arms(1.2, 1.3, 2.6)),
    };
    let mut up_a = up;
    up_a.arms = darm;
    down.arms = darm;
    let mut keys = vec![(0.0, up), (spec.lead_s, up)];
    let mut t = spec.lead_s + 0.4;
    keys.push((t, up_a));
    for _ in 0..spec.reps {
        keys.push((t + spec.down_s, down));
        keys.push((t + spec.down_s + spec.hold_s, down));
        t += 2.0 * spec.down_s + spec.hold_s;
        keys.push((t, up_a));
        t += 0.15;
        keys.push((t, up_a));
    }
    let mut end = up;
    end.arms = uarm;
    keys.push((t + 0.5, end));
    play(&keys, n, fps, sway, 0.5)
}

/// Sitting down on an (invisible) seat behind the figure and optionally standing up again.
#[derive(Debug, Clone, Copy)]
pub struct SitSpec {
    /// Pelvis height when seated, metres.
    pub seat_pelvis_m: f64,
    /// How far behind the feet the pelvis ends, metres.
    pub back_m: f64,
    /// Duration of sitting down (and of standing up), s.
    pub move_s: f64,
    /// Seconds seated (ignored when not standing up).
    pub seated_s: f64,
    /// Stand up again.
    pub stand_up: bool,
    /// Idle before.
    pub lead_s: f64,
}

/// Sit down (and up).
pub fn sit(start: &Start, n: usize, fps: f64, spec: &SitSpec, sway: &Sway) -> Vec<Pose> {
    let up = stand(start);
    let f = fwd(start.yaw);
    let mut mid = up;
    mid.pelvis.y = lerp(up.pelvis.y, spec.seat_pelvis_m, 0.55);
    mid.pelvis -= 0.45 * spec.back_m * f;
    mid.spine_bend = 0.75;
    mid.pitch = 0.35;
    mid.head_pitch = -0.6;
    mid.knee_out = 0.3;
    mid.arms = arms(0.7, 0.15, 0.3);
    let mut seat = up;
    seat.pelvis.y = spec.seat_pelvis_m;
    seat.pelvis -= spec.back_m * f;
    seat.spine_bend = 0.12;
    seat.pitch = -0.05;
    seat.knee_out = 0.25;
    seat.arms = arms(0.65, 0.1, 0.55);
    let t0 = spec.lead_s;
    let t1 = t0 + spec.move_s;
    let mut keys = vec![
        (0.0, up),
        (t0, up),
        (t0 + 0.55 * spec.move_s, mid),
        (t1, seat),
    ];
    if spec.stand_up {
        let t2 = t1 + spec.seated_s;
        keys.push((t2, seat));
        keys.push((t2 + 0.45 * spec.move_s, mid));
        keys.push((t2 + spec.move_s, up));
    }
    play(&keys, n, fps, sway, 0.3)
}

/// Crouch and pick something up from the floor in front.
#[derive(Debug, Clone, Copy)]
pub struct PickSpec {
    /// Hand(s) used.
    pub hands: Side,
    /// Object distance in front of the feet, metres.
    pub dist_m: f64,
    /// Object height (where the wrist grabs), metres.
    pub height_m: f64,
    /// Crouch depth (pelvis drop), metres.
    pub depth_m: f64,
    /// Seconds to reach down (and up).
    pub move_s: f64,
    /// Idle before.
    pub lead_s: f64,
    /// Put it down again at the end.
    pub put_back: bool,
}

/// Pick up.
pub fn pick_up(start: &Start, n: usize, fps: f64, spec: &PickSpec, sway: &Sway) -> Vec<Pose> {
    let up = stand(start);
    let f = fwd(start.yaw);
    let l = left(start.yaw);
    let lat = match spec.hands {
        Side::Left => 0.12,
        Side::Right => -0.12,
        Side::Both => 0.0,
    };
    let obj = start.root + (0.15 + spec.dist_m) * f + lat * l + V3::new(0.0, spec.height_m, 0.0);
    let mut down = up;
    down.pelvis.y -= spec.depth_m;
    down.pelvis -= 0.3 * spec.depth_m * f;
    down.pitch = 0.35;
    down.spine_bend = 0.95;
    down.head_pitch = -0.5;
    down.knee_out = 0.4;
    down.spine_side = -0.5 * lat;
    down.arms = arms(0.6, 0.15, 0.2);
    for s in spec.hands.indices().iter().copied() {
        let off = if spec.hands == Side::Both {
            side_sign(s) * 0.13 * l
        } else {
            V3::zeros()
        };
        down.arms[s] = down.arm_to_world(s, obj + off, V3::new(side_sign(s) * 0.2, 0.0, -1.0));
    }
    let mut hold = up;
    hold.spine_bend = 0.05;
    for s in spec.hands.indices().iter().copied() {
        hold.arms[s] = ArmPose::from_angles(s, 0.55, 0.05, 1.25);
        if spec.hands == Side::Both {
            hold.arms[s] = ArmPose::from_angles(s, 0.65, -0.05, 1.1);
        }
    }
    let mut mid = down.lerp(&up, 0.5);
    mid.spine_bend = 0.7;
    let t0 = spec.lead_s;
    let t1 = t0 + spec.move_s;
    let mut keys = vec![(0.0, up), (t0, up), (t1, down), (t1 + 0.35, down)];
    let t2 = t1 + 0.35 + spec.move_s;
    let mut hm = mid;
    hm.arms = hold.arms;
    keys.push((t1 + 0.35 + 0.5 * spec.move_s, hm));
    keys.push((t2, hold));
    if spec.put_back {
        keys.push((t2 + 0.6, hold));
        keys.push((t2 + 0.6 + spec.move_s, down));
        keys.push((t2 + 0.95 + spec.move_s, down));
        keys.push((t2 + 0.95 + 2.0 * spec.move_s, up));
    }
    play(&keys, n, fps, sway, 0.4)
}

/// Waving.
#[derive(Debug, Clone, Copy)]
pub struct WaveSpec {
    /// Hand(s).
    pub hands: Side,
    /// Hand above the head (else at shoulder/face height).
    pub high: bool,
    /// Wave frequency, Hz.
    pub freq_hz: f64,
    /// Waving duration, s.
    pub dur_s: f64,
    /// Idle before.
    pub lead_s: f64,
}

/// Wave with one or both hands.
pub fn wave(start: &Start, n: usize, fps: f64, spec: &WaveSpec, sway: &Sway) -> Vec<Pose> {
    let base = stand(start);
    let (t0, t1) = (spec.lead_s, spec.lead_s + spec.dur_s);
    (0..n)
        .map(|i| {
            let t = i as f64 / fps;
            let mut p = base;
            sway.apply(&mut p, t, 1.0);
            let w = smoothstep((t - t0) / 0.5) * (1.0 - smoothstep((t - t1) / 0.5));
            for s in spec.hands.indices().iter().copied() {
                let sg = side_sign(s);
                let (flex, abd) = if spec.high { (2.5, 0.45) } else { (1.1, 0.75) };
                let up = ArmPose::from_angles(s, flex, abd, 0.0);
                let e = up.wrist * (bone(j::ELBOW[s]) / (bone(j::ELBOW[s]) + bone(j::WRIST[s])));
                let a = 0.25 + 0.5 * (std::f64::consts::TAU * spec.freq_hz * (t - t0)).sin();
                let fore = V3::new(sg * a.sin(), a.cos(), 0.3).normalize();
                let wave_arm = ArmPose {
                    wrist: e + bone(j::WRIST[s]) * fore,
                    pole: e + V3::new(sg * 0.05, -0.05, -0.1),
                };
                p.arms[s] = ArmPose::rest(s).lerp(&wave_arm, w);
                p.head_yaw += 0.15 * sg * w;
            }
            clamp_reach(&mut p, &[LEFT, RIGHT]);
            p
        })
        .collect()
}

/// Kicking.
#[derive(Debug, Clone, Copy)]
pub struct KickSpec {
    /// Kicking leg.
    pub side: usize,
    /// Number of kicks.
    pub count: usize,
    /// Leg elevation at full extension, rad below horizontal (small = high kick).
    pub depression: f64,
    /// Extension time, s.
    pub snap_s: f64,
    /// Idle before.
    pub lead_s: f64,
}

/// Front kicks with one leg: weight shift onto the other foot, chamber, extend, retract,
/// set the foot down on its old foothold, shift back.
pub fn kick(start: &Start, n: usize, fps: f64, spec: &KickSpec, sway: &Sway) -> Vec<Pose> {
    let k = spec.side;
    let sup = 1 - k;
    let base = stand(start);
    let f = fwd(start.yaw);
    let l = left(start.yaw);
    let sup_ankle = start.feet[sup].ankle(sup);
    let mut shift = base;
    let target = V3::new(sup_ankle.x, 0.0, sup_ankle.z);
    let lat = (target - V3::new(base.pelvis.x, 0.0, base.pelvis.z)).dot(&l);
    shift.pelvis += 0.8 * lat * l;
    shift.roll = -side_sign(sup) * 0.05;
    shift.spine_side = -0.5 * shift.roll;
    shift.pelvis.y = shift.max_pelvis_y_for(sup, 0.955);
    let leg = 0.985 * (bone(j::KNEE[k]) + bone(j::ANKLE[k]));
    let hip = shift.hip(k);
    let mut chamber = shift;
    chamber.feet[k] = FootPose {
        toe: hip + 0.28 * f - V3::new(0.0, 0.45, 0.0),
        yaw: start.yaw,
        pitch: 0.6,
    };
    chamber.arms = [
        ArmPose::from_angles(LEFT, 0.3 * side_sign(k), 0.35, 1.2),
        ArmPose::from_angles(RIGHT, -0.3 * side_sign(k), 0.35, 1.2),
    ];
    let mut ext = chamber;
    ext.pelvis -= 0.04 * f;
    ext.spine_bend = -0.18;
    let dir = spec.depression.cos() * f - V3::new(0.0, spec.depression.sin(), 0.0);
    let ankle = hip - 0.04 * f + 0.93 * leg * dir;
    let fp = FootPose {
        toe: V3::zeros(),
        yaw: start.yaw,
        pitch: spec.depression - 0.6,
    };
    ext.feet[k] = FootPose {
        toe: ankle + bone(j::TOE[k]) * fp.dir(),
        ..fp
    };
    let mut above = shift;
    above.feet[k].toe.y = 0.07;
    above.feet[k].pitch = flat_pitch(k) + 0.1;
    let mut keys = vec![(0.0, base), (spec.lead_s, base), (spec.lead_s + 0.4, shift)];
    let mut t = spec.lead_s + 0.4;
    for _ in 0..spec.count {
        keys.push((t + 0.3, chamber));
        keys.push((t + 0.3 + spec.snap_s, ext));
        keys.push((t + 0.45 + spec.snap_s, ext));
        keys.push((t + 0.7 + spec.snap_s, chamber));
        t += 0.7 + spec.snap_s;
    }
    keys.push((t + 0.3, above));
    keys.push((t + 0.45, shift));
    keys.push((t + 0.85, base));
    (0..n)
        .map(|i| {
            let t = i as f64 / fps;
            let mut p = keyframes(&keys, t);
            sway.apply(&mut p, t, 0.3);
            let air = p.feet[k].toe.y > 1e-6;
            if air {
                clamp_reach(&mut p, &[sup]);
                lift_air_foot(&mut p, k);
            } else {
                clamp_reach(&mut p, &[LEFT, RIGHT]);
            }
            p
        })
        .collect()
}

/// Punching.
#[derive(Debug, Clone)]
pub struct PunchSpec {
    /// The hand of each punch in order.
    pub pattern: Vec<usize>,
    /// Extension time, s.
    pub snap_s: f64,
    /// Pause between punches, s.
    pub gap_s: f64,
    /// Idle before.
    pub lead_s: f64,
}

/// Punches from a guard, the chest turning into each one.
pub fn punch(start: &Start, n: usize, fps: f64, spec: &PunchSpec, sway: &Sway) -> Vec<Pose> {
    let base = stand(start);
    let mut guard = base;
    guard.pelvis.y -= 0.04;
    guard.knee_out = 0.3;
    let guard_arm = |s: usize| ArmPose {
        wrist: V3::new(-side_sign(s) * 0.12, 0.05, 0.26),
        pole: V3::new(side_sign(s) * 0.3, -0.6, -0.2),
    };
    guard.arms = [guard_arm(LEFT), guard_arm(RIGHT)];
    let mut keys = vec![(0.0, base), (spec.lead_s, base), (spec.lead_s + 0.4, guard)];
    let mut t = spec.lead_s + 0.4;
    for &s in &spec.pattern {
        let mut hit = guard;
        hit.arms[s] = ArmPose {
            wrist: V3::new(-side_sign(s) * 0.12, 0.02, 0.55),
            pole: V3::new(side_sign(s) * 0.5, -0.5, 0.0),
        };
        hit.spine_twist = -side_sign(s) * 0.35;
        hit.yaw += -side_sign(s) * 0.08;
        hit.head_yaw = side_sign(s) * 0.3;
        keys.push((t + spec.snap_s, hit));
        keys.push((t + spec.snap_s + 0.05, hit));
        keys.push((t + spec.snap_s + 0.25, guard));
        t += spec.snap_s + 0.25 + spec.gap_s;
        keys.push((t, guard));
    }
    keys.push((t + 0.5, base));
    play(&keys, n, fps, sway, 0.4)
}
