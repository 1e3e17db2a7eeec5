//! Retargeting onto any URDF through a [`JointMap`]: scale the human to the robot, then per
//! frame damped-least-squares inverse kinematics on the mapped bodies' positions (and, where
//! weighted, orientations), warm-started from the previous frame, with the joint position
//! limits and the URDF velocity limits as hard bounds, and the feet put on the ground.
//!
//! The residuals and weights follow GMR's IK tasks (per-body position / orientation costs, a
//! human -> robot scale per body) solved like mink's differential IK, but with a plain
//! Levenberg-Marquardt step on nalgebra ([`Solver::step`]):
//! `(Jᵀ W J + λ I + w_p I) Δx = Jᵀ W e − w_p (q − q_prev)`, over the floating base's twist and
//! the free joints, projected onto the bounds, the bound joints dropped from the next step.

use anyhow::{bail, Result};
use nalgebra::{
    DMatrix, DVector, Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3,
};
use ndarray::ArrayView3;

use super::design::ros_points;
use super::joint_map::{JointMap, Segment};
use super::model::{JointKind, Robot, Shape};
use super::retarget::{validate_joints, FkError, RootPose, TrajFrame, Trajectory};
use super::timing::values_at_limits;
use crate::eval::physical::CONTACT_HEIGHT_M;
use crate::motion::skeleton::T2M;

/// Levenberg-Marquardt damping `λ` (units of the squared residual).
pub const IK_DAMPING: f64 = 1e-4;
/// Iterations for the first frame (from the rest pose) and for the others (warm-started).
pub const IK_ITERATIONS: [usize; 2] = [200, 25];
/// A step this small (metres / radians, max norm) ends a frame's iterations.
pub const IK_STEP_TOLERANCE: f64 = 1e-6;
/// A body this far from its target after the warm-started solve triggers a solve from rest.
pub const IK_RESTART_ERROR_M: f64 = 0.1;

/// Scaled targets of one motion: per frame, a position (and orientation) per mapped body.
#[derive(Debug, Clone)]
pub struct Targets {
    /// Per frame, per body: target position (REP 103, metres).
    pub positions: Vec<Vec<Vector3<f64>>>,
    /// Per frame, per body: target orientation of the link, if weighted.
    pub orientations: Vec<Vec<Option<UnitQuaternion<f64>>>>,
    /// Per frame: whether each human foot `[left, right]` is planted.
    pub contact: Vec<[bool; 2]>,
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
        "pelvis" => frame_zy(&(p[3] - p[0]), &hips),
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
    let mut z = f64::INFINITY;
    for c in &robot.links[link].collisions {
        let m = pose * c.origin;
        let up = m.rotation.inverse() * Vector3::z();
        let low = |p: Vector3<f64>| (m * nalgebra::Point3::from(p)).z;
        let v = match &c.shape {
            Shape::ConvexHull { points_m } => points_m
                .iter()
                .map(|q| low(Vector3::from(*q)))
                .fold(f64::INFINITY, f64::min),
            Shape::Ball { radius_m } => m.translation.z - radius_m,
            Shape::Capsule {
                half_height_m,
                radius_m,
            }
            | Shape::Cylinder {
                half_height_m,
                radius_m,
            } => {
                let a = low(Vector3::new(0.0, 0.0, *half_height_m));
                let b = low(Vector3::new(0.0, 0.0, -half_height_m));
                a.min(b) - radius_m
            }
            Shape::Cuboid { half_extents_m: h } => {
                let d: f64 = (0..3).map(|k| (up[k] * h[k]).abs()).sum();
                m.translation.z - d
            }
        };
        z = z.min(v);
    }
    z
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

    /// Scaled targets of joints `[T, 22, 3]` (HumanML3D, y up): [`Self::segment_targets`],
    /// all shifted vertically so that a planted human foot puts the robot's sole on the ground.
    pub fn targets(&self, joints: ArrayView3<f32>) -> Result<Targets> {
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
        Ok(Targets {
            positions,
            orientations,
            contact,
        })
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
        if fps.is_nan() || fps <= 0.0 {
            bail!("fps must be positive, got {fps}");
        }
        let targets = self.targets(joints)?;
        let solver = Solver::new(self);
        let n = self.robot.num_dofs();
        let mut q = self.rest_configuration();
        let p0 = targets.positions[0][0];
        let mut root = Isometry3::from_parts(Translation3::from(p0), UnitQuaternion::identity());
        if let Some(Some(r)) = targets.orientations[0].first() {
            // The pelvis orientation target is the root's (rest pose = identity at the root).
            root.rotation = *r;
        }
        let mut frames = Vec::with_capacity(targets.positions.len());
        let dt = 1.0 / fps;
        for t in 0..targets.positions.len() {
            let (lo, hi) = solver.bounds(if t == 0 { None } else { Some(&q) }, dt);
            let q_prev = q.clone();
            let (pos, rot) = (&targets.positions[t], &targets.orientations[t]);
            let goal = FrameGoal {
                q_prev: &q_prev,
                pos,
                rot,
                lo: &lo,
                hi: &hi,
            };
            let iters = IK_ITERATIONS[(t > 0) as usize];
            solver.solve(&mut root, &mut q, &goal, iters);
            // A body far off its target usually means a flipped branch (a shoulder at pitch -pi
            // with roll and yaw compensating) that warm starts keep: try again from the rest
            // configuration, as far towards it as the velocity bounds allow, and keep the better.
            if solver.worst_error_m(&root, &q, pos) > IK_RESTART_ERROR_M {
                let mut q2: Vec<f64> = (0..n).map(|d| solver.rest[d].clamp(lo[d], hi[d])).collect();
                let mut root2 = root;
                solver.solve(&mut root2, &mut q2, &goal, IK_ITERATIONS[0]);
                if solver.cost(&root2, &q2, pos, rot) < solver.cost(&root, &q, pos, rot) {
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
        Ok((traj, targets))
    }

    /// Lifts the root wherever a foot's geometry is below the ground (z = 0), so that no frame
    /// goes through it; planted frames were already aimed at the ground by the targets.
    pub fn put_feet_on_ground(&self, traj: &mut Trajectory) {
        let mut poses = vec![];
        for f in &mut traj.frames {
            self.robot
                .forward_kinematics(&f.root.isometry(), &f.positions, &mut poses);
            let low = self
                .feet
                .iter()
                .map(|&l| lowest_point_z(&self.robot, l, &poses[l]))
                .fold(f64::INFINITY, f64::min);
            if low < 0.0 {
                f.root.position[2] -= low;
            }
        }
    }

    /// Fills each frame's `links` (mapped links' FK positions) and returns the distance of each
    /// body's point from its target (`targets`: per frame, per body).
    pub fn evaluate(&self, traj: &mut Trajectory, targets: &[Vec<Vector3<f64>>]) -> FkError {
        let names: Vec<String> = self
            .bodies
            .iter()
            .map(|b| self.skeleton.joint_names[b.joint].to_string())
            .collect();
        let mut errs = vec![];
        let mut poses = vec![];
        for (f, tg) in traj.frames.iter_mut().zip(targets) {
            self.robot
                .forward_kinematics(&f.root.isometry(), &f.positions, &mut poses);
            f.links = self
                .bodies
                .iter()
                .map(|b| poses[b.link].translation.vector.into())
                .collect();
            errs.push(
                self.bodies
                    .iter()
                    .zip(tg)
                    .map(|(b, t)| {
                        ((poses[b.link] * nalgebra::Point3::from(b.offset_m)).coords - t).norm()
                    })
                    .collect::<Vec<f64>>(),
            );
        }
        let at_limit = values_at_limits(&self.robot, traj);
        FkError::from_errors(&names, &errs, at_limit, self.robot.num_dofs())
    }
}

/// What one frame's solve aims at: the targets, the previous frame, the hard bounds.
#[derive(Clone, Copy)]
struct FrameGoal<'a> {
    q_prev: &'a [f64],
    pos: &'a [Vector3<f64>],
    rot: &'a [Option<UnitQuaternion<f64>>],
    lo: &'a [f64],
    hi: &'a [f64],
}

/// The IK of one map: bounds and one damped least-squares step.
struct Solver<'a> {
    map: &'a JointMap,
    /// Position limits per configuration index (locked joints pinned).
    limits: Vec<[f64; 2]>,
    /// Velocity limits per configuration index.
    vmax: Vec<f64>,
    /// Per body: the configuration indices on its chain from the root.
    chains: Vec<Vec<usize>>,
    /// The rest configuration.
    rest: Vec<f64>,
}

impl<'a> Solver<'a> {
    fn new(map: &'a JointMap) -> Self {
        let r = &map.robot;
        let mut limits: Vec<[f64; 2]> = r.dof_links.iter().map(|&l| r.links[l].limits).collect();
        for &(d, v) in &map.locked {
            limits[d] = [v, v];
        }
        let vmax = r
            .dof_links
            .iter()
            .map(|&l| r.links[l].velocity_limit)
            .collect();
        let chains = map
            .bodies
            .iter()
            .map(|b| {
                r.chain(0, b.link)
                    .expect("every link descends from the root")
                    .into_iter()
                    .filter_map(|l| r.links[l].dof)
                    .collect()
            })
            .collect();
        Solver {
            map,
            limits,
            vmax,
            chains,
            rest: map.rest_configuration(),
        }
    }

    /// Hard bounds of a frame: position limits, and within `vmax * dt` of the previous frame.
    fn bounds(&self, prev: Option<&[f64]>, dt: f64) -> (Vec<f64>, Vec<f64>) {
        let mut lo: Vec<f64> = self.limits.iter().map(|l| l[0]).collect();
        let mut hi: Vec<f64> = self.limits.iter().map(|l| l[1]).collect();
        if let Some(q) = prev {
            for d in 0..q.len() {
                lo[d] = lo[d].max(q[d] - self.vmax[d] * dt);
                hi[d] = hi[d].min(q[d] + self.vmax[d] * dt);
            }
        }
        (lo, hi)
    }

    /// Up to `iters` steps, until one is smaller than [`IK_STEP_TOLERANCE`].
    fn solve(&self, root: &mut Isometry3<f64>, q: &mut [f64], goal: &FrameGoal, iters: usize) {
        for _ in 0..iters {
            if self.step(root, q, goal) < IK_STEP_TOLERANCE {
                break;
            }
        }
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

    /// The weighted squared residual the steps minimise (targets only).
    fn cost(
        &self,
        root: &Isometry3<f64>,
        q: &[f64],
        pos: &[Vector3<f64>],
        rot: &[Option<UnitQuaternion<f64>>],
    ) -> f64 {
        let (poses, pts) = self.points(root, q);
        self.map
            .bodies
            .iter()
            .enumerate()
            .map(|(i, b)| {
                let r = rot[i].map_or(0.0, |t| {
                    b.orientation_weight
                        * (t * poses[b.link].rotation.inverse())
                            .scaled_axis()
                            .norm_squared()
                });
                b.position_weight * (pts[i] - pos[i]).norm_squared() + r
            })
            .sum()
    }

    /// One projected Levenberg-Marquardt step; returns its size (max norm).
    fn step(&self, root: &mut Isometry3<f64>, q: &mut [f64], goal: &FrameGoal) -> f64 {
        let FrameGoal {
            q_prev,
            pos,
            rot,
            lo,
            hi,
        } = *goal;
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
        let rows: usize = self
            .map
            .bodies
            .iter()
            .zip(rot)
            .map(|(_, o)| 3 + 3 * o.is_some() as usize)
            .sum();
        let mut j = DMatrix::<f64>::zeros(rows, m);
        let mut e = DVector::<f64>::zeros(rows);
        let mut row = 0;
        for (bi, b) in self.map.bodies.iter().enumerate() {
            let pose = poses[b.link];
            let point = (pose * nalgebra::Point3::from(b.offset_m)).coords;
            let w = b.position_weight.sqrt();
            let err = pos[bi] - point;
            let rw = rot[bi].map(|_| b.orientation_weight.sqrt());
            for k in 0..3 {
                e[row + k] = w * err[k];
                j[(row + k, k)] = w;
            }
            // d point / d root rotation (world axis-angle): omega x (point - root).
            let lever = point - root.translation.vector;
            let skew = -lever.cross_matrix();
            j.view_mut((row, 3), (3, 3)).copy_from(&(skew * w));
            if let (Some(target), Some(rw)) = (rot[bi], rw) {
                let er = (target * pose.rotation.inverse()).scaled_axis();
                for k in 0..3 {
                    e[row + 3 + k] = rw * er[k];
                    j[(row + 3 + k, 3 + k)] = rw;
                }
            }
            for &d in &self.chains[bi] {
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
                    j[(row + k, c)] = w * dp[k];
                }
                if let Some(rw) = rw {
                    for k in 0..3 {
                        j[(row + 3 + k, c)] = rw * dr[k];
                    }
                }
            }
            row += 3 + 3 * rw.is_some() as usize;
        }
        let mut a = j.transpose() * &j;
        let mut g = j.transpose() * &e;
        let (wp, wr) = (self.map.posture_weight, self.map.rest_weight);
        for i in 0..m {
            a[(i, i)] += IK_DAMPING;
        }
        for (k, &d) in free.iter().enumerate() {
            a[(6 + k, 6 + k)] += wp + wr;
            g[6 + k] -= wp * (q[d] - q_prev[d]) + wr * (q[d] - self.rest[d]);
        }
        let Some(chol) = a.cholesky() else {
            return 0.0;
        };
        let dx = chol.solve(&g);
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
