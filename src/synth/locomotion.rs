//! Stepping locomotion: a root trajectory from velocity commands, a footstep plan on it
//! (Raibert-style: each foot lands where its hip will be at mid-stance, so a planted foot never
//! moves), swing arcs between footholds, pelvis height from the legs' reach (ballistic in
//! flight phases), pelvis sway/rotation and counter-swinging arms. Covers walking in any
//! direction, turning, circles, jogging, running, turning in place and stepping over.
use super::rig::*;

/// Gravity, m/s^2 (flight phases are ballistic).
pub const GRAVITY_M_S2: f64 = 9.81;

/// Where a segment starts (or ended): the body's root on the ground, its heading, its feet.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Start {
    /// Pelvis x/z (y ignored), metres.
    pub root: V3,
    /// Heading, rad.
    pub yaw: f64,
    /// Planted feet.
    pub feet: [FootPose; 2],
}

impl Start {
    /// Standing at `root` facing `yaw` with feet `width_m` from the centre line.
    pub fn neutral(root: V3, yaw: f64, width_m: f64, toe_out: f64) -> Start {
        Start {
            root,
            yaw,
            feet: [
                neutral_foot(LEFT, root, yaw, width_m, toe_out),
                neutral_foot(RIGHT, root, yaw, width_m, toe_out),
            ],
        }
    }
}

/// Gait shape.
#[derive(Debug, Clone, Copy)]
pub struct Gait {
    /// Duration of one full cycle (two steps), s.
    pub cycle_s: f64,
    /// Fraction of the cycle a foot is planted (walk ~0.6, run ~0.35: flight when < 0.5).
    pub duty: f64,
    /// Lateral distance of each ankle from the path, metres.
    pub width_m: f64,
    /// Outward yaw of the feet, rad.
    pub toe_out: f64,
    /// Swing height of the toe, metres.
    pub clearance_m: f64,
    /// Heel raise before lift-off, rad.
    pub heel_raise: f64,
    /// Side-to-side pelvis sway toward the stance foot, metres.
    pub sway_m: f64,
    /// Pelvis rotation amplitude, rad.
    pub pelvis_rot: f64,
    /// Arm flexion per metre of fore-aft foot separation (counter-swing), rad/m.
    pub arm_swing: f64,
    /// Elbow flexion while moving, rad.
    pub elbow: f64,
    /// Forward trunk lean while moving, rad (negative leans back).
    pub lean: f64,
    /// Foot that steps first.
    pub lead: usize,
    /// Swing feet along arcs around the root instead of straight lines (turning in place:
    /// keeps the swinging foot clear of the planted one).
    pub arc_swing: bool,
}

impl Gait {
    /// A walking gait (cadence from speed as in human walking: ~1.0-1.2 s cycles).
    pub fn walk(cycle_s: f64, lead: usize) -> Gait {
        Gait {
            cycle_s,
            duty: 0.62,
            width_m: 0.095,
            toe_out: 0.14,
            clearance_m: 0.10,
            heel_raise: 0.35,
            sway_m: 0.025,
            pelvis_rot: 0.07,
            arm_swing: 0.55,
            elbow: 0.3,
            lean: 0.04,
            lead,
            arc_swing: false,
        }
    }
    /// A running gait with flight phases.
    pub fn run(cycle_s: f64, duty: f64, lead: usize) -> Gait {
        Gait {
            cycle_s,
            duty,
            width_m: 0.075,
            toe_out: 0.08,
            clearance_m: 0.20,
            heel_raise: 0.5,
            sway_m: 0.01,
            pelvis_rot: 0.10,
            arm_swing: 0.7,
            elbow: 1.45,
            lean: 0.15,
            lead,
            arc_swing: false,
        }
    }
}

/// Per-frame velocity command in the body frame.
#[derive(Debug, Clone, Default)]
pub struct Command {
    /// Forward speed, m/s.
    pub v_fwd: Vec<f64>,
    /// Leftward speed, m/s.
    pub v_left: Vec<f64>,
    /// Yaw rate, rad/s (positive turns left).
    pub omega: Vec<f64>,
}

impl Command {
    /// A command of `n` frames from a function of time.
    pub fn from_fn(n: usize, fps: f64, f: impl Fn(f64) -> (f64, f64, f64)) -> Command {
        let mut c = Command::default();
        for i in 0..n {
            let (a, b, w) = f(i as f64 / fps);
            c.v_fwd.push(a);
            c.v_left.push(b);
            c.omega.push(w);
        }
        c
    }
}

/// A bar to step over: a vertical plane through `at` facing `normal`, `height_m` tall.
#[derive(Debug, Clone, Copy)]
pub struct Obstacle {
    /// A point on the bar's line on the ground.
    pub at: V3,
    /// Travel direction across it.
    pub normal: V3,
    /// Height of the bar, metres.
    pub height_m: f64,
}

/// What [`locomote`] made.
#[derive(Debug, Clone)]
pub struct Locomotion {
    /// One pose per frame.
    pub poses: Vec<Pose>,
    /// Foot touch-downs inside the clip.
    pub steps: usize,
    /// The state at the last frame (feet planted there only if stepping stopped in time).
    pub end: Start,
    /// Total yaw change, rad.
    pub turned: f64,
    /// Distance travelled by the root, metres.
    pub distance_m: f64,
}

#[derive(Debug, Clone, Copy)]
struct Stance {
    on: f64,
    off: f64,
    foot: FootPose,
}

/// Root path sampled per frame (extended past the clip so late footholds can be planned).
struct Path {
    pos: Vec<V3>,
    yaw: Vec<f64>,
    fps: f64,
}

impl Path {
    fn at(&self, t: f64) -> (V3, f64) {
        let x = (t * self.fps).clamp(0.0, (self.pos.len() - 1) as f64);
        let i = (x.floor() as usize).min(self.pos.len() - 2);
        let w = x - i as f64;
        (
            self.pos[i].lerp(&self.pos[i + 1], w),
            lerp(self.yaw[i], self.yaw[i + 1], w),
        )
    }
}

/// Generate `n` frames of stepping locomotion from `start`. Steps start at `t_start_s` (first
/// lift-off of the lead foot) and no foot lifts off after `t_stop_s`.
// Over 120 lines: one pass through the gait's phases (root path, footstep plan, envelope,
// support intervals, poses, pelvis height) that share the per-frame arrays they fill; the
// corpus it makes is fingerprinted bit for bit (models/default/reproduce.sha256), so a split
// waits for a change that reruns that check.
#[allow(clippy::too_many_arguments)] // the gait's inputs, each a number the families draw
pub fn locomote(
    start: &Start,
    n: usize,
    fps: f64,
    cmd: &Command,
    gait: &Gait,
    t_start_s: f64,
    t_stop_s: f64,
    obstacle: Option<&Obstacle>,
) -> Locomotion {
    let dt = 1.0 / fps;
    let tc = gait.cycle_s;
    let beta = gait.duty;
    // Root path: integrate the command, holding its last value past the clip.
    let m = n + (3.0 * fps) as usize;
    let mut pos = vec![V3::new(start.root.x, 0.0, start.root.z)];
    let mut yaw = vec![start.yaw];
    for k in 0..m - 1 {
        let c = k.min(n - 1);
        let w = cmd.omega[c];
        let ym = yaw[k] + 0.5 * w * dt;
        let v = cmd.v_fwd[c] * fwd(ym) + cmd.v_left[c] * left(ym);
        pos.push(pos[k] + v * dt);
        yaw.push(yaw[k] + w * dt);
    }
    let path = Path { pos, yaw, fps };

    // Footstep plan.
    let mut stances: [Vec<Stance>; 2] = [Vec::new(), Vec::new()];
    for side in [LEFT, RIGHT] {
        let o = if side == gait.lead { 0.0 } else { 0.5 };
        let mut list = vec![Stance {
            on: f64::NEG_INFINITY,
            off: f64::INFINITY,
            foot: start.feet[side],
        }];
        let mut k = 0usize;
        loop {
            let lo = t_start_s + (k as f64 + o) * tc;
            if lo > t_stop_s || lo > (m as f64 - 1.0) * dt - tc {
                break;
            }
            list.last_mut().unwrap().off = lo;
            let td = lo + (1.0 - beta) * tc;
            let (root, y) = path.at(td + 0.5 * beta * tc);
            let foot = neutral_foot(side, root, y, gait.width_m, gait.toe_out);
            list.push(Stance {
                on: td,
                off: f64::INFINITY,
                foot,
            });
            k += 1;
        }
        stances[side] = list;
    }

    let flat = [flat_pitch(LEFT), flat_pitch(RIGHT)];
    let foot_at = |side: usize, t: f64| -> (FootPose, bool) {
        let list = &stances[side];
        for (k, s) in list.iter().enumerate() {
            if t >= s.on && t <= s.off {
                let mut f = s.foot;
                if s.off.is_finite() {
                    let win = 0.35 * beta * tc;
                    f.pitch = flat[side] + gait.heel_raise * smoothstep(1.0 - (s.off - t) / win);
                }
                return (f, true);
            }
            if k + 1 < list.len() && t > s.off && t < list[k + 1].on {
                let nx = &list[k + 1];
                let u = (t - s.off) / (nx.on - s.off);
                let a = s.foot;
                let b = nx.foot;
                let h = smoothstep((u - 0.07) / 0.86);
                let mut clear = gait.clearance_m;
                if let Some(ob) = obstacle {
                    let da = (a.toe - ob.at).dot(&ob.normal);
                    let db = (b.toe - ob.at).dot(&ob.normal);
                    if da < 0.15 && db > -0.15 {
                        clear = clear.max(ob.height_m + 0.15);
                    }
                }
                let bump = (4.0 * u * (1.0 - u)).max(0.0).powf(0.6);
                let xz = if gait.arc_swing {
                    // Polar interpolation about the root.
                    let (c, _) = path.at(t);
                    let (ra, rb) = (a.toe - c, b.toe - c);
                    let (aa, ab) = (ra.x.atan2(ra.z), rb.x.atan2(rb.z));
                    let ang = lerp_angle(aa, ab, h);
                    let r = lerp(ra.xz().norm(), rb.xz().norm(), h);
                    c + V3::new(r * ang.sin(), 0.0, r * ang.cos())
                } else {
                    a.toe.lerp(&b.toe, h)
                };
                let f = FootPose {
                    toe: V3::new(xz.x, clear * bump, xz.z),
                    yaw: lerp_angle(a.yaw, b.yaw, h),
                    pitch: lerp(
                        flat[side] + gait.heel_raise,
                        flat[side],
                        smoothstep(u * 1.3),
                    ) - 0.15 * (std::f64::consts::PI * u).sin().powi(2),
                };
                return (f, false);
            }
        }
        (list.last().unwrap().foot, true)
    };

    // Moving envelope: ramps in over the first step, out after stepping stops.
    let last_on = stances
        .iter()
        .filter_map(|l| l.last().map(|s| s.on))
        .fold(f64::NEG_INFINITY, f64::max);
    let env = |t: f64| -> f64 {
        let a = smoothstep((t - t_start_s + 0.3 * tc) / (0.6 * tc));
        let b = if last_on.is_finite() {
            1.0 - smoothstep((t - last_on) / (0.5 * tc))
        } else {
            1.0
        };
        a * b
    };

    let flight = beta < 0.5;
    let standing = Pose::standing(start.feet, start.yaw);
    let stand_y = standing.pelvis.y;
    // Merged support intervals for the ballistic pattern.
    let mut support: Vec<(f64, f64)> = Vec::new();
    if flight {
        let mut iv: Vec<(f64, f64)> = stances.iter().flatten().map(|s| (s.on, s.off)).collect();
        iv.sort_by(|a, b| a.0.partial_cmp(&b.0).unwrap());
        for (a, b) in iv {
            match support.last_mut() {
                Some(last) if a <= last.1 => last.1 = last.1.max(b),
                _ => support.push((a, b)),
            }
        }
    }
    let ballistic = |t: f64| -> f64 {
        let t_st = beta * tc;
        let tau = (0.5 - beta) * tc;
        let d = GRAVITY_M_S2 * tau * t_st / (2.0 * std::f64::consts::PI);
        for (i, &(a, b)) in support.iter().enumerate() {
            if t >= a && t <= b {
                let (a, len) = if a.is_finite() {
                    (a, b - a)
                } else {
                    (b - t_st, t_st)
                };
                let u = ((t - a) / len).clamp(0.0, 1.0);
                if !b.is_finite() {
                    return -d * (std::f64::consts::PI * u.min(0.5)).sin();
                }
                return -d * (std::f64::consts::PI * u).sin();
            }
            if i + 1 < support.len() && t > b && t < support[i + 1].0 {
                let s = t - b;
                let f = support[i + 1].0 - b;
                return GRAVITY_M_S2 * f / 2.0 * s - 0.5 * GRAVITY_M_S2 * s * s;
            }
        }
        0.0
    };

    // First pass: poses with the desired pelvis height; record the reach limit.
    let mut poses = Vec::with_capacity(n);
    let mut y_des = Vec::with_capacity(n);
    let mut y_max = Vec::with_capacity(n);
    let mut steps = 0;
    let s_lead = side_sign(gait.lead);
    for i in 0..n {
        let t = i as f64 * dt;
        let (root, heading) = path.at(t);
        let e = env(t);
        let phase = (t - t_start_s) / tc;
        let two_pi = std::f64::consts::TAU;
        let (fl, _) = foot_at(LEFT, t);
        let (fr, _) = foot_at(RIGHT, t);
        let mut pose = standing;
        pose.feet = [fl, fr];
        let sway = -s_lead * gait.sway_m * e * (two_pi * phase).sin();
        pose.pelvis = root + sway * left(heading);
        let speed = (cmd.v_fwd[i].powi(2) + cmd.v_left[i].powi(2)).sqrt();
        let rot = s_lead * gait.pelvis_rot * e * (two_pi * phase).cos() * (0.3 + speed).min(1.0);
        pose.yaw = heading + rot;
        pose.spine_twist = -1.6 * rot;
        pose.pitch = 0.5 * gait.lean * e * cmd.v_fwd[i].signum().clamp(-0.5, 1.0);
        pose.spine_bend = 0.5 * gait.lean * e * cmd.v_fwd[i].signum().clamp(-0.5, 1.0);
        pose.head_pitch = -0.8 * (pose.pitch + pose.spine_bend);
        // Put the pelvis behind the midpoint of the feet by what standing needs.
        let base = if flight {
            stand_y - 0.02 * e + e * ballistic(t)
        } else {
            stand_y + 0.01 - 0.01 * e
        };
        pose.pelvis.y = base;
        y_des.push(base);
        y_max.push(pose.max_pelvis_y(0.985));
        // Arms counter-swing: each arm follows the opposite foot.
        let rel = |f: &FootPose| (f.toe - pose.pelvis).dot(&fwd(heading));
        let sep = rel(&fr) - rel(&fl);
        for side in [LEFT, RIGHT] {
            let sgn = if side == LEFT { 1.0 } else { -1.0 };
            let flex = (sgn * gait.arm_swing * sep * e.max(0.2)).clamp(-0.8, 0.9);
            let elbow = lerp(0.25, gait.elbow, e) + 0.3 * flex.max(0.0);
            pose.arms[side] = ArmPose::from_angles(side, flex, 0.12, elbow);
        }
        poses.push(pose);
    }
    for list in &stances {
        steps += list
            .iter()
            .filter(|s| s.on >= 0.0 && s.on < n as f64 * dt)
            .count();
    }

    // Pelvis height, never above the reach limit. Flight gaits keep their ballistic shape by
    // lowering it by a cycle-smoothed offset; walking follows the limit with a short smoothing,
    // which gives the natural dip at double support.
    let excess: Vec<f64> = (0..n).map(|i| (y_des[i] - y_max[i]).max(0.0)).collect();
    if flight {
        let w = ((tc * fps) as usize / 2).max(2);
        let slide_max: Vec<f64> = (0..n)
            .map(|i| {
                excess[i.saturating_sub(w)..(i + w + 1).min(n)]
                    .iter()
                    .cloned()
                    .fold(0.0, f64::max)
            })
            .collect();
        let smooth: Vec<f64> = (0..n)
            .map(|i| {
                let s = &slide_max[i.saturating_sub(w)..(i + w + 1).min(n)];
                s.iter().sum::<f64>() / s.len() as f64
            })
            .collect();
        for i in 0..n {
            poses[i].pelvis.y = (y_des[i] - smooth[i].max(excess[i])).min(y_max[i]);
        }
    } else {
        let mut y: Vec<f64> = (0..n).map(|i| y_des[i].min(y_max[i])).collect();
        for _ in 0..6 {
            let prev = y.clone();
            for i in 0..n {
                let (a, b) = (i.saturating_sub(2), (i + 3).min(n));
                let m = prev[a..b].iter().sum::<f64>() / (b - a) as f64;
                y[i] = m.min(y_max[i]);
            }
        }
        for i in 0..n {
            poses[i].pelvis.y = y[i];
        }
    }

    let (end_root, end_yaw) = path.at((n - 1) as f64 * dt);
    let last = poses[n - 1];
    Locomotion {
        poses,
        steps,
        end: Start {
            root: V3::new(end_root.x, 0.0, end_root.z),
            yaw: end_yaw,
            feet: last.feet,
        },
        turned: end_yaw - start.yaw,
        distance_m: (end_root - start.root).norm(),
    }
}
