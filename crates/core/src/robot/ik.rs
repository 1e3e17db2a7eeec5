//! Retargeting onto any URDF through a [`JointMap`]: scale the human to the robot, then per
//! frame damped-least-squares inverse kinematics on the mapped bodies' positions (and, where
//! weighted, orientations), warm-started from the previous frame, with the joint position
//! limits and the URDF velocity limits as hard bounds, a soft cost keeping joints inside the
//! middle of their range, and the planted feet flat on the ground.
//!
//! The residuals and weights follow GMR's IK tasks (per-body position / orientation costs, a
//! human -> robot scale per body) solved like mink's differential IK, but with a plain
//! Levenberg-Marquardt step on nalgebra (`Solver::step`):
//! `(Jᵀ W J + λ I + w_p I + W_l) Δx = Jᵀ W e − w_p (q − q_prev) − W_l (q − q_soft)`, over the
//! floating base's twist and the free joints, projected onto the bounds, the bound joints
//! dropped from the next step. `W_l (q − q_soft)` is the soft joint-limit cost: a quadratic
//! penalty on the part of a joint beyond [`JointMap::soft_limit_fraction`] of its range (as
//! BeyondMimic's soft joint-limit reward, 0.9 of the range). A planted foot (human contact with
//! a level foot) gets a 6-D task on its link: sole parallel to the ground, yaw from the human's
//! heel-toe line, lowest collision point at z = 0, horizontal position held over the stance. A
//! swing foot's orientation residual is robust (Huber, [`IK_ORIENTATION_HUBER_RAD`]).

use anyhow::{bail, Result};
use nalgebra::{
    DMatrix, DVector, Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3,
};
use ndarray::ArrayView3;

use super::design::ros_points;
use super::joint_map::{JointMap, Segment};
use super::model::{JointKind, Robot};
use super::retarget::{validate_joints, FkError, RootPose, TrajFrame, Trajectory};
use super::timing::{resample_points, values_at_limits};
use crate::eval::physical::{CONTACT_HEIGHT_M, SKATE_SPEED_M_S};
use crate::motion::skeleton::T2M;

/// Levenberg-Marquardt damping `λ` (units of the squared residual).
pub const IK_DAMPING: f64 = 1e-4;
/// Iterations for the first frame (from the rest pose) and for the others (warm-started).
pub const IK_ITERATIONS: [usize; 2] = [200, 25];
/// A step this small (metres / radians, max norm) ends a frame's iterations.
pub const IK_STEP_TOLERANCE: f64 = 1e-6;
/// Orientation error (radians) beyond which a foot body's orientation residual weighs linearly
/// (Huber): a swing foot's target the robot cannot reach (the G1's ankle at its soft pitch
/// limit short of a running human's pointed toes) otherwise made the IK give up the foot's
/// position to turn it (the shipped model's run: the right ankle 10.3 cm low, 9.4 cm with it;
/// 0.2 rad changed nothing). Planted feet keep their quadratic stance task, the trunk its
/// quadratic orientation targets.
pub const IK_ORIENTATION_HUBER_RAD: f64 = 0.05;
/// A body this far from its target after the warm-started solve triggers a solve from rest.
pub const IK_RESTART_ERROR_M: f64 = 0.1;
/// Pitch of the human pelvis -> spine1 bone behind the pelvis's own vertical: SMPL puts spine1
/// behind the pelvis joint (HumanML3D joints are SMPL's), measured on motions whose trunk
/// (pelvis -> neck) is within 8 degrees of vertical: median 17 degrees on real 012314, 12 on MDM's
/// running_in_circle_0, 16 on walk_pick_up_toolbox_2. Without it an upright human's pelvis frame
/// leans back, and the robot's trunk lean became pelvis back + waist at its limit.
pub const PELVIS_SPINE1_REST_PITCH_RAD: f64 = 15.0 * std::f64::consts::PI / 180.0;
/// A human foot is planted (flat on the ground) when in contact ([`CONTACT_HEIGHT_M`]), slower
/// than [`SKATE_SPEED_M_S`] in any direction (the paper's sliding threshold: a foot skimming the
/// floor in a swing, or landing from a jump, is not standing), with its heel-toe line, levelled
/// by the rest pitch, within this of horizontal: heel strike and toe-off roll the foot and are
/// left to the position targets.
pub const PLANTED_MAX_PITCH_RAD: f64 = 20.0 * std::f64::consts::PI / 180.0;
/// A planted foot holds one horizontal position per stance; a stance whose human foot drifts
/// further than this from where it started is split (a shuffle, a slide of the generator).
pub const STANCE_MAX_DRIFT_M: f64 = 0.05;
/// Points of a foot's collision geometry within this of its lowest point (flat, rest pose) are
/// its sole contact points ([`sole_points`]).
pub const SOLE_POINT_TOLERANCE_M: f64 = 2e-3;
/// An output frame between input frames is re-solved ([`JointMap::refine_planted`]) only
/// where its interpolated configuration leaves a planted sole point further than this from
/// the ground, or a foot below it: most are within it, and the re-solve then costs nothing.
pub const PLANTED_SOLE_RESOLVE_M: f64 = 2e-3;
/// Fraction of a joint's URDF velocity limit the per-frame bounds allow at the input rate: with
/// 0.5 the monotone cubic resampling (slopes at most twice the largest step) stays within the
/// limit at any output rate, so the rate limiter has nothing left to hold back.
pub const IK_VELOCITY_FRACTION: f64 = super::retarget::CONTINUITY_VELOCITY_FRACTION;

/// Scaled targets of one motion: per frame, a position (and orientation) per mapped body.
#[derive(Debug, Clone)]
pub struct Targets {
    /// Per frame, per body: target position (REP 103, metres).
    pub positions: Vec<Vec<Vector3<f64>>>,
    /// Per frame, per body: target orientation of the link, if weighted.
    pub orientations: Vec<Vec<Option<UnitQuaternion<f64>>>>,
    /// Per frame: whether each human foot `[left, right]` touches the ground.
    pub contact: Vec<[bool; 2]>,
    /// Per frame, per foot `[left, right]`: the foot link's pose while planted (sole flat on
    /// z = 0, yaw from the human foot, position held over the stance); `None` off the ground
    /// or with flat stance feet off (`stance: {position: 0}` in the map).
    pub stance: Vec<[Option<Isometry3<f64>>; 2]>,
}

/// Orthonormal frame with `x` along `a` and `y` towards `b` (Gram-Schmidt); `None` if parallel.
fn frame_xy(a: &Vector3<f64>, b: &Vector3<f64>) -> Option<Matrix3<f64>> {
    let x = a.try_normalize(1e-9)?;
    let y = (b - x * x.dot(b)).try_normalize(1e-9)?;
    Some(Matrix3::from_columns(&[x, y, x.cross(&y)]))
}

/// Orthonormal frame with `z` along `up` and `y` towards `left`.
fn frame_zy(up: &Vector3<f64>, left: &Vector3<f64>) -> Option<Matrix3<f64>> {
    let z = up.try_normalize(1e-9)?;
    let y = (left - z * z.dot(left)).try_normalize(1e-9)?;
    Some(Matrix3::from_columns(&[y.cross(&z), y, z]))
}

/// The human's frame at t2m joint `name` (x forward, y left, z up in a standing rest pose),
/// from REP 103 joint positions `p`. Feet: x along the foot, levelled by its rest pitch.
pub fn human_frame(name: &str, p: &[Vector3<f64>]) -> Option<Matrix3<f64>> {
    // t2m indices: 0 pelvis, 1/2 hips, 3/6/9 spine1-3, 12 neck, 15 head, 7/8 ankles, 10/11 toes,
    // 16/17 shoulders.
    let hips = p[1] - p[2];
    let shoulders = p[16] - p[17];
    match name {
        "pelvis" => {
            // spine1 sits behind the pelvis (PELVIS_SPINE1_REST_PITCH_RAD): turn the frame
            // forward about its lateral axis by that much.
            let f = frame_zy(&(p[3] - p[0]), &hips)?;
            let y = Vector3::y_axis();
            Some(f * Rotation3::from_axis_angle(&y, PELVIS_SPINE1_REST_PITCH_RAD).matrix())
        }
        "spine1" | "spine2" | "spine3" | "neck" => frame_zy(&(p[12] - p[9]), &shoulders),
        "head" => frame_zy(&(p[15] - p[12]), &shoulders),
        "left_ankle" | "left_foot" | "right_ankle" | "right_foot" => {
            let (a, t) = if name.starts_with("left") {
                (7, 10)
            } else {
                (8, 11)
            };
            let f = frame_xy(&(p[t] - p[a]), &hips)?;
            // At rest the toe joint is ANKLE_ABOVE_SOLE_M below the ankle: level that pitch.
            let len = T2M.bone_lengths_m[t] as f64;
            let pitch = (super::design::ANKLE_ABOVE_SOLE_M / len).asin();
            Some(f * Rotation3::from_axis_angle(&Vector3::y_axis(), -pitch).matrix())
        }
        _ => None,
    }
}

/// Lowest point of a link's collision geometry in world coordinates (metres): hull vertices,
/// sphere / capsule bottoms, box corners.
pub fn lowest_point_z(robot: &Robot, link: usize, pose: &Isometry3<f64>) -> f64 {
    lowest_point(robot, link, pose).map_or(f64::INFINITY, |(z, _)| z)
}

/// The sole contact points of a foot link, in its own frame: the points of its collision
/// geometry (sphere and capsule bottoms, hull vertices, box corners) within
/// [`SOLE_POINT_TOLERANCE_M`] of its lowest point when the link has its world orientation
/// `rest` (the zero pose's, where the sole is flat).
pub fn sole_points(robot: &Robot, link: usize, rest: &UnitQuaternion<f64>) -> Vec<Vector3<f64>> {
    let up = rest.inverse() * Vector3::z();
    let mut pts: Vec<Vector3<f64>> = vec![];
    for c in &robot.links[link].collisions {
        let o = c.origin;
        // Shape-local down direction.
        let down = -(o.rotation.inverse() * up);
        c.shape.for_each_rounded_point(|p, r| {
            pts.push((o * nalgebra::Point3::from(p + down * r)).coords)
        });
    }
    let height = |p: &Vector3<f64>| (rest * p).z;
    let low = pts.iter().map(height).fold(f64::INFINITY, f64::min);
    pts.retain(|p| height(p) < low + SOLE_POINT_TOLERANCE_M);
    pts
}

impl JointMap {
    /// Target points of one frame `p` (REP 103) before the feet's calibration: the pelvis at
    /// `scale` (horizontally) and `height_scale`, each other body its human segment from its
    /// mapped parent times `scales[body]` (or rigid, [`Segment::Rigid`]).
    fn segment_targets(&self, p: &[Vector3<f64>], scales: &[f64]) -> Vec<Vector3<f64>> {
        let mut tg: Vec<Vector3<f64>> = Vec::with_capacity(self.bodies.len());
        for b in &self.bodies {
            tg.push(match b.parent {
                None => {
                    let r = p[b.joint];
                    Vector3::new(r.x * self.scale, r.y * self.scale, r.z * self.height_scale)
                }
                Some(k) => {
                    let parent = &self.bodies[k];
                    let rigid = (b.segment == Segment::Rigid)
                        .then(|| human_frame(self.skeleton.joint_names[parent.joint], p))
                        .flatten();
                    match rigid {
                        Some(frame) => tg[k] + frame * b.rest_offset_m,
                        None => tg[k] + (p[b.joint] - p[parent.joint]) * scales[tg.len()],
                    }
                }
            });
        }
        tg
    }

    /// Scaled targets of joints `[T, 22, 3]` (HumanML3D, y up) at `fps`:
    /// `Self::segment_targets`, all shifted vertically so that a planted human foot puts the
    /// robot's sole on the ground.
    pub fn targets(&self, joints: ArrayView3<f32>, fps: f64) -> Result<Targets> {
        if fps.is_nan() || fps <= 0.0 {
            bail!("fps must be positive, got {fps}");
        }
        validate_joints(&joints, self.skeleton.num_joints())?;
        let rest = self.rest_poses();
        let sk = self.skeleton;
        let frames = ros_points(joints);
        // Limb segments at the robot's length: its rest length over the human's median length in
        // this motion (a segment over several human bones, e.g. pelvis -> spine3, bends).
        let scales: Vec<f64> = self
            .bodies
            .iter()
            .map(|b| match (b.parent, b.scale_from_data) {
                (Some(k), true) => {
                    let j = self.bodies[k].joint;
                    let mut d: Vec<f64> =
                        frames.iter().map(|p| (p[b.joint] - p[j]).norm()).collect();
                    d.sort_by(f64::total_cmp);
                    let median = d[d.len() / 2];
                    if median > 1e-6 {
                        b.rest_offset_m.norm() / median
                    } else {
                        b.scale
                    }
                }
                _ => b.scale,
            })
            .collect();
        let unshifted: Vec<Vec<Vector3<f64>>> = frames
            .iter()
            .map(|p| self.segment_targets(p, &scales))
            .collect();
        let feet_j = [sk.left_foot, sk.right_foot];
        let contact: Vec<[bool; 2]> = frames
            .iter()
            .map(|p| feet_j.map(|f| p[f[0]].z.min(p[f[1]].z) < CONTACT_HEIGHT_M))
            .collect();
        // One vertical shift of all targets (the chain stays at the robot's lengths): the
        // median, over planted frames of either foot, of the robot's height of the foot body's
        // point above its sole at rest minus that body's target height.
        let mut gaps: Vec<f64> = vec![];
        for (bi, b) in self.bodies.iter().enumerate() {
            let Some(side) = feet_j.iter().position(|f| f.contains(&b.joint)) else {
                continue;
            };
            let foot = self.feet[side];
            let sole = lowest_point_z(&self.robot, foot, &rest[foot]);
            let point = (rest[b.link] * nalgebra::Point3::from(b.offset_m)).z;
            gaps.extend(
                unshifted
                    .iter()
                    .zip(&contact)
                    .filter(|(_, c)| c[side])
                    .map(|(tg, _)| (point - sole) - tg[bi].z),
            );
        }
        gaps.sort_by(f64::total_cmp);
        // Never planted (or no foot mapped): leave the heights as scaled.
        let dz = gaps.get(gaps.len() / 2).copied().unwrap_or(0.0);
        let mut positions = Vec::with_capacity(frames.len());
        let mut orientations = Vec::with_capacity(frames.len());
        for (p, mut tg) in frames.iter().zip(unshifted) {
            for t in &mut tg {
                t.z += dz;
            }
            positions.push(tg);
            orientations.push(
                self.bodies
                    .iter()
                    .map(|b| {
                        if b.orientation_weight <= 0.0 {
                            return None;
                        }
                        let f = human_frame(sk.joint_names[b.joint], p)?;
                        let r = Rotation3::from_matrix_unchecked(f);
                        Some(UnitQuaternion::from_rotation_matrix(&r) * rest[b.link].rotation)
                    })
                    .collect(),
            );
        }
        let mut targets = Targets {
            positions,
            orientations,
            stance: vec![[None; 2]; frames.len()],
            contact,
        };
        if self.stance_position_weight > 0.0 || self.stance_orientation_weight > 0.0 {
            for side in 0..2 {
                self.plant_foot(&mut targets, &frames, fps, &rest, side);
            }
        }
        Ok(targets)
    }

    /// Flat stance feet for foot `side`: on each frame (of `frames`, at `fps`) where the human
    /// foot is planted ([`PLANTED_MAX_PITCH_RAD`]), the foot link's pose with its rest (flat)
    /// orientation turned to the human heel-toe yaw, its lowest collision point at z = 0, its
    /// horizontal position the mean over the stance (split where the foot drifts
    /// [`STANCE_MAX_DRIFT_M`]); the mapped ankle / foot body's targets are moved with it
    /// (rigidly, at the zero pose's offset).
    fn plant_foot(
        &self,
        targets: &mut Targets,
        frames: &[Vec<Vector3<f64>>],
        fps: f64,
        rest: &[Isometry3<f64>],
        side: usize,
    ) {
        let sk = self.skeleton;
        let [ankle, toe] = [sk.left_foot, sk.right_foot][side];
        // The body that carries the foot: the ankle if mapped, else the toe.
        let Some(bi) = [ankle, toe]
            .iter()
            .find_map(|&j| self.bodies.iter().position(|b| b.joint == j))
        else {
            return;
        };
        let body = &self.bodies[bi];
        let foot = self.feet[side];
        let foot_rest = rest[foot];
        // The body's point and rotation in the foot link's frame (zero pose).
        let rel_point =
            foot_rest.inverse() * (rest[body.link] * nalgebra::Point3::from(body.offset_m));
        let rel_rot = foot_rest.rotation.inverse() * rest[body.link].rotation;
        let rest_pitch = (super::design::ANKLE_ABOVE_SOLE_M / T2M.bone_lengths_m[toe] as f64)
            .min(1.0)
            .asin();
        let mut yaw_prev = 0.0;
        // The human foot's speed (the faster of ankle and toe, central differences): vertical
        // too, so that a foot still coming down from a jump is not held flat on its landing frame.
        let n = frames.len();
        let speed: Vec<f64> = (0..n)
            .map(|t| {
                let (a, b) = (t.saturating_sub(1), (t + 1).min(n - 1));
                if a == b {
                    return 0.0;
                }
                let dt = (b - a) as f64 / fps;
                [ankle, toe]
                    .iter()
                    .map(|&j| (frames[b][j] - frames[a][j]).norm() / dt)
                    .fold(0.0, f64::max)
            })
            .collect();
        // Per frame: the flat pose with the unheld horizontal position, if planted.
        let flat: Vec<Option<Isometry3<f64>>> = frames
            .iter()
            .enumerate()
            .map(|(t, p)| {
                let d = p[toe] - p[ankle];
                let horizontal = d.xy().norm();
                let yaw = if horizontal > 1e-6 {
                    d.y.atan2(d.x)
                } else {
                    yaw_prev
                };
                yaw_prev = yaw;
                let pitch = (-d.z).atan2(horizontal) - rest_pitch;
                if !targets.contact[t][side]
                    || speed[t] > SKATE_SPEED_M_S
                    || pitch.abs() > PLANTED_MAX_PITCH_RAD
                {
                    return None;
                }
                let rot =
                    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw) * foot_rest.rotation;
                let sole = lowest_point_z(
                    &self.robot,
                    foot,
                    &Isometry3::from_parts(Translation3::identity(), rot),
                );
                let body_point = targets.positions[t][bi];
                let origin = body_point - rot * rel_point.coords;
                Some(Isometry3::from_parts(
                    Translation3::new(origin.x, origin.y, -sole),
                    rot,
                ))
            })
            .collect();
        // Stances: runs of planted frames, split on drift; each holds its mean position.
        let mut t = 0;
        while t < flat.len() {
            let Some(first) = flat[t] else {
                t += 1;
                continue;
            };
            let start = t;
            while t < flat.len()
                && flat[t].is_some_and(|f| {
                    (f.translation.vector.xy() - first.translation.vector.xy()).norm()
                        <= STANCE_MAX_DRIFT_M
                })
            {
                t += 1;
            }
            let run = &flat[start..t];
            let mean = run
                .iter()
                .map(|f| f.unwrap().translation.vector.xy())
                .sum::<nalgebra::Vector2<f64>>()
                / run.len() as f64;
            for (k, f) in run.iter().enumerate() {
                let mut pose = f.unwrap();
                pose.translation.vector.x = mean.x;
                pose.translation.vector.y = mean.y;
                let frame = start + k;
                targets.stance[frame][side] = Some(pose);
                targets.positions[frame][bi] = (pose * rel_point).coords;
                if targets.orientations[frame][bi].is_some() {
                    targets.orientations[frame][bi] = Some(pose.rotation * rel_rot);
                }
            }
        }
    }

    /// Retargets joints `[T, 22, 3]` (HumanML3D) at `fps`: IK per frame within the position
    /// limits and the velocity limits at `fps`, then the feet put on the ground.
    pub fn retarget(&self, joints: ArrayView3<f32>, fps: f64) -> Result<Trajectory> {
        Ok(self.retarget_with_targets(joints, fps)?.0)
    }

    /// [`Self::retarget`], also returning the targets it aimed at (for measuring a resampled
    /// trajectory against them without computing them again).
    pub fn retarget_with_targets(
        &self,
        joints: ArrayView3<f32>,
        fps: f64,
    ) -> Result<(Trajectory, Targets)> {
        let targets = self.targets(joints, fps)?;
        Ok((self.retarget_targets(&targets, fps)?, targets))
    }

    /// The per-frame IK on already-computed targets at `fps` (e.g. [`Self::targets`] moved by a
    /// balance filter): each frame warm-started from the previous one, within the position
    /// limits and [`IK_VELOCITY_FRACTION`] of the velocity limits at `fps`, then the feet put
    /// on the ground and the bodies measured against `targets.positions`.
    pub fn retarget_targets(&self, targets: &Targets, fps: f64) -> Result<Trajectory> {
        self.retarget_targets_warm(targets, fps, None)
    }

    /// [`Self::retarget_targets`] with each frame's solve started from `warm`'s frame (a
    /// solution of nearby targets at the same `fps` and length, e.g. the balance filter's
    /// previous pass) instead of from the previous frame: a few iterations then suffice.
    pub fn retarget_targets_warm(
        &self,
        targets: &Targets,
        fps: f64,
        warm: Option<&Trajectory>,
    ) -> Result<Trajectory> {
        if fps.is_nan() || fps <= 0.0 {
            bail!("fps must be positive, got {fps}");
        }
        let frames_n = targets.positions.len();
        if frames_n == 0
            || targets.orientations.len() != frames_n
            || targets.stance.len() != frames_n
            || targets
                .positions
                .iter()
                .zip(&targets.orientations)
                .any(|(p, o)| p.len() != self.bodies.len() || o.len() != self.bodies.len())
        {
            bail!(
                "targets must have one position and orientation per mapped body ({}) and one \
                 stance per frame, on at least one frame",
                self.bodies.len()
            );
        }
        if let Some(w) = warm {
            if w.frames.len() != frames_n || w.joint_names != self.robot.joint_names {
                bail!(
                    "a warm start needs {frames_n} frames of this robot's joints, got {}",
                    w.frames.len()
                );
            }
        }
        let solver = Solver::new(self);
        let n = self.robot.num_dofs();
        let mut q = self.rest_configuration();
        let p0 = targets.positions[0][0];
        let mut root = Isometry3::from_parts(Translation3::from(p0), UnitQuaternion::identity());
        if let Some(Some(r)) = targets.orientations[0].first() {
            // The pelvis orientation target is the root's (rest pose = identity at the root).
            root.rotation = *r;
        }
        let mut frames = Vec::with_capacity(frames_n);
        let dt = 1.0 / fps;
        for t in 0..frames_n {
            let (lo, hi) = solver.bounds(if t == 0 { None } else { Some(&q) }, dt);
            let q_prev = q.clone();
            if let Some(w) = warm {
                let wf = &w.frames[t];
                for d in 0..n {
                    q[d] = wf.positions[d].clamp(lo[d], hi[d]);
                }
                root = wf.root.isometry();
            }
            let (pos, rot) = (&targets.positions[t], &targets.orientations[t]);
            let goal = FrameGoal {
                q_prev: &q_prev,
                pos,
                rot,
                stance: &targets.stance[t],
                lo: &lo,
                hi: &hi,
            };
            let iters = IK_ITERATIONS[(t > 0 || warm.is_some()) as usize];
            solver.solve(&mut root, &mut q, &goal, iters);
            // A body far off its target usually means a flipped branch (a shoulder at pitch -pi
            // with roll and yaw compensating) that warm starts keep: try again from the rest
            // configuration, as far towards it as the velocity bounds allow, and keep the better.
            if solver.worst_error_m(&root, &q, pos) > IK_RESTART_ERROR_M {
                let mut q2: Vec<f64> = (0..n).map(|d| solver.rest[d].clamp(lo[d], hi[d])).collect();
                let mut root2 = root;
                solver.solve(&mut root2, &mut q2, &goal, IK_ITERATIONS[0]);
                if solver.cost(&root2, &q2, &goal) < solver.cost(&root, &q, &goal) {
                    (root, q) = (root2, q2);
                }
            }
            debug_assert_eq!(q.len(), n);
            let qc = root.rotation.coords;
            frames.push(TrajFrame {
                t_s: t as f64 * dt,
                root: RootPose {
                    position: root.translation.vector.into(),
                    orientation: [qc.x, qc.y, qc.z, qc.w],
                },
                positions: q.clone(),
                links: vec![],
            });
        }
        let mut traj = Trajectory {
            joint_names: self.robot.joint_names.clone(),
            link_names: self
                .bodies
                .iter()
                .map(|b| self.robot.links[b.link].name.clone())
                .collect(),
            fps,
            frames,
            fk_error: FkError::default(),
            limits: None,
        };
        self.put_feet_on_ground(&mut traj);
        traj.fk_error = self.evaluate(&mut traj, &targets.positions);
        Ok(traj)
    }

    /// Re-solves the output frames of `traj` (resampled from this map's IK at `fps`, e.g. by
    /// `timing::resample`) that lie between two input frames planting the same foot: the joint
    /// values interpolated between two flat-footed solutions do not keep the foot flat (on real
    /// 012314 at 50 Hz a planted sole rose 7.3 mm between input frames that held it within
    /// 2.1 mm). Each such frame starts from its interpolated configuration and aims at the
    /// targets interpolated to its time (the planted foot's pose: its two input frames' stance
    /// poses), within the position limits and the velocity limits from its neighbours, for at
    /// most [`IK_ITERATIONS`]`[1]` steps.
    pub fn refine_planted(&self, traj: &mut Trajectory, targets: &Targets, fps: f64) {
        let n_in = targets.stance.len();
        let frames_n = traj.frames.len();
        if n_in < 2 || frames_n < 3 || traj.fps.is_nan() || traj.fps <= 0.0 {
            return;
        }
        let solver = Solver::new(self);
        let times: Vec<f64> = traj.frames.iter().map(|f| f.t_s).collect();
        let pos = resample_points(&targets.positions, fps, &times);
        let dt = 1.0 / traj.fps;
        for k in 1..frames_n - 1 {
            let x = times[k] * fps;
            let i0 = (x.floor() as usize).min(n_in - 2);
            let u = x - i0 as f64;
            if !(1e-9..=1.0 - 1e-9).contains(&u) {
                continue; // an input frame: solved by the IK itself
            }
            let (s0, s1) = (&targets.stance[i0], &targets.stance[i0 + 1]);
            let stance = [0, 1].map(|side| match (s0[side], s1[side]) {
                (Some(a), Some(b)) => Some(a.lerp_slerp(&b, u)),
                _ => None,
            });
            let mut root = traj.frames[k].root.isometry();
            let mut q = traj.frames[k].positions.clone();
            // Most resampled frames keep their planted soles: only the others are solved.
            if stance.iter().all(Option::is_none)
                || solver.ground_error_m(&root, &q, &stance) <= PLANTED_SOLE_RESOLVE_M
            {
                continue;
            }
            let (o0, o1) = (&targets.orientations[i0], &targets.orientations[i0 + 1]);
            let rot: Vec<Option<UnitQuaternion<f64>>> = o0
                .iter()
                .zip(o1)
                .map(|(a, b)| match (a, b) {
                    (Some(a), Some(b)) => Some(a.slerp(b, u)),
                    (a, b) => a.or(*b),
                })
                .collect();
            let (prev, next) = (&traj.frames[k - 1].positions, &traj.frames[k + 1].positions);
            let (mut lo, mut hi) = (vec![0.0; q.len()], vec![0.0; q.len()]);
            for d in 0..q.len() {
                let step = solver.vmax[d] * dt;
                let [l, h] = solver.limits[d];
                lo[d] = l.max(prev[d] - step).max(next[d] - step);
                hi[d] = h.min(prev[d] + step).min(next[d] + step);
                if lo[d] > hi[d] {
                    // The neighbours are further apart than one step allows each way (the
                    // rate limiter's case): the joint stays where the resampling put it.
                    (lo[d], hi[d]) = (q[d], q[d]);
                }
                q[d] = q[d].clamp(lo[d], hi[d]);
            }
            let goal = FrameGoal {
                q_prev: prev,
                pos: &pos[k],
                rot: &rot,
                stance: &stance,
                lo: &lo,
                hi: &hi,
            };
            solver.solve(&mut root, &mut q, &goal, IK_ITERATIONS[1]);
            let qc = root.rotation.coords;
            let f = &mut traj.frames[k];
            f.root = RootPose {
                position: root.translation.vector.into(),
                orientation: [qc.x, qc.y, qc.z, qc.w],
            };
            f.positions = q;
        }
    }

    /// Lifts the root wherever a foot's geometry is below the ground (z = 0), so that no frame
    /// goes through it; planted frames were already aimed at the ground by the targets.
    pub fn put_feet_on_ground(&self, traj: &mut Trajectory) {
        let mut poses = vec![];
        for f in &mut traj.frames {
            let low = self.lowest_foot_z(f, &mut poses);
            if low < 0.0 {
                f.root.position[2] -= low;
            }
        }
    }

    /// The lowest point of either foot's collision geometry in frame `f`, metres (`poses`:
    /// scratch space for the frame's FK).
    pub fn lowest_foot_z(&self, f: &TrajFrame, poses: &mut Vec<Isometry3<f64>>) -> f64 {
        self.robot
            .forward_kinematics(&f.root.isometry(), &f.positions, poses);
        self.feet
            .iter()
            .map(|&l| lowest_point_z(&self.robot, l, &poses[l]))
            .fold(f64::INFINITY, f64::min)
    }

    /// Fills each frame's `links` (mapped links' FK positions) and returns the distance of each
    /// body's point from its target (`targets`: per frame, per body).
    pub fn evaluate(&self, traj: &mut Trajectory, targets: &[Vec<Vector3<f64>>]) -> FkError {
        let names: Vec<String> = self
            .bodies
            .iter()
            .map(|b| self.skeleton.joint_names[b.joint].to_string())
            .collect();
        let mut poses = vec![];
        let mut errs = Vec::with_capacity(targets.len());
        for (k, f) in traj.frames.iter_mut().enumerate() {
            self.robot
                .forward_kinematics(&f.root.isometry(), &f.positions, &mut poses);
            f.links = self
                .bodies
                .iter()
                .map(|b| poses[b.link].translation.vector.into())
                .collect();
            if let Some(tg) = targets.get(k) {
                errs.push(self.errors_at(&poses, tg));
            }
        }
        let at_limit = values_at_limits(&self.robot, traj);
        FkError::from_errors(&names, &errs, at_limit, self.robot.num_dofs())
    }

    /// Per frame of `traj`, per mapped body: its point's distance from its target (`targets`:
    /// per frame, per body), metres.
    pub fn body_errors_m(&self, traj: &Trajectory, targets: &[Vec<Vector3<f64>>]) -> Vec<Vec<f64>> {
        let mut poses = vec![];
        traj.frames
            .iter()
            .zip(targets)
            .map(|(f, tg)| {
                self.robot
                    .forward_kinematics(&f.root.isometry(), &f.positions, &mut poses);
                self.errors_at(&poses, tg)
            })
            .collect()
    }

    /// Each mapped body's point's distance from its target in one frame's FK `poses`, metres.
    fn errors_at(&self, poses: &[Isometry3<f64>], targets: &[Vector3<f64>]) -> Vec<f64> {
        self.bodies
            .iter()
            .zip(targets)
            .map(|(b, t)| ((poses[b.link] * nalgebra::Point3::from(b.offset_m)).coords - t).norm())
            .collect()
    }
}

/// What one frame's solve aims at: the targets, the previous frame, the hard bounds.
#[derive(Clone, Copy)]
struct FrameGoal<'a> {
    q_prev: &'a [f64],
    pos: &'a [Vector3<f64>],
    rot: &'a [Option<UnitQuaternion<f64>>],
    stance: &'a [Option<Isometry3<f64>>; 2],
    lo: &'a [f64],
    hi: &'a [f64],
}

/// One residual of a frame: a point of a link towards a position and, if given, the link
/// towards an orientation, with the square roots of their weights.
struct Task<'b> {
    link: usize,
    point: Vector3<f64>,
    pos: Vector3<f64>,
    rot: Option<UnitQuaternion<f64>>,
    sqrt_wp: f64,
    sqrt_wr: f64,
    /// Whether the orientation residual is robust (Huber beyond [`IK_ORIENTATION_HUBER_RAD`]):
    /// a foot body's.
    robust: bool,
    /// Per world axis, whether the position residual counts (a ground task pushes up only).
    axes: [f64; 3],
    /// Per world axis, the scale of the orientation residual (a planted foot's yaw:
    /// `sqrt(JointMap::stance_yaw_weight)`).
    rot_axes: [f64; 3],
    chain: &'b [usize],
}

/// The IK of one map: bounds and one damped least-squares step.
struct Solver<'a> {
    map: &'a JointMap,
    /// Position limits per configuration index (locked joints pinned).
    limits: Vec<[f64; 2]>,
    /// Soft limits per configuration index: the middle [`JointMap::soft_limit_fraction`] of
    /// the range.
    soft: Vec<[f64; 2]>,
    /// Velocity limits per configuration index.
    vmax: Vec<f64>,
    /// Per body: the configuration indices on its chain from the root.
    chains: Vec<Vec<usize>>,
    /// Per foot: the configuration indices on its chain from the root.
    foot_chains: [Vec<usize>; 2],
    /// The rest configuration.
    rest: Vec<f64>,
    /// Per foot: its sole contact points in the foot link's frame ([`sole_points`]).
    soles: [Vec<Vector3<f64>>; 2],
}

impl<'a> Solver<'a> {
    fn new(map: &'a JointMap) -> Self {
        let r = &map.robot;
        let mut limits: Vec<[f64; 2]> = r.dof_links.iter().map(|&l| r.links[l].limits).collect();
        let soft = limits
            .iter()
            .map(|&[lo, hi]| {
                let (mid, half) = ((lo + hi) / 2.0, (hi - lo) / 2.0 * map.soft_limit_fraction);
                if half.is_finite() {
                    [mid - half, mid + half]
                } else {
                    [f64::NEG_INFINITY, f64::INFINITY]
                }
            })
            .collect();
        for &(d, v) in &map.locked {
            limits[d] = [v, v];
        }
        let vmax = r
            .dof_links
            .iter()
            .map(|&l| r.links[l].velocity_limit)
            .collect();
        let chain = |link: usize| -> Vec<usize> {
            r.chain(0, link)
                .expect("every link descends from the root")
                .into_iter()
                .filter_map(|l| r.links[l].dof)
                .collect()
        };
        Solver {
            map,
            limits,
            soft,
            vmax,
            chains: map.bodies.iter().map(|b| chain(b.link)).collect(),
            foot_chains: map.feet.map(chain),
            rest: map.rest_configuration(),
            soles: {
                let rest = map.rest_poses();
                map.feet.map(|l| sole_points(r, l, &rest[l].rotation))
            },
        }
    }

    /// Hard bounds of a frame: position limits, and within [`IK_VELOCITY_FRACTION`] of
    /// `vmax * dt` of the previous frame.
    fn bounds(&self, prev: Option<&[f64]>, dt: f64) -> (Vec<f64>, Vec<f64>) {
        let mut lo: Vec<f64> = self.limits.iter().map(|l| l[0]).collect();
        let mut hi: Vec<f64> = self.limits.iter().map(|l| l[1]).collect();
        if let Some(q) = prev {
            for d in 0..q.len() {
                let step = IK_VELOCITY_FRACTION * self.vmax[d] * dt;
                lo[d] = lo[d].max(q[d] - step);
                hi[d] = hi[d].min(q[d] + step);
            }
        }
        (lo, hi)
    }

    /// The frame's residuals: the mapped bodies, then the planted feet.
    fn tasks<'b>(&'b self, goal: &FrameGoal) -> Vec<Task<'b>> {
        let m = self.map;
        let planted = [1.0, 1.0, m.stance_yaw_weight.sqrt()];
        let mut out: Vec<Task> = m
            .bodies
            .iter()
            .enumerate()
            .map(|(i, b)| {
                let foot = m.feet.iter().position(|&f| f == b.link);
                Task {
                    link: b.link,
                    point: b.offset_m,
                    pos: goal.pos[i],
                    rot: goal.rot[i],
                    sqrt_wp: b.position_weight.sqrt(),
                    sqrt_wr: b.orientation_weight.sqrt(),
                    robust: foot.is_some(),
                    axes: [1.0; 3],
                    rot_axes: match foot {
                        Some(side) if goal.stance[side].is_some() => planted,
                        _ => [1.0; 3],
                    },
                    chain: &self.chains[i],
                }
            })
            .collect();
        let h = if m.stance_position_weight > 0.0 {
            (m.stance_horizontal_weight / m.stance_position_weight).sqrt()
        } else {
            0.0
        };
        for side in 0..2 {
            if let Some(pose) = goal.stance[side] {
                out.push(Task {
                    link: m.feet[side],
                    point: Vector3::zeros(),
                    pos: pose.translation.vector,
                    rot: (m.stance_orientation_weight > 0.0).then_some(pose.rotation),
                    sqrt_wp: m.stance_position_weight.sqrt(),
                    sqrt_wr: m.stance_orientation_weight.sqrt(),
                    robust: false,
                    axes: [h, h, 1.0],
                    rot_axes: planted,
                    chain: &self.foot_chains[side],
                });
            }
        }
        out
    }

    /// Ground tasks of the feet not planted whose geometry is below z = 0 at `poses`: their
    /// lowest point pushed up to the ground (vertical residual only), at the stance weight, so
    /// that a rolled-off foot does not make [`JointMap::put_feet_on_ground`] lift the planted one.
    /// Once a foot's ground task is on in a frame's solve it stays on (`active`): an
    /// inequality switched per iteration made the solve alternate between through the ground
    /// and on it.
    fn ground_tasks(
        &self,
        poses: &[Isometry3<f64>],
        goal: &FrameGoal,
        active: &mut [bool; 2],
    ) -> Vec<Task<'_>> {
        let m = self.map;
        let w = m.stance_position_weight.max(1.0).sqrt();
        (0..2)
            .filter(|&side| goal.stance[side].is_none())
            .filter_map(|side| {
                let link = m.feet[side];
                let (z, local) = lowest_point(&m.robot, link, &poses[link])?;
                active[side] |= z < 0.0;
                active[side].then(|| {
                    let p = poses[link] * nalgebra::Point3::from(local);
                    Task {
                        link,
                        point: local,
                        pos: Vector3::new(p.x, p.y, 0.0),
                        rot: None,
                        sqrt_wp: w,
                        sqrt_wr: 0.0,
                        robust: false,
                        axes: [0.0, 0.0, 1.0],
                        rot_axes: [1.0; 3],
                        chain: &self.foot_chains[side],
                    }
                })
            })
            .collect()
    }

    /// Up to `iters` steps, until one is smaller than [`IK_STEP_TOLERANCE`].
    fn solve(&self, root: &mut Isometry3<f64>, q: &mut [f64], goal: &FrameGoal, iters: usize) {
        let tasks = self.tasks(goal);
        let mut ground = [false; 2];
        for _ in 0..iters {
            if self.step(root, q, goal, &tasks, &mut ground) < IK_STEP_TOLERANCE {
                break;
            }
        }
    }

    /// How far the feet are from where the ground wants them, metres: the largest distance of
    /// a planted foot's sole point from z = 0, or of any foot's geometry below it (which
    /// [`JointMap::put_feet_on_ground`] would answer by lifting the planted foot too).
    fn ground_error_m(
        &self,
        root: &Isometry3<f64>,
        q: &[f64],
        stance: &[Option<Isometry3<f64>>; 2],
    ) -> f64 {
        let mut poses = vec![];
        self.map.robot.forward_kinematics(root, q, &mut poses);
        let below = self
            .map
            .feet
            .iter()
            .map(|&l| -lowest_point_z(&self.map.robot, l, &poses[l]))
            .fold(0.0, f64::max);
        (0..2)
            .filter(|&side| stance[side].is_some())
            .flat_map(|side| {
                let pose = poses[self.map.feet[side]];
                self.soles[side]
                    .iter()
                    .map(move |p| (pose * nalgebra::Point3::from(*p)).z.abs())
            })
            .fold(below, f64::max)
    }

    /// The mapped bodies' points at a configuration.
    fn points(&self, root: &Isometry3<f64>, q: &[f64]) -> (Vec<Isometry3<f64>>, Vec<Vector3<f64>>) {
        let mut poses = vec![];
        self.map.robot.forward_kinematics(root, q, &mut poses);
        let pts = self
            .map
            .bodies
            .iter()
            .map(|b| (poses[b.link] * nalgebra::Point3::from(b.offset_m)).coords)
            .collect();
        (poses, pts)
    }

    /// Largest distance of a body's point from its target, metres.
    fn worst_error_m(&self, root: &Isometry3<f64>, q: &[f64], pos: &[Vector3<f64>]) -> f64 {
        let (_, pts) = self.points(root, q);
        pts.iter()
            .zip(pos)
            .map(|(p, t)| (p - t).norm())
            .fold(0.0, f64::max)
    }

    /// Soft joint-limit residual of configuration index `d` at value `v`: how far beyond the
    /// soft range (0 inside).
    fn beyond_soft(&self, d: usize, v: f64) -> f64 {
        let [lo, hi] = self.soft[d];
        (v - hi).max(0.0) - (lo - v).max(0.0)
    }

    /// The weighted squared residual the steps minimise (targets and soft limits).
    fn cost(&self, root: &Isometry3<f64>, q: &[f64], goal: &FrameGoal) -> f64 {
        let mut poses = vec![];
        self.map.robot.forward_kinematics(root, q, &mut poses);
        let tasks: f64 = self
            .tasks(goal)
            .iter()
            .chain(&self.ground_tasks(&poses, goal, &mut [false; 2]))
            .map(|t| {
                let pose = poses[t.link];
                let p = (pose * nalgebra::Point3::from(t.point)).coords;
                let r = t.rot.map_or(0.0, |g| {
                    let er = (g * pose.rotation.inverse()).scaled_axis();
                    huber_cost(
                        t.robust,
                        er.component_mul(&Vector3::from(t.rot_axes)).norm(),
                    )
                });
                let d = (p - t.pos).component_mul(&Vector3::from(t.axes));
                t.sqrt_wp.powi(2) * d.norm_squared() + t.sqrt_wr.powi(2) * r
            })
            .sum();
        let wl = self.map.soft_limit_weight;
        let soft: f64 = (0..q.len())
            .map(|d| self.beyond_soft(d, q[d]).powi(2))
            .sum();
        tasks + wl * soft
    }

    /// One projected Levenberg-Marquardt step; returns its size (max norm).
    fn step(
        &self,
        root: &mut Isometry3<f64>,
        q: &mut [f64],
        goal: &FrameGoal,
        tasks: &[Task],
        ground_active: &mut [bool; 2],
    ) -> f64 {
        let FrameGoal { q_prev, lo, hi, .. } = *goal;
        let r = &self.map.robot;
        let mut poses = vec![];
        r.forward_kinematics(root, q, &mut poses);
        // Free variables: the root twist (6), then the joints not pinned at a bound.
        let n = q.len();
        let mut col = vec![None; n];
        let mut free = vec![];
        for d in 0..n {
            if hi[d] - lo[d] > 1e-12 {
                col[d] = Some(6 + free.len());
                free.push(d);
            }
        }
        let m = 6 + free.len();
        let ground = self.ground_tasks(&poses, goal, ground_active);
        let rows: usize = tasks
            .iter()
            .chain(&ground)
            .map(|t| 3 + 3 * t.rot.is_some() as usize)
            .sum();
        let mut j = DMatrix::<f64>::zeros(rows, m);
        let mut e = DVector::<f64>::zeros(rows);
        let mut row = 0;
        for task in tasks.iter().chain(&ground) {
            let pose = poses[task.link];
            let point = (pose * nalgebra::Point3::from(task.point)).coords;
            let w = Vector3::from(task.axes) * task.sqrt_wp;
            let err = task.pos - point;
            let ra = Vector3::from(task.rot_axes);
            let er = task.rot.map(|target| {
                (target * pose.rotation.inverse())
                    .scaled_axis()
                    .component_mul(&ra)
            });
            // A robust task's orientation error beyond the Huber threshold weighs linearly
            // (iteratively reweighted: sqrt(delta / |e|) on its rows).
            let rw = er.map(|er| task.sqrt_wr * huber_scale(task.robust, er.norm()));
            for k in 0..3 {
                e[row + k] = w[k] * err[k];
                j[(row + k, k)] = w[k];
            }
            // d point / d root rotation (world axis-angle): omega x (point - root).
            let lever = point - root.translation.vector;
            let skew = -lever.cross_matrix();
            j.view_mut((row, 3), (3, 3))
                .copy_from(&(Matrix3::from_diagonal(&w) * skew));
            if let (Some(er), Some(rw)) = (er, rw) {
                for k in 0..3 {
                    e[row + 3 + k] = rw * er[k];
                    j[(row + 3 + k, 3 + k)] = rw * ra[k];
                }
            }
            for &d in task.chain {
                let Some(c) = col[d] else { continue };
                let li = r.dof_links[d];
                let lp = poses[li];
                let axis = lp.rotation * r.links[li].axis.into_inner();
                let (dp, dr) = match r.links[li].kind {
                    JointKind::Revolute => (axis.cross(&(point - lp.translation.vector)), axis),
                    JointKind::Prismatic => (axis, Vector3::zeros()),
                    JointKind::Fixed => continue,
                };
                for k in 0..3 {
                    j[(row + k, c)] = w[k] * dp[k];
                }
                if let Some(rw) = rw {
                    for k in 0..3 {
                        j[(row + 3 + k, c)] = rw * ra[k] * dr[k];
                    }
                }
            }
            row += 3 + 3 * rw.is_some() as usize;
        }
        let mut a = j.transpose() * &j;
        let mut g = j.transpose() * &e;
        let (wp, wr) = (self.map.posture_weight, self.map.rest_weight);
        let wl = self.map.soft_limit_weight;
        for i in 0..m {
            a[(i, i)] += IK_DAMPING;
        }
        for (k, &d) in free.iter().enumerate() {
            a[(6 + k, 6 + k)] += wp + wr;
            g[6 + k] -= wp * (q[d] - q_prev[d]) + wr * (q[d] - self.rest[d]);
            // Soft limits: a Gauss-Newton row sqrt(wl) * beyond_soft (slope 1 outside).
            let beyond = self.beyond_soft(d, q[d]);
            if beyond != 0.0 {
                a[(6 + k, 6 + k)] += wl;
                g[6 + k] -= wl * beyond;
            }
        }
        let Some(dx) = solve_active_set(&a, &g, |i| {
            // A joint at a bound that the step pushes further out: pinned for this step.
            let d = free[i - 6];
            (q[d] <= lo[d] + 1e-12, q[d] >= hi[d] - 1e-12)
        }) else {
            return 0.0;
        };
        let mut size = 0.0f64;
        root.translation.vector += Vector3::new(dx[0], dx[1], dx[2]);
        let omega = Vector3::new(dx[3], dx[4], dx[5]);
        root.rotation = UnitQuaternion::from_scaled_axis(omega) * root.rotation;
        size = size.max(dx.rows(0, 6).amax());
        for (k, &d) in free.iter().enumerate() {
            let v = (q[d] + dx[6 + k]).clamp(lo[d], hi[d]);
            size = size.max((v - q[d]).abs());
            q[d] = v;
        }
        for d in 0..n {
            if col[d].is_none() {
                q[d] = lo[d];
            }
        }
        size
    }
}

/// The IRLS row scale of a residual of norm `e` (1 inside the threshold).
fn huber_scale(robust: bool, e: f64) -> f64 {
    if robust && e > IK_ORIENTATION_HUBER_RAD {
        (IK_ORIENTATION_HUBER_RAD / e).sqrt()
    } else {
        1.0
    }
}

/// The Huber cost of a residual of norm `e` (`e^2` inside the threshold).
fn huber_cost(robust: bool, e: f64) -> f64 {
    let d = IK_ORIENTATION_HUBER_RAD;
    if robust && e > d {
        2.0 * d * e - d * d
    } else {
        e * e
    }
}

/// Solves `a dx = g` with the variables `i >= 6` that `at_bound(i)` says sit at their lower /
/// upper bound and that the solution pushes further out removed (their `dx` = 0), re-solving
/// until none is left (at most [`ACTIVE_SET_PASSES`] times): the projection of a step that still
/// counted on a pinned joint leaves the others off their own optimum, and the warm-started
/// frames' few iterations did not make up for it.
fn solve_active_set(
    a: &DMatrix<f64>,
    g: &DVector<f64>,
    at_bound: impl Fn(usize) -> (bool, bool),
) -> Option<DVector<f64>> {
    let m = g.len();
    let mut keep: Vec<usize> = (0..m).collect();
    let mut dx = DVector::<f64>::zeros(m);
    for _ in 0..ACTIVE_SET_PASSES {
        let k = keep.len();
        let sub_a = DMatrix::from_fn(k, k, |r, c| a[(keep[r], keep[c])]);
        let sub_g = DVector::from_fn(k, |r, _| g[keep[r]]);
        let sol = sub_a.cholesky()?.solve(&sub_g);
        dx.fill(0.0);
        for (r, &i) in keep.iter().enumerate() {
            dx[i] = sol[r];
        }
        let before = keep.len();
        keep.retain(|&i| {
            if i < 6 {
                return true;
            }
            let (low, high) = at_bound(i);
            !((low && dx[i] < 0.0) || (high && dx[i] > 0.0))
        });
        if keep.len() == before {
            break;
        }
    }
    Some(dx)
}

/// Re-solves of [`solve_active_set`] per step.
const ACTIVE_SET_PASSES: usize = 4;

/// The lowest point of a link's collision geometry at world pose `pose`: its height and where
/// it is in the link's frame (hull vertices, sphere and capsule bottoms, box corners).
fn lowest_point(robot: &Robot, link: usize, pose: &Isometry3<f64>) -> Option<(f64, Vector3<f64>)> {
    let mut best: Option<(f64, Vector3<f64>)> = None;
    let mut consider = |local: Vector3<f64>| {
        let z = (pose * nalgebra::Point3::from(local)).z;
        if best.is_none_or(|(b, _)| z < b) {
            best = Some((z, local));
        }
    };
    for c in &robot.links[link].collisions {
        let o = c.origin;
        let down = -((pose * o).rotation.inverse() * Vector3::z());
        c.shape.for_each_rounded_point(|p, r| {
            consider((o * nalgebra::Point3::from(p + down * r)).coords)
        });
    }
    best
}
