//! Dynamic feasibility of a trajectory on the robot's own inertias: can the robot physically do
//! the motion, with its feet as the only contacts?
//!
//! Per frame, from the URDF masses, centres of mass and inertia tensors ([`rnea`]):
//! the floating-base inverse dynamics `tau = M(q) a + h(q, v)` (all `6 + n` rows), the centre of
//! mass and the centroidal momentum; then the contact problem ([`contact`]): the points of each
//! foot's collision geometry within [`CONTACT_TOLERANCE_M`] of the floor, the contact forces that
//! best supply the base rows (the whole body's Newton-Euler equation: rate of centroidal momentum
//! plus gravity) inside the friction cones, what no contact explains (the residual), the
//! zero-moment point against the support polygon, and the joint torques `tau - J_c^T f` against
//! the URDF effort limits. [`DynamicsReport`] holds it all with a summary and a verdict.
//!
//! Derivatives come from the trajectory at its own rate by central finite differences (one-sided
//! velocities at the ends, the neighbour's acceleration there). The base uses the world frame:
//! `p_dot`, `p_ddot` of the root position, and the body angular velocity and acceleration from
//! `w_k = (log(R_k^T R_k+1) - log(R_k^T R_k-1)) / 2 dt`, `w_dot_k = (log(R_k^T R_k+1) +
//! log(R_k^T R_k-1)) / dt^2`; these become Pinocchio's free-flyer twist `v = [R^T p_dot; w]`
//! and its derivative `a = [R^T p_ddot - w x R^T p_dot; w_dot]` ([`FloatingState`]).
//!
//! What a balance filter builds on, per frame ([`DynamicsFrame`]): the ZMP `zmp_m` (x, y on the
//! floor), the support polygon `support_polygon_m` (its vertices, counter-clockwise, z = the
//! ground), the centre of mass `com_m` and its acceleration `com_acceleration_mps2`; the total
//! mass is [`DynamicsModel::mass_kg`] (and the summary's `mass_kg`).
//!
//! ```no_run
//! use reindiffuse_core::robot::dynamics::{DynamicsModel, DynamicsParams};
//! use reindiffuse_core::robot::{JointMap, Target};
//! let map = JointMap::load("urdf/g1.yaml")?;
//! let model = DynamicsModel::from_map(&map)?;
//! # let joints = ndarray::Array3::<f32>::zeros((40, 22, 3));
//! let traj = Target::Mapped(Box::new(map)).retarget(joints.view(), 20.0, Some(50.0))?;
//! let report = model.check(&traj, &DynamicsParams::default())?;
//! for f in &report.per_frame {
//!     println!("{:?} in {:?}", f.zmp_m, f.support_polygon_m);
//! }
//! println!("feasible: {}", report.feasible());
//! # anyhow::Ok(())
//! ```

pub mod contact;
pub mod report;
pub mod rnea;

use anyhow::{bail, Context, Result};
use nalgebra::{Isometry3, Vector3};

pub use contact::{
    convex_hull_2d, distance_outside, zero_moment_point, ContactProblem, ContactSolution,
    FootPoint, CONTACT_TOLERANCE_M,
};
pub use report::{
    DynamicsFrame, DynamicsReport, DynamicsSummary, Stats, Thresholds, ALLOWED_FRAME_FRACTION,
    MAX_EFFORT_RATIO, MAX_RESIDUAL_FRACTION, MAX_ZMP_OUTSIDE_M, ZMP_MIN_NORMAL_FRACTION,
};
pub use rnea::{
    center_of_mass, inverse_dynamics, mass_properties, FloatingState, InverseDynamics,
    MassProperties, Workspace, GRAVITY_MPS2,
};

use super::joint_map::JointMap;
use super::model::{JointKind, Robot};
use super::retarget::Trajectory;

/// Default friction coefficient between sole and floor.
pub const DEFAULT_FRICTION_MU: f64 = 0.7;

/// Parameters of the dynamics check.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DynamicsParams {
    /// Friction coefficient of the cone `||f_t|| <= mu f_n`.
    pub friction_mu: f64,
    /// Height of the floor, metres (REP 103 z).
    pub ground_height_m: f64,
    /// A foot point this close to the floor touches it, metres.
    pub contact_tolerance_m: f64,
    /// Thresholds of the summary and verdict.
    pub thresholds: Thresholds,
}

impl Default for DynamicsParams {
    fn default() -> Self {
        DynamicsParams {
            friction_mu: DEFAULT_FRICTION_MU,
            ground_height_m: 0.0,
            contact_tolerance_m: CONTACT_TOLERANCE_M,
            thresholds: Thresholds::default(),
        }
    }
}

/// A robot ready for the dynamics check: its tree with inertias, its feet and their candidate
/// contact points.
#[derive(Debug, Clone)]
pub struct DynamicsModel {
    /// The robot.
    pub robot: Robot,
    /// Left and right foot link (the one carrying the sole's collision geometry).
    pub feet: [usize; 2],
    /// Candidate contact points of each foot.
    pub foot_points: [Vec<FootPoint>; 2],
    /// Total mass, kg.
    pub mass_kg: f64,
    /// Height of the root origin above the lowest sole point in the rest pose (all joints 0,
    /// clamped into their limits), metres: the length that makes moments dimensionless.
    pub leg_length_m: f64,
}

impl DynamicsModel {
    /// For a robot and its two foot links (their collision geometry gives the contact points;
    /// a foot frame without geometry, such as a sole frame, uses the geometry of the link it is
    /// fixed to).
    pub fn new(robot: Robot, feet: [usize; 2]) -> Result<Self> {
        let mass_kg = mass_properties(&robot).mass_kg;
        if mass_kg <= 0.0 {
            bail!("robot {}: the URDF has no link with mass", robot.name);
        }
        let feet = feet.map(|mut l| {
            while robot.links[l].collisions.is_empty() && robot.links[l].kind == JointKind::Fixed {
                match robot.links[l].parent {
                    Some(p) => l = p,
                    None => break,
                }
            }
            l
        });
        let foot_points = feet.map(|l| contact::foot_points(&robot, l));
        for (f, p) in feet.iter().zip(&foot_points) {
            if p.is_empty() {
                bail!(
                    "foot link {} has no collision geometry to touch the floor with",
                    robot.links[*f].name
                );
            }
        }
        let q: Vec<f64> = robot
            .dof_links
            .iter()
            .map(|&l| 0.0f64.clamp(robot.links[l].limits[0], robot.links[l].limits[1]))
            .collect();
        let mut poses = vec![];
        robot.forward_kinematics(&Isometry3::identity(), &q, &mut poses);
        let lowest = (0..2)
            .flat_map(|k| foot_points[k].iter().map(move |p| (k, p)))
            .map(|(k, p)| p.world(&poses[feet[k]]).z)
            .fold(f64::INFINITY, f64::min);
        let leg_length_m = (-lowest).max(0.1);
        Ok(DynamicsModel {
            robot,
            feet,
            foot_points,
            mass_kg,
            leg_length_m,
        })
    }

    /// For a joint-mapped robot (its `feet`).
    pub fn from_map(map: &JointMap) -> Result<Self> {
        Self::new(map.robot.clone(), map.feet)
            .with_context(|| format!("dynamics model of {}", map.urdf_path.display()))
    }

    /// The floating-base states of a trajectory (finite differences, see the module docs).
    pub fn states(&self, traj: &Trajectory) -> Result<Vec<OwnedState>> {
        if traj.joint_names != self.robot.joint_names {
            bail!(
                "trajectory joints {:?} are not the robot's {:?}",
                traj.joint_names,
                self.robot.joint_names
            );
        }
        if traj.fps.is_nan() || traj.fps <= 0.0 {
            bail!("trajectory rate {} Hz is not positive", traj.fps);
        }
        Ok(finite_difference_states(traj))
    }

    /// Runs the check on a trajectory of this robot. The frames are independent (each its own
    /// inverse dynamics and contact problem), so they are split over up to
    /// [`CHECK_THREADS`] threads; the report is the same whatever the split.
    pub fn check(&self, traj: &Trajectory, params: &DynamicsParams) -> Result<DynamicsReport> {
        let states = self.states(traj)?;
        // Asked once: on Linux the answer reads the cgroup's CPU quota from /proc.
        static CORES: std::sync::OnceLock<usize> = std::sync::OnceLock::new();
        let cores =
            *CORES.get_or_init(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
        let threads = cores.clamp(1, CHECK_THREADS);
        let chunk = states.len().div_ceil(threads).max(1);
        let check_part = |first: usize, part: &[OwnedState]| -> Result<Vec<DynamicsFrame>> {
            let mut ws = Workspace::default();
            part.iter()
                .enumerate()
                .map(|(i, s)| {
                    let k = first + i;
                    let f = self
                        .check_state(&s.view(), params, &mut ws)
                        .with_context(|| format!("dynamics of frame {k}"))?;
                    Ok(DynamicsFrame {
                        frame: k,
                        t_s: traj.frames[k].t_s,
                        ..f
                    })
                })
                .collect()
        };
        let check_part = &check_part;
        let parts: Vec<Result<Vec<DynamicsFrame>>> = std::thread::scope(|scope| {
            let handles: Vec<_> = states
                .chunks(chunk)
                .enumerate()
                .map(|(c, part)| scope.spawn(move || check_part(c * chunk, part)))
                .collect();
            handles
                .into_iter()
                .map(|h| h.join().expect("a dynamics check thread panicked"))
                .collect()
        });
        let mut frames = Vec::with_capacity(states.len());
        for part in parts {
            frames.extend(part?);
        }
        Ok(DynamicsReport::from_frames(
            frames,
            traj.fps,
            self.mass_kg,
            self.leg_length_m,
            params.friction_mu,
            params.thresholds,
        ))
    }

    /// The balance part of the check on every frame of a trajectory of this robot (no contact
    /// forces, no torques): what a balance filter iterates on, a fraction of [`Self::check`]'s
    /// cost (the per-frame contact problem is most of it).
    pub fn zmp_frames(&self, traj: &Trajectory, params: &DynamicsParams) -> Result<Vec<ZmpFrame>> {
        let states = self.states(traj)?;
        let mut ws = Workspace::default();
        Ok(states
            .iter()
            .map(|s| self.zmp_state(&s.view(), params, &mut ws).2)
            .collect())
    }

    /// The inverse dynamics of one state, its contact points (foot, world point) and its
    /// balance part.
    fn zmp_state(
        &self,
        s: &FloatingState,
        params: &DynamicsParams,
        ws: &mut Workspace,
    ) -> (InverseDynamics, Vec<(usize, Vector3<f64>)>, ZmpFrame) {
        let mg = self.mass_kg * GRAVITY_MPS2;
        let id = inverse_dynamics(&self.robot, s, ws);
        let com = id.com_m;
        // The base rows in world axes, the moment carried from the base origin to the CoM.
        let r0 = s.root.rotation;
        let f = r0 * Vector3::new(id.base_wrench[0], id.base_wrench[1], id.base_wrench[2]);
        let n0 = r0 * Vector3::new(id.base_wrench[3], id.base_wrench[4], id.base_wrench[5]);
        let n_g = n0 + (s.root.translation.vector - com).cross(&f);
        let wrench = [f.x, f.y, f.z, n_g.x, n_g.y, n_g.z];
        // Contacts: per foot, the points near the floor, reduced to their patch's corners.
        let ground = params.ground_height_m;
        let mut points: Vec<(usize, Vector3<f64>)> = vec![];
        let mut feet_in_contact = [false; 2];
        for (k, in_contact) in feet_in_contact.iter_mut().enumerate() {
            let pose = &id.poses[self.feet[k]];
            let near: Vec<Vector3<f64>> = self.foot_points[k]
                .iter()
                .map(|p| p.world(pose))
                .filter(|w| w.z - ground <= params.contact_tolerance_m)
                .collect();
            if near.is_empty() {
                continue;
            }
            *in_contact = true;
            let hull = convex_hull_2d(&near.iter().map(|w| [w.x, w.y]).collect::<Vec<_>>());
            let step = hull.len().div_ceil(contact::MAX_POINTS_PER_FOOT).max(1);
            for h in hull.iter().step_by(step) {
                // The lowest of the points at that corner.
                let w = near
                    .iter()
                    .filter(|w| (w.x - h[0]).abs() < 1e-12 && (w.y - h[1]).abs() < 1e-12)
                    .min_by(|a, b| a.z.total_cmp(&b.z))
                    .expect("a hull vertex is one of the points");
                points.push((k, *w));
            }
        }
        let flight = points.is_empty();
        let support = convex_hull_2d(&points.iter().map(|(_, w)| [w.x, w.y]).collect::<Vec<_>>());
        let zmp = zero_moment_point(&f, &n_g, &com, ground, ZMP_MIN_NORMAL_FRACTION * mg);
        let zmp_outside = match (flight, zmp) {
            (false, Some(z)) => Some(distance_outside(&support, z)),
            _ => None,
        };
        let acc = f / self.mass_kg - Vector3::new(0.0, 0.0, GRAVITY_MPS2);
        let frame = ZmpFrame {
            feet_in_contact,
            support_polygon_m: support,
            com_m: com.into(),
            com_acceleration_mps2: acc.into(),
            needed_wrench: wrench,
            zmp_m: zmp,
            zmp_outside_m: zmp_outside,
            flight,
            flight_residual_fraction: if flight { f.norm() / mg } else { 0.0 },
        };
        (id, points, frame)
    }

    /// The check of one state (`frame` and `t_s` left 0).
    pub fn check_state(
        &self,
        s: &FloatingState,
        params: &DynamicsParams,
        ws: &mut Workspace,
    ) -> Result<DynamicsFrame> {
        let robot = &self.robot;
        let mg = self.mass_kg * GRAVITY_MPS2;
        let (id, points, z) = self.zmp_state(s, params, ws);
        let (wrench, com) = (z.needed_wrench, Vector3::from(z.com_m));
        let sol = ContactProblem {
            wrench,
            com_m: com,
            points_m: points.iter().map(|(_, w)| *w).collect(),
            mu: params.friction_mu,
            force_scale_n: mg,
            length_scale_m: self.leg_length_m,
        }
        .solve()?;
        // Joint torques: tau - J_c^T f, each force through the joints above its foot.
        let mut tau = id.joint_torques.clone();
        for ((k, p), fc) in points.iter().zip(&sol.forces_n) {
            let mut i = self.feet[*k];
            while let Some(parent) = robot.links[i].parent {
                let l = &robot.links[i];
                if let Some(d) = l.dof {
                    let pose = &id.poses[i];
                    let axis = pose.rotation * l.axis.into_inner();
                    tau[d] -= match l.kind {
                        JointKind::Revolute => axis.dot(&(p - pose.translation.vector).cross(fc)),
                        JointKind::Prismatic => axis.dot(fc),
                        JointKind::Fixed => 0.0,
                    };
                }
                i = parent;
            }
        }
        let (mut effort_ratio, mut effort_joint) = (0.0f64, String::new());
        for (d, t) in tau.iter().enumerate() {
            let r = t.abs() / robot.links[robot.dof_links[d]].effort_limit;
            if r > effort_ratio {
                effort_ratio = r;
                effort_joint = robot.joint_names[d].clone();
            }
        }
        let r = sol.residual;
        let rf = Vector3::new(r[0], r[1], r[2]).norm();
        let rm = Vector3::new(r[3], r[4], r[5]).norm();
        Ok(DynamicsFrame {
            frame: 0,
            t_s: 0.0,
            feet_in_contact: z.feet_in_contact,
            contact_points_m: points.iter().map(|(_, w)| [w.x, w.y, w.z]).collect(),
            support_polygon_m: z.support_polygon_m,
            com_m: z.com_m,
            com_acceleration_mps2: z.com_acceleration_mps2,
            centroidal_momentum: id.centroidal_momentum,
            needed_wrench: wrench,
            zmp_m: z.zmp_m,
            zmp_outside_m: z.zmp_outside_m,
            flight: z.flight,
            contact_forces_n: sol.forces_n.iter().map(|f| [f.x, f.y, f.z]).collect(),
            residual_force_fraction: rf / mg,
            residual_moment_nm: rm,
            residual_moment_fraction: rm / (mg * self.leg_length_m),
            joint_torques_nm: tau,
            effort_ratio,
            effort_joint,
        })
    }
}

/// Most threads [`DynamicsModel::check`] splits a trajectory's frames over: this box's two
/// cores (the node checks after sampling, when the other core is free); measured in
/// docs/robot.md.
pub const CHECK_THREADS: usize = 2;

/// The balance part of one frame's check ([`DynamicsModel::zmp_frames`]): the same values as
/// the [`DynamicsFrame`] fields of the same names.
#[derive(Debug, Clone, PartialEq)]
pub struct ZmpFrame {
    /// Whether the left / right foot has a point on the floor.
    pub feet_in_contact: [bool; 2],
    /// The support polygon, counter-clockwise `[x, y]`; empty in flight.
    pub support_polygon_m: Vec<[f64; 2]>,
    /// Centre of mass.
    pub com_m: [f64; 3],
    /// Centre-of-mass acceleration, m/s^2.
    pub com_acceleration_mps2: [f64; 3],
    /// The wrench the motion needs from the floor: force (N), then moment about the CoM (N m).
    pub needed_wrench: [f64; 6],
    /// Zero-moment point `[x, y]`; `None` without normal force.
    pub zmp_m: Option<[f64; 2]>,
    /// ZMP distance outside the support polygon; `None` in flight or without ZMP.
    pub zmp_outside_m: Option<f64>,
    /// No foot touches the floor.
    pub flight: bool,
    /// In flight, the needed force as a fraction of `m g` (no contact can supply any of it:
    /// the check's residual); 0 on contact frames.
    pub flight_residual_fraction: f64,
}

impl From<&DynamicsFrame> for ZmpFrame {
    fn from(f: &DynamicsFrame) -> Self {
        ZmpFrame {
            feet_in_contact: f.feet_in_contact,
            support_polygon_m: f.support_polygon_m.clone(),
            com_m: f.com_m,
            com_acceleration_mps2: f.com_acceleration_mps2,
            needed_wrench: f.needed_wrench,
            zmp_m: f.zmp_m,
            zmp_outside_m: f.zmp_outside_m,
            flight: f.flight,
            flight_residual_fraction: if f.flight {
                f.residual_force_fraction
            } else {
                0.0
            },
        }
    }
}

/// A floating-base state that owns its vectors ([`FloatingState`] borrows them).
#[derive(Debug, Clone)]
pub struct OwnedState {
    /// Root pose.
    pub root: Isometry3<f64>,
    /// Joint values.
    pub q: Vec<f64>,
    /// Base twist (Pinocchio free-flyer convention).
    pub base_velocity: [f64; 6],
    /// Joint velocities.
    pub qd: Vec<f64>,
    /// Base acceleration.
    pub base_acceleration: [f64; 6],
    /// Joint accelerations.
    pub qdd: Vec<f64>,
}

impl OwnedState {
    /// As a borrowed state.
    pub fn view(&self) -> FloatingState<'_> {
        FloatingState {
            root: self.root,
            q: &self.q,
            base_velocity: self.base_velocity,
            qd: &self.qd,
            base_acceleration: self.base_acceleration,
            qdd: &self.qdd,
        }
    }
}

/// Velocities and accelerations of every frame by finite differences (module docs).
fn finite_difference_states(traj: &Trajectory) -> Vec<OwnedState> {
    let n = traj.frames.len();
    let dt = 1.0 / traj.fps;
    let poses: Vec<Isometry3<f64>> = traj.frames.iter().map(|f| f.root.isometry()).collect();
    let nd = traj.joint_names.len();
    // (velocity, acceleration) at k from the neighbours; the ends take one-sided velocities and
    // the neighbour's acceleration.
    let mut out = Vec::with_capacity(n);
    for k in 0..n {
        let (lo, hi) = (k.saturating_sub(1), (k + 1).min(n - 1));
        let interior = k > 0 && k + 1 < n;
        let acc_at = if n < 3 { None } else { Some(k.clamp(1, n - 2)) };
        let span = (hi - lo) as f64 * dt;
        let q = traj.frames[k].positions.clone();
        let mut qd = vec![0.0; nd];
        let mut qdd = vec![0.0; nd];
        for d in 0..nd {
            let y = |i: usize| traj.frames[i].positions[d];
            if span > 0.0 {
                qd[d] = (y(hi) - y(lo)) / span;
            }
            if let Some(c) = acc_at {
                qdd[d] = (y(c + 1) - 2.0 * y(c) + y(c - 1)) / (dt * dt);
            }
        }
        let r = poses[k].rotation;
        let p = |i: usize| poses[i].translation.vector;
        let log = |from: usize, to: usize| {
            (poses[from].rotation.inverse() * poses[to].rotation).scaled_axis()
        };
        let pd = if span > 0.0 {
            (p(hi) - p(lo)) / span
        } else {
            Vector3::zeros()
        };
        let w = if interior {
            (log(k, k + 1) - log(k, k - 1)) / (2.0 * dt)
        } else if span > 0.0 {
            // One-sided: the relative rotation over the step, in the frame it starts from.
            log(lo, hi) / span
        } else {
            Vector3::zeros()
        };
        let (pdd, wd) = match acc_at {
            Some(c) => (
                (p(c + 1) - 2.0 * p(c) + p(c - 1)) / (dt * dt),
                (log(c, c + 1) + log(c, c - 1)) / (dt * dt),
            ),
            None => (Vector3::zeros(), Vector3::zeros()),
        };
        let v = r.inverse() * pd;
        let a = r.inverse() * pdd - w.cross(&v);
        out.push(OwnedState {
            root: poses[k],
            q,
            base_velocity: [v.x, v.y, v.z, w.x, w.y, w.z],
            qd,
            base_acceleration: [a.x, a.y, a.z, wd.x, wd.y, wd.z],
            qdd,
        });
    }
    out
}
