//! Retargeting: HumanML3D joint positions `[T, 22, 3]` (y up) to the humanoid's root pose and
//! joint values per frame, solved analytically joint by joint from the root outwards.
//!
//! For each skeleton joint, in tree order:
//! - an offset mount (hips, collars) puts the joint centre exactly on its target;
//! - a ball joint turns its link so that the bone to its primary child points at the child's
//!   target (aimed from the joint's *reached* position, so errors never accumulate down a
//!   chain), with the twist about the bone taken from neighbouring joints (see `twist_ref`);
//!   the link rotation relative to its parent is split into the three revolute angles
//!   ([`ball_decompose`]: Tait-Bryan angles for principal axes, generalised ones for the
//!   shoulders' oblique chain), choosing among the two solutions and their 2*pi aliases the one
//!   inside the limits and nearest the previous frame (continuity), then clamping to the limits;
//! - where that solution would move an angle faster than [`CONTINUITY_VELOCITY_FRACTION`] of its
//!   velocity limit, a flip is repaired: the twist about the bone turned from the previous
//!   frame's by at most a step (`twist_towards`: a straightening limb's bend plane vanishes),
//!   or, near gimbal lock, `t1` held and the rest solved (`repair_flip`).
//!
//! The fitted configuration is checked by running FK from the URDF model and comparing with
//! the input positions ([`FkError`]).

use anyhow::{bail, Result};
use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use ndarray::ArrayView3;
use serde::ser::{SerializeMap, SerializeStruct};
use serde::{Serialize, Serializer};

use super::design::hml_to_ros;
use super::humanoid::Humanoid;
use super::model::JointKind;

/// Root pose of one frame (REP 103 world frame).
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct RootPose {
    /// Pelvis position, metres.
    pub position: [f64; 3],
    /// Pelvis orientation, quaternion `[x, y, z, w]`.
    pub orientation: [f64; 4],
}

impl RootPose {
    /// As an isometry.
    pub fn isometry(&self) -> Isometry3<f64> {
        let [x, y, z, w] = self.orientation;
        Isometry3::from_parts(
            Translation3::new(self.position[0], self.position[1], self.position[2]),
            UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z)),
        )
    }
}

/// One frame of a trajectory.
#[derive(Debug, Clone)]
pub struct TrajFrame {
    /// Time from the start, seconds.
    pub t_s: f64,
    /// Root pose.
    pub root: RootPose,
    /// Joint values in [`Trajectory::joint_names`] order (rad, or m for prismatic joints).
    pub positions: Vec<f64>,
    /// FK positions of the skeleton links, in skeleton order (REP 103, metres).
    pub links: Vec<[f64; 3]>,
}

/// How well FK from the fitted configuration reproduces the input joints.
#[derive(Debug, Clone, Default, Serialize)]
pub struct FkError {
    /// Mean over frames and joints, metres.
    pub mean_m: f64,
    /// Maximum over frames and joints, metres.
    pub max_m: f64,
    /// Frame and skeleton joint of the maximum.
    pub max_at: (usize, String),
    /// Mean per skeleton joint, metres.
    pub per_joint_mean_m: Vec<(String, f64)>,
    /// Fraction of joint values that had to be clamped to a limit.
    pub clamped_fraction: f64,
}

impl FkError {
    /// From per-frame, per-joint distances (`errors[t][j]`, metres, joints named by `names`)
    /// and the count of joint values at a limit out of `frames x dofs`.
    pub fn from_errors(
        names: &[String],
        errors: &[Vec<f64>],
        at_limit: usize,
        dofs: usize,
    ) -> Self {
        let tn = errors.len().max(1) as f64;
        let n = names.len();
        let (mut sum, mut max, mut max_at) = (0.0, 0.0f64, (0, 0));
        let mut per_joint = vec![0.0; n];
        for (t, row) in errors.iter().enumerate() {
            for (j, &e) in row.iter().enumerate() {
                sum += e;
                per_joint[j] += e;
                if e > max {
                    max = e;
                    max_at = (t, j);
                }
            }
        }
        FkError {
            mean_m: sum / (tn * n.max(1) as f64),
            max_m: max,
            max_at: (max_at.0, names.get(max_at.1).cloned().unwrap_or_default()),
            per_joint_mean_m: names
                .iter()
                .zip(&per_joint)
                .map(|(s, e)| (s.clone(), e / tn))
                .collect(),
            clamped_fraction: at_limit as f64 / (tn * dofs.max(1) as f64),
        }
    }
}

/// A retargeted motion.
#[derive(Debug, Clone)]
pub struct Trajectory {
    /// Movable URDF joints, in the order of [`TrajFrame::positions`].
    pub joint_names: Vec<String>,
    /// Skeleton joint (= link) names, in the order of [`TrajFrame::links`].
    pub link_names: Vec<String>,
    /// Frames per second.
    pub fps: f64,
    /// The frames.
    pub frames: Vec<TrajFrame>,
    /// FK reproduction error.
    pub fk_error: FkError,
    /// Position and velocity limits as the output meets them (set by [`super::Target`]).
    pub limits: Option<super::timing::LimitReport>,
}

struct FrameView<'a>(&'a Trajectory, &'a TrajFrame);
struct NamedValues<'a, T: Serialize>(&'a [String], &'a [T]);

impl<T: Serialize> Serialize for NamedValues<'_, T> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(self.0.len()))?;
        for (k, v) in self.0.iter().zip(self.1) {
            m.serialize_entry(k, v)?;
        }
        m.end()
    }
}

impl Serialize for FrameView<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut st = s.serialize_struct("Frame", 4)?;
        st.serialize_field("t", &self.1.t_s)?;
        st.serialize_field("root", &self.1.root)?;
        st.serialize_field(
            "positions",
            &NamedValues(&self.0.joint_names, &self.1.positions),
        )?;
        st.serialize_field("links", &NamedValues(&self.0.link_names, &self.1.links))?;
        st.end()
    }
}

/// JSON layout: `joint_names`, `link_names`, `fps`, `frames` (each `t`, `root` {`position`,
/// `orientation` `[x, y, z, w]`}, `positions` {joint: value}, `links` {link: `[x, y, z]`}), `fk_error`.
impl Serialize for Trajectory {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let frames: Vec<FrameView> = self.frames.iter().map(|f| FrameView(self, f)).collect();
        let mut st = s.serialize_struct("Trajectory", 7)?;
        st.serialize_field(
            "frame",
            "REP 103 (x forward, y left, z up), metres, radians",
        )?;
        st.serialize_field("joint_names", &self.joint_names)?;
        st.serialize_field("link_names", &self.link_names)?;
        st.serialize_field("fps", &self.fps)?;
        st.serialize_field("frames", &frames)?;
        st.serialize_field("fk_error", &self.fk_error)?;
        if let Some(l) = &self.limits {
            st.serialize_field("limits", l)?;
        }
        st.end()
    }
}

/// Checks a joints array: `[T, 22, 3]`, T > 0, finite.
pub fn validate_joints(joints: &ArrayView3<f32>, num_joints: usize) -> Result<()> {
    let sh = joints.shape();
    if sh[1] != num_joints || sh[2] != 3 {
        bail!("expected joints of shape [T, {num_joints}, 3], got {sh:?}");
    }
    if sh[0] == 0 {
        bail!("the motion has zero frames");
    }
    if let Some((i, _)) = joints.indexed_iter().find(|(_, v)| !v.is_finite()) {
        bail!(
            "non-finite joint coordinate at [frame {}, joint {}, axis {}]",
            i.0,
            i.1,
            i.2
        );
    }
    Ok(())
}

/// Rotation by `t` about the unit axis `a`.
pub fn axis_angle(a: &Vector3<f64>, t: f64) -> Matrix3<f64> {
    *Rotation3::from_axis_angle(&nalgebra::Unit::new_unchecked(*a), t).matrix()
}

/// Splits `r` into `R(a1, t1) R(a2, t2) R(a3, t3)` for unit axes `ax = [a1, a2, a3]` (a ball's
/// three revolute axes, outermost first, in the parent frame; principal axes give Tait-Bryan
/// angles, the shoulders' oblique first axis generalised "Davenport" angles). Requires `a1` and
/// `a3` not parallel, and the middle axis about perpendicular to both so that every rotation
/// has a solution. Returns four candidates: the two solutions of `t2` (twins), each once with
/// `t1` solved from `r` and once pulled towards `t1_hint` (the previous frame) where `r a3` is
/// within ~0.06 degrees of `a1` (gimbal lock, only `t1 + t3` defined there); `t3` is always
/// solved from the remainder, so each candidate reproduces `r` (exactly away from the lock).
pub fn ball_decompose(r: &Matrix3<f64>, ax: &[Vector3<f64>; 3], t1_hint: f64) -> [[f64; 3]; 4] {
    let [a1, a2, a3] = ax;
    let v = r * a3;
    // a1 . R(a2, t) a3 = c0 + ca cos t + sb sin t (Rodrigues), and it must equal a1 . v, since
    // R(a1, t1) leaves a1 and R(a3, t3) leaves a3 in place.
    let c0 = a1.dot(a2) * a2.dot(a3);
    let ca = a1.dot(a3) - c0;
    let sb = a1.dot(&a2.cross(a3));
    let rho = ca.hypot(sb);
    let phi = sb.atan2(ca);
    let half = ((a1.dot(&v) - c0) / rho).clamp(-1.0, 1.0).acos();
    // How far r a3 is from the lock axis a1 (sine of the angle).
    let off_lock = a1.cross(&v).norm();
    let w = smoothstep(off_lock, 1e-4, 1e-3);
    let pi = std::f64::consts::PI;
    let t1_of = |t2: f64| {
        // R(a1, t1) must turn u = R(a2, t2) a3 onto v: the angle between their parts normal to a1.
        let u = axis_angle(a2, t2) * a3;
        let (up, vp) = (u - a1 * a1.dot(&u), v - a1 * a1.dot(&v));
        a1.dot(&up.cross(&vp)).atan2(up.dot(&vp))
    };
    let hinted = |t1: f64| {
        let mut diff = (t1 - t1_hint).rem_euclid(2.0 * pi);
        if diff > pi {
            diff -= 2.0 * pi;
        }
        t1_hint + w * diff
    };
    // The unit vector normal to a3 that stays closest to a2 (a2 itself for orthogonal axes).
    let e = (a2 - a3 * a3.dot(a2)).normalize();
    let t3_of = |t1: f64, t2: f64| {
        let n = axis_angle(a2, t2).transpose() * axis_angle(a1, t1).transpose() * r;
        let ne = n * e;
        a3.dot(&e.cross(&ne)).atan2(e.dot(&ne))
    };
    let mut out = [[0.0; 3]; 4];
    for (i, t2) in [phi + half, phi - half].into_iter().enumerate() {
        let t1 = t1_of(t2);
        let th = hinted(t1);
        out[2 * i] = [th, t2, t3_of(th, t2)];
        out[2 * i + 1] = [t1, t2, t3_of(t1, t2)];
    }
    out
}

/// The rotation taking the local pair (bone axis `b0`, reference `r0`) to the world pair
/// (`d`, `r`), each reference made orthogonal to its axis. `None` if `r` is parallel to `d`.
fn frame(
    b0: &Vector3<f64>,
    r0: &Vector3<f64>,
    d: &Vector3<f64>,
    r: &Vector3<f64>,
) -> Option<Matrix3<f64>> {
    let basis = |a: &Vector3<f64>, b: &Vector3<f64>| -> Option<Matrix3<f64>> {
        let x = a.normalize();
        let y = b - x * x.dot(b);
        if y.norm() < 1e-9 {
            return None;
        }
        let y = y.normalize();
        Some(Matrix3::from_columns(&[x, y, x.cross(&y)]))
    };
    Some(basis(d, r)? * basis(b0, r0)?.transpose())
}

fn smoothstep(x: f64, lo: f64, hi: f64) -> f64 {
    let t = ((x - lo) / (hi - lo)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// Unit vector of the component of `v` perpendicular to `axis` (zero if parallel).
fn perp(v: &Vector3<f64>, axis: &Vector3<f64>) -> Vector3<f64> {
    let a = axis.normalize();
    let p = v - a * a.dot(v);
    if p.norm() < 1e-9 {
        Vector3::zeros()
    } else {
        p.normalize()
    }
}

/// Per skeleton joint: how it is solved.
#[derive(Debug, Clone)]
struct Plan {
    /// Prismatic links of an offset mount (outermost first).
    prismatic: Vec<usize>,
    /// The three revolute links of the ball (outermost first), with their unit axes.
    revolute: Vec<(usize, Vector3<f64>)>,
    /// Primary child (skeleton index) and the rest bone direction to it in this link's frame.
    child: Option<(usize, Vector3<f64>)>,
}

fn plans(h: &Humanoid) -> Result<Vec<Plan>> {
    let sk = h.skeleton;
    let zero = vec![0.0; h.num_dofs()];
    let mut rest = Vec::new();
    h.forward_kinematics(&Isometry3::identity(), &zero, &mut rest);
    let mut out = Vec::new();
    for c in 0..sk.num_joints() {
        let me = h.skeleton_links[c];
        let mut plan = Plan {
            prismatic: vec![],
            revolute: vec![],
            child: None,
        };
        if let Some(p) = sk.parents[c] {
            let chain = h.chain(h.skeleton_links[p], me).ok_or_else(|| {
                anyhow::anyhow!(
                    "link {} is not below {}",
                    sk.joint_names[c],
                    sk.joint_names[p]
                )
            })?;
            for (n, &l) in chain.iter().enumerate() {
                let link = &h.links[l];
                let first_moving = plan.prismatic.is_empty() && plan.revolute.is_empty();
                if !first_moving
                    && link.kind != JointKind::Fixed
                    && link.origin != Isometry3::identity()
                {
                    bail!(
                        "joint {}: joints of one skeleton joint must share their origin",
                        link.joint_name
                    );
                }
                if n > 0 && link.kind == JointKind::Fixed {
                    bail!(
                        "joint {}: fixed joint inside the chain of {}",
                        link.joint_name,
                        sk.joint_names[c]
                    );
                }
                match link.kind {
                    JointKind::Fixed => {}
                    JointKind::Prismatic if plan.revolute.is_empty() => plan.prismatic.push(l),
                    JointKind::Revolute => plan.revolute.push((l, link.axis.into_inner())),
                    JointKind::Prismatic => {
                        bail!("joint {}: prismatic after revolute", link.joint_name)
                    }
                }
            }
            if !(plan.prismatic.is_empty() || plan.prismatic.len() == 3)
                || !(plan.revolute.is_empty() || plan.revolute.len() == 3)
            {
                bail!(
                    "skeleton joint {}: expected 0 or 3 prismatic and 0 or 3 revolute joints",
                    sk.joint_names[c]
                );
            }
            if let [(_, a1), (_, a2), (_, a3)] = plan.revolute[..] {
                // ball_decompose covers every rotation when the middle axis is perpendicular to
                // the outer ones (URDF files round axes to 6 decimals: allow for that).
                if a1.cross(&a3).norm() < 1e-3
                    || a2.dot(&a1).abs() > 1e-4
                    || a2.dot(&a3).abs() > 1e-4
                {
                    bail!("skeleton joint {}: ball axes must have the middle one perpendicular to the outer two, which must differ", sk.joint_names[c]);
                }
            }
        }
        if let Some(k) = super::design::primary_child(sk, c) {
            let rel = rest[me].inverse() * rest[h.skeleton_links[k]];
            let v = rel.translation.vector;
            if v.norm() < 1e-6 {
                bail!("link {} coincides with its child", sk.joint_names[c]);
            }
            plan.child = Some((k, v.normalize()));
        }
        if plan.revolute.is_empty() && c != 0 && super::design::primary_child(sk, c).is_some() {
            bail!(
                "skeleton joint {} has children but no ball joint",
                sk.joint_names[c]
            );
        }
        out.push(plan);
    }
    Ok(out)
}

/// World reference for the twist of skeleton joint `c`'s link, as (local axis, world vector):
/// the local axis of the link frame that should point along the world vector, as far as the
/// bone direction allows.
/// - spine: the lateral axis follows the hips (low) blending into the collars (high);
/// - upper arm / thigh: the front follows the elbow / knee bend plane (robust fallback when the
///   limb is straight: the parent's front for arms, the foot's direction for legs);
/// - shank: the front follows the foot; foot: the lateral axis stays level (unobservable roll);
/// - neck, collars, forearms: minimal twist from the parent link.
fn twist_ref(
    c: usize,
    p: &[Vector3<f64>],
    parent: &Matrix3<f64>,
    b0: &Vector3<f64>,
    bone: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    let x = Vector3::x();
    let y = Vector3::y();
    let px = parent.column(0).into_owned();
    let py = parent.column(1).into_owned();
    let lat_hips = p[1] - p[2];
    let lat_collars = p[13] - p[14];
    let bend_front = |a: usize, b: usize, cc: usize, sign: f64, fallback: Vector3<f64>| {
        let u = p[b] - p[a];
        let s = p[cc] - p[b];
        let bend = u.angle(&s);
        let w = smoothstep(bend, 10f64.to_radians(), 30f64.to_radians());
        let f = perp(&fallback, bone);
        let plane = perp(&(s * sign), bone);
        let v = plane * w + f * (1.0 - w);
        if v.norm() < 1e-6 {
            f
        } else {
            v
        }
    };
    match c {
        3 => (
            y,
            lat_hips.normalize() * (2.0 / 3.0) + lat_collars.normalize() / 3.0,
        ),
        6 => (
            y,
            lat_hips.normalize() / 3.0 + lat_collars.normalize() * (2.0 / 3.0),
        ),
        9 => (y, lat_collars),
        1 | 2 => {
            let (hip, knee, ankle, toe) = if c == 1 { (1, 4, 7, 10) } else { (2, 5, 8, 11) };
            let foot = p[toe] - p[ankle];
            let fb = if perp(&foot, bone).norm() > 0.0 {
                foot
            } else {
                px
            };
            (x, bend_front(hip, knee, ankle, -1.0, fb))
        }
        4 | 5 => {
            // sin of the foot-shank angle measures how well the foot defines the twist.
            let (ankle, toe) = if c == 4 { (7, 10) } else { (8, 11) };
            let foot = p[toe] - p[ankle];
            let s = foot.normalize().cross(&bone.normalize()).norm();
            let w = smoothstep(s, 0.1, 0.4);
            (
                x,
                perp(&foot, bone) * w + perp(&px, bone) * (1.0 - w) + px * 1e-3,
            )
        }
        7 | 8 => {
            // Level sole when the foot is near horizontal (stance), the shank's lateral axis
            // (minimal twist) when it points steeply up or down.
            let level = Vector3::z().cross(&bone.normalize());
            let w = smoothstep(level.norm(), 0.6, 0.9);
            (
                y,
                perp(&level, bone) * w + perp(&py, bone) * (1.0 - w) + py * 1e-3,
            )
        }
        16 | 17 => {
            let (sh, el, wr) = if c == 16 { (16, 18, 20) } else { (17, 19, 21) };
            (x, bend_front(sh, el, wr, 1.0, px))
        }
        _ => minimal_twist(parent, b0, bone),
    }
}

/// Minimal twist: keep the parent's axis that is most perpendicular both to the rest bone (in
/// the link) and to the bone (in the world). Rest frames are aligned with the parent's.
fn minimal_twist(
    parent: &Matrix3<f64>,
    b0: &Vector3<f64>,
    bone: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    let bn = bone.normalize();
    let k = (0..3)
        .max_by(|&a, &b| {
            let score = |k: usize| (1.0 - b0[k].abs()) * (1.0 - parent.column(k).dot(&bn).abs());
            score(a).total_cmp(&score(b))
        })
        .unwrap();
    let mut e = Vector3::zeros();
    e[k] = 1.0;
    (e, parent.column(k).into_owned())
}

/// One ball joint of the analytic retarget: skeleton joint `c` (its three revolute DOFs,
/// `plan`), its targets `p` (REP 103, metres), on frame `t` of a motion at `fps`.
struct Ball<'a> {
    h: &'a Humanoid,
    plan: &'a Plan,
    c: usize,
    p: &'a [Vector3<f64>],
    t: usize,
    fps: f64,
}

impl Ball<'_> {
    /// Solves the joint from its parent's pose `cur`: the bone's direction and its twist
    /// (`twist_ref`), decomposed on the joint's axes nearest the previous frame's values, a
    /// twist flip turned towards the human's by at most a velocity-limited step, a branch flip
    /// repaired; writes the clamped values into `q` (counting clamps in `clamped`) and returns
    /// the pose after the joint.
    fn solve(
        &self,
        mut cur: Isometry3<f64>,
        prev: &Prev,
        prev_pose: &Isometry3<f64>,
        q: &mut [f64],
        clamped: &mut usize,
    ) -> Isometry3<f64> {
        let Ball {
            h,
            plan,
            c,
            p,
            t,
            fps,
        } = *self;
        let (l0, _) = plan.revolute[0];
        let pre = cur * h.links[l0].origin;
        let (child, b0) = plan.child.expect("ball joints have a child");
        let bone = p[child] - pre.translation.vector;
        let parent_rot = *pre.rotation.to_rotation_matrix().matrix();
        let (r0, r) = twist_ref(c, p, &parent_rot, &b0, &bone);
        let target = frame_or(&b0, &r0, &bone, &r, &parent_rot);
        let rel = parent_rot.transpose() * target;
        let ax = [plan.revolute[0].1, plan.revolute[1].1, plan.revolute[2].1];
        let dofs: Vec<usize> = plan
            .revolute
            .iter()
            .map(|r| h.links[r.0].dof.unwrap())
            .collect();
        let limits: Vec<[f64; 2]> = plan.revolute.iter().map(|r| h.links[r.0].limits).collect();
        let prev_vals: Vec<f64> = (0..3).map(|m| prev.q[dofs[m]]).collect();
        let sols = ball_decompose(&rel, &ax, prev_vals[0]);
        let mut best = choose(&sols, &prev_vals, &limits);
        let mut rel = rel;
        if t > 0 {
            let steps: Vec<f64> = plan
                .revolute
                .iter()
                .map(|r| CONTINUITY_VELOCITY_FRACTION * h.links[r.0].velocity_limit / fps)
                .collect();
            let jump = |s: &[f64; 3]| {
                (0..3)
                    .map(|m| (s[m] - prev_vals[m]).abs() / steps[m])
                    .fold(0.0, f64::max)
            };
            if jump(&best) > 1.0 {
                // The twist about the bone flips (a straightening limb's bend plane
                // vanishes): the bone's direction exactly, its twist turned from the
                // previous frame's towards the human's by at most a step.
                let prev_rot = *prev_pose.rotation.to_rotation_matrix().matrix();
                let twist_step = steps.iter().cloned().fold(f64::INFINITY, f64::min);
                let alt = parent_rot.transpose()
                    * twist_towards(&prev_rot, &target, &b0, &bone, twist_step);
                let alt_best = choose(
                    &ball_decompose(&alt, &ax, prev_vals[0]),
                    &prev_vals,
                    &limits,
                );
                if jump(&alt_best) < jump(&best) {
                    (best, rel) = (alt_best, alt);
                }
            }
            if let Some(held) = repair_flip(&rel, &ax, &best, &prev_vals, &steps) {
                best = held;
            }
        }
        for m in 0..3 {
            let v = best[m];
            let vc = v.clamp(limits[m][0], limits[m][1]);
            *clamped += (vc != v) as usize;
            q[dofs[m]] = vc;
        }
        for &(l, _) in &plan.revolute {
            cur = h.link_pose_from_parent(l, &cur, q);
        }
        cur
    }
}

/// State carried between frames for continuity.
struct Prev {
    q: Vec<f64>,
    quat: Option<UnitQuaternion<f64>>,
}

/// Retargets joint positions `[T, 22, 3]` (HumanML3D: metres, y up, facing +Z) at `fps`.
pub fn retarget(h: &Humanoid, joints: ArrayView3<f32>, fps: f64) -> Result<Trajectory> {
    validate_joints(&joints, h.skeleton.num_joints())?;
    if fps.is_nan() || fps <= 0.0 {
        bail!("fps must be positive, got {fps}");
    }
    let plans = plans(h)?;
    let sk = h.skeleton;
    let n = sk.num_joints();
    let mut prev = Prev {
        q: vec![0.0; h.num_dofs()],
        quat: None,
    };
    let mut frames = Vec::with_capacity(joints.shape()[0]);
    let mut poses = vec![Isometry3::identity(); h.links.len()];
    let mut prev_poses = poses.clone();
    let mut fk = Vec::new();
    let mut errors = Vec::with_capacity(joints.shape()[0]);
    let mut clamped = 0usize;
    for (t, frame) in joints.outer_iter().enumerate() {
        let p: Vec<Vector3<f64>> = (0..n)
            .map(|j| {
                let r = hml_to_ros([frame[[j, 0]], frame[[j, 1]], frame[[j, 2]]]);
                Vector3::new(r[0] as f64, r[1] as f64, r[2] as f64)
            })
            .collect();
        let mut q = prev.q.clone();
        prev_poses.clone_from(&poses);
        // Root: the spine1 bone sets the up axis, the hip line the lateral one.
        let (_, b0) = plans[0].child.expect("pelvis has children");
        let rot = frame_or(
            &b0,
            &Vector3::y(),
            &(p[3] - p[0]),
            &(p[1] - p[2]),
            &Matrix3::identity(),
        );
        let mut quat = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(rot));
        if let Some(pq) = prev.quat {
            if pq.coords.dot(&quat.coords) < 0.0 {
                quat = UnitQuaternion::new_unchecked(-quat.into_inner());
            }
        }
        let root = Isometry3::from_parts(Translation3::from(p[0]), quat);
        poses[0] = root;
        for c in 1..n {
            let plan = &plans[c];
            let parent_link = h.skeleton_links[sk.parents[c].unwrap()];
            let mut cur = poses[parent_link];
            if let Some(&first) = plan.prismatic.first() {
                // Offset mount: place the joint centre on its target.
                let pre = cur * h.links[first].origin;
                let local = pre.inverse_transform_point(&Point3::from(p[c]));
                for &l in &plan.prismatic {
                    let link = &h.links[l];
                    let d = link.dof.unwrap();
                    let v = local.coords.dot(&link.axis);
                    let vc = v.clamp(link.limits[0], link.limits[1]);
                    clamped += (vc != v) as usize;
                    q[d] = vc;
                    cur = h.link_pose_from_parent(l, &cur, &q);
                }
            }
            if plan.revolute.len() == 3 {
                let prev_pose = &prev_poses[h.skeleton_links[c]];
                let ball = Ball {
                    h,
                    plan,
                    c,
                    p: &p,
                    t,
                    fps,
                };
                cur = ball.solve(cur, &prev, prev_pose, &mut q, &mut clamped);
            } else {
                // Fixed frame (a leaf): follow the chain.
                for l in h.chain(parent_link, h.skeleton_links[c]).unwrap() {
                    cur = h.link_pose_from_parent(l, &cur, &q);
                }
            }
            poses[h.skeleton_links[c]] = cur;
        }
        h.forward_kinematics(&root, &q, &mut fk);
        let links = h.skeleton_positions(&fk);
        errors.push(
            links
                .iter()
                .zip(&p)
                .map(|(l, pj)| (Vector3::from(*l) - pj).norm())
                .collect::<Vec<f64>>(),
        );
        let qc = quat.coords;
        frames.push(TrajFrame {
            t_s: t as f64 / fps,
            root: RootPose {
                position: [p[0].x, p[0].y, p[0].z],
                orientation: [qc.x, qc.y, qc.z, qc.w],
            },
            positions: q.clone(),
            links,
        });
        prev = Prev {
            q,
            quat: Some(quat),
        };
    }
    let names: Vec<String> = sk.joint_names.iter().map(|s| s.to_string()).collect();
    Ok(Trajectory {
        joint_names: h.joint_names.clone(),
        fk_error: FkError::from_errors(&names, &errors, clamped, h.num_dofs()),
        link_names: names,
        fps,
        frames,
        limits: None,
    })
}

fn frame_or(
    b0: &Vector3<f64>,
    r0: &Vector3<f64>,
    d: &Vector3<f64>,
    r: &Vector3<f64>,
    fallback: &Matrix3<f64>,
) -> Matrix3<f64> {
    if d.norm() < 1e-9 {
        return *fallback;
    }
    frame(b0, r0, d, r)
        .or_else(|| frame(b0, r0, d, &fallback.column(0).into_owned()))
        .or_else(|| frame(b0, r0, d, &fallback.column(1).into_owned()))
        .unwrap_or(*fallback)
}

/// Fraction of a joint's URDF velocity limit one frame may use at the input rate. A monotone
/// cubic (PCHIP, `timing::resample`) through steps of at most `f * v_max` has slopes of at most
/// twice that (harmonic means of neighbouring secants, Fritsch & Carlson 1980), so with 0.5 the
/// resampled output at any rate needs no rate limiter.
pub const CONTINUITY_VELOCITY_FRACTION: f64 = 0.5;

/// The link rotation (world) taking its rest bone `b0` onto `bone` with the least turn from
/// `prev` (the previous frame's), then twisted about the bone towards `target` (which also
/// takes `b0` onto `bone`) by at most `max_twist` radians.
fn twist_towards(
    prev: &Matrix3<f64>,
    target: &Matrix3<f64>,
    b0: &Vector3<f64>,
    bone: &Vector3<f64>,
    max_twist: f64,
) -> Matrix3<f64> {
    let Some(axis) = bone.try_normalize(1e-9) else {
        return *target;
    };
    let swing = Rotation3::rotation_between(&(prev * b0), &axis)
        .map(|r| *r.matrix())
        .unwrap_or_else(Matrix3::identity);
    let least = swing * prev;
    let twist = Rotation3::from_matrix_unchecked(target * least.transpose())
        .scaled_axis()
        .dot(&axis);
    axis_angle(&axis, twist.clamp(-max_twist, max_twist)) * least
}

/// A ball's angles changing this many times faster than the ball's own rotation between two
/// frames are a branch flip (near gimbal lock), not the limb's motion.
pub const FLIP_SPIN_RATIO: f64 = 3.0;

/// The ball angles `[t1, t2, t3]` closest to rotation `r` with `t1` given: `t2` turns `a3`
/// towards `R(a1, t1)ᵀ r a3` about `a2`, `t3` is the remainder (as in [`ball_decompose`]).
fn ball_given_t1(r: &Matrix3<f64>, ax: &[Vector3<f64>; 3], t1: f64) -> [f64; 3] {
    let [a1, a2, a3] = ax;
    let w = axis_angle(a1, t1).transpose() * r * a3;
    let (up, wp) = (a3 - a2 * a2.dot(a3), w - a2 * a2.dot(&w));
    let t2 = a2.dot(&up.cross(&wp)).atan2(up.dot(&wp));
    let e = (a2 - a3 * a3.dot(a2)).normalize();
    let n = axis_angle(a2, t2).transpose() * axis_angle(a1, t1).transpose() * r;
    let ne = n * e;
    [t1, t2, a3.dot(&e.cross(&ne)).atan2(e.dot(&ne))]
}

/// Angle between `R(a1, s1) R(a2, s2) R(a3, s3)` and `r`, radians.
fn ball_error(r: &Matrix3<f64>, ax: &[Vector3<f64>; 3], s: &[f64; 3]) -> f64 {
    let back = axis_angle(&ax[0], s[0]) * axis_angle(&ax[1], s[1]) * axis_angle(&ax[2], s[2]);
    Rotation3::from_matrix_unchecked(back.transpose() * r).angle()
}

/// A branch flip of a ball: the chosen angles `best` move some angle by more than `steps` from
/// `prev` (passing close to gimbal lock, the exact angles swing by up to pi while the limb
/// hardly moves). Holding each angle within its step independently (what the rate limiter
/// would do later) turns the limb off its target; near the lock only `t1 ± t3` matters, so hold
/// `t1` within its step and solve `t2`, `t3` from the remainder ([`ball_given_t1`]), each then
/// held within its own step. Returns the hold with the smaller rotation error, `None` if no
/// angle moves too fast.
fn repair_flip(
    r: &Matrix3<f64>,
    ax: &[Vector3<f64>; 3],
    best: &[f64; 3],
    prev: &[f64],
    steps: &[f64],
) -> Option<[f64; 3]> {
    if (0..3).all(|m| (best[m] - prev[m]).abs() <= steps[m]) {
        return None;
    }
    // A limb that itself moves this fast is followed exactly (the rate limiter then holds what
    // the robot cannot do): a flip is angles spinning much faster than their ball turns.
    let change = (0..3)
        .map(|m| (best[m] - prev[m]).abs())
        .fold(0.0, f64::max);
    let prev3 = [prev[0], prev[1], prev[2]];
    if change < FLIP_SPIN_RATIO * ball_error(r, ax, &prev3) {
        return None;
    }
    let hold = |m: usize, v: f64| {
        // The 2*pi alias nearest the previous value, then within the step.
        let d = (v - prev[m] + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
            - std::f64::consts::PI;
        prev[m] + d.clamp(-steps[m], steps[m])
    };
    let clamped = [0, 1, 2].map(|m| prev[m] + (best[m] - prev[m]).clamp(-steps[m], steps[m]));
    let t1 = hold(0, best[0]);
    let s = ball_given_t1(r, ax, t1);
    let held = [t1, hold(1, s[1]), hold(2, s[2])];
    Some(if ball_error(r, ax, &held) < ball_error(r, ax, &clamped) {
        held
    } else {
        clamped
    })
}

/// Picks, among the ball's solutions and their 2*pi aliases, the one with the least limit
/// violation, then nearest the previous values.
fn choose(sols: &[[f64; 3]], prev: &[f64], limits: &[[f64; 2]]) -> [f64; 3] {
    let tau = std::f64::consts::TAU;
    let mut best = ([0.0; 3], f64::INFINITY);
    for s in sols {
        let mut cand = [0.0; 3];
        let mut cost = 0.0;
        for m in 0..3 {
            let mut bm = (f64::INFINITY, 0.0);
            for k in -2..=2 {
                let v = s[m] + k as f64 * tau;
                let [lo, hi] = limits[m];
                let viol = (lo - v).max(0.0) + (v - hi).max(0.0);
                let c = 1000.0 * viol + (v - prev[m]).abs();
                if c < bm.0 {
                    bm = (c, v);
                }
            }
            cand[m] = bm.1;
            cost += bm.0;
        }
        if cost < best.1 {
            best = (cand, cost);
        }
    }
    best.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ball_decompose_round_trips_principal_and_oblique_axes() {
        let e = [Vector3::x(), Vector3::y(), Vector3::z()];
        let mut axes: Vec<[Vector3<f64>; 3]> = [
            [0, 1, 2],
            [0, 2, 1],
            [1, 0, 2],
            [1, 2, 0],
            [2, 0, 1],
            [2, 1, 0],
        ]
        .iter()
        .map(|o| [e[o[0]], e[o[1]], -e[o[2]]])
        .collect();
        // The shoulder's oblique chain (design::SHOULDER_AXES) and a lopsided one.
        for a1 in [Vector3::new(1.0, -1.0, -1.0), Vector3::new(0.3, 0.9, -0.2)] {
            let a1 = a1.normalize();
            let a2 = a1.cross(&Vector3::z()).normalize();
            axes.push([a1, a2, Vector3::z()]);
        }
        let mut seed = 1u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) * 6.0 - 3.0
        };
        for ax in &axes {
            for n in 0..300 {
                let (a, c) = (rnd(), rnd());
                let b = rnd();
                let r0 = axis_angle(&ax[0], a) * axis_angle(&ax[1], b) * axis_angle(&ax[2], c);
                // Every seventh: exact gimbal lock (turned so that r a3 = a1).
                let r = if n % 7 == 0 {
                    let v = r0 * ax[2];
                    let fix = Rotation3::rotation_between(&v, &ax[0])
                        .map(|q| *q.matrix())
                        .unwrap_or(Matrix3::identity());
                    fix * r0
                } else {
                    r0
                };
                // Within ~0.1 degrees of the lock the hinted candidates blend towards the hint by
                // design (continuity over accuracy): round trips are exact outside, and at it.
                let off_lock = ax[0].cross(&(r * ax[2])).norm();
                if n % 7 != 0 && off_lock < 2e-3 {
                    continue;
                }
                for s in ball_decompose(&r, ax, 0.3) {
                    let back = axis_angle(&ax[0], s[0])
                        * axis_angle(&ax[1], s[1])
                        * axis_angle(&ax[2], s[2]);
                    assert!((back - r).abs().max() < 1e-6, "{ax:?} {a} {b} {c} -> {s:?}");
                }
            }
        }
    }
}
