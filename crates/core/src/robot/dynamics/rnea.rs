//! Floating-base rigid-body dynamics on a [`Robot`]: the recursive Newton-Euler algorithm
//! (Featherstone, "Rigid Body Dynamics Algorithms", 2008, table 5.1, with the floating base of
//! chapter 9 as a 6-DoF joint whose wrench is the first six rows of `tau`), the centre of mass
//! and the centroidal momentum `h_G = [m v_G; k_G]` (Orin & Goswami, "Centroidal momentum
//! matrix of a humanoid robot", 2008: the links' momenta carried to the CoM and summed).
//!
//! Spatial vectors are kept as pairs of 3-vectors in each link's own frame (Featherstone's
//! convention): motions `(omega, v)` with `v` the velocity of the point at the frame origin,
//! forces `(n, f)` with `n` the moment about that origin. Fixed joints are links without a
//! motion subspace: they carry their child's inertia up the tree unchanged, which is the same as
//! merging the two bodies (what Pinocchio's URDF parser does).

use nalgebra::{Isometry3, Matrix3, Vector3};

use crate::robot::model::{JointKind, Robot};

/// Standard gravity, m/s^2 (Pinocchio's default `model.gravity`).
pub const GRAVITY_MPS2: f64 = 9.81;

/// A floating-base state in Pinocchio's free-flyer convention: the base twist is the base
/// frame origin's linear velocity and the angular velocity, both in the base (local) frame,
/// and its acceleration is the time derivative of that 6-vector (the spatial acceleration in
/// body coordinates, `pin.rnea`'s `a[0:6]`).
#[derive(Debug, Clone, Copy)]
pub struct FloatingState<'a> {
    /// World pose of the root link.
    pub root: Isometry3<f64>,
    /// Joint values, in [`Robot::joint_names`] order.
    pub q: &'a [f64],
    /// Base twist `[v_x, v_y, v_z, w_x, w_y, w_z]` in the base frame (m/s, rad/s).
    pub base_velocity: [f64; 6],
    /// Joint velocities.
    pub qd: &'a [f64],
    /// Time derivative of `base_velocity` (m/s^2, rad/s^2).
    pub base_acceleration: [f64; 6],
    /// Joint accelerations.
    pub qdd: &'a [f64],
}

/// What the inverse dynamics of one state gives.
#[derive(Debug, Clone, Default)]
pub struct InverseDynamics {
    /// The base rows of `tau = M(q) a + h(q, v)`: the wrench `[f; n]` (N, N m) the environment
    /// must apply to the base, in the base frame about its origin (`pin.rnea(...)[0:6]`).
    pub base_wrench: [f64; 6],
    /// The joint rows, in [`Robot::joint_names`] order (N m or N).
    pub joint_torques: Vec<f64>,
    /// Centre of mass, world, metres.
    pub com_m: Vector3<f64>,
    /// Centroidal momentum `[m v_G (kg m/s); k_G (kg m^2/s)]`, world axes, about the centre of
    /// mass (`pin.computeCentroidalMomentum`'s `hg`).
    pub centroidal_momentum: [f64; 6],
    /// World pose of every link.
    pub poses: Vec<Isometry3<f64>>,
}

/// Mass properties of a whole robot, independent of its state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MassProperties {
    /// Total mass, kg.
    pub mass_kg: f64,
}

/// Total mass of a robot's links.
pub fn mass_properties(robot: &Robot) -> MassProperties {
    MassProperties {
        mass_kg: robot.links.iter().map(|l| l.inertial.mass_kg).sum(),
    }
}

/// Centre of mass (world, metres) from link poses (as [`Robot::forward_kinematics`] gives).
pub fn center_of_mass(robot: &Robot, poses: &[Isometry3<f64>]) -> Vector3<f64> {
    let (mut m, mut c) = (0.0, Vector3::zeros());
    for (l, p) in robot.links.iter().zip(poses) {
        let mi = l.inertial.mass_kg;
        m += mi;
        c += mi * (p * nalgebra::Point3::from(l.inertial.com_m)).coords;
    }
    if m > 0.0 {
        c / m
    } else {
        c
    }
}

/// Spatial inertia times a motion `(w, v)` at the link origin: `(I_c w + c x f, m (v + w x c))`,
/// the momentum about the origin (Featherstone ch. 2, in 3-vector form).
fn inertia_times(
    m: f64,
    c: &Vector3<f64>,
    ic: &Matrix3<f64>,
    w: &Vector3<f64>,
    v: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    let f = m * (v + w.cross(c));
    (ic * w + c.cross(&f), f)
}

/// Scratch space reused across frames (no allocation per call after the first).
#[derive(Debug, Clone, Default)]
pub struct Workspace {
    w: Vec<Vector3<f64>>,
    v: Vec<Vector3<f64>>,
    dw: Vec<Vector3<f64>>,
    dv: Vec<Vector3<f64>>,
    n: Vec<Vector3<f64>>,
    f: Vec<Vector3<f64>>,
    rel: Vec<Isometry3<f64>>,
}

/// Floating-base inverse dynamics with gravity `-GRAVITY_MPS2` along world z, plus the centre
/// of mass and the centroidal momentum of the same state.
pub fn inverse_dynamics(robot: &Robot, s: &FloatingState, ws: &mut Workspace) -> InverseDynamics {
    let nl = robot.links.len();
    let nd = robot.num_dofs();
    assert!(
        s.q.len() == nd && s.qd.len() == nd && s.qdd.len() == nd,
        "state size"
    );
    for b in [
        &mut ws.w, &mut ws.v, &mut ws.dw, &mut ws.dv, &mut ws.n, &mut ws.f,
    ] {
        b.clear();
        b.resize(nl, Vector3::zeros());
    }
    ws.rel.clear();
    let mut poses = Vec::with_capacity(nl);
    poses.push(s.root);
    ws.rel.push(Isometry3::identity());
    let bv = &s.base_velocity;
    let ba = &s.base_acceleration;
    ws.w[0] = Vector3::new(bv[3], bv[4], bv[5]);
    ws.v[0] = Vector3::new(bv[0], bv[1], bv[2]);
    ws.dw[0] = Vector3::new(ba[3], ba[4], ba[5]);
    // Gravity as a fictitious upward acceleration of the base (Featherstone ch. 5).
    let g_base = s.root.rotation.inverse() * Vector3::new(0.0, 0.0, GRAVITY_MPS2);
    ws.dv[0] = Vector3::new(ba[0], ba[1], ba[2]) + g_base;
    let identity = Isometry3::identity();
    // Forward pass: velocities, accelerations, then each link's net force.
    for i in 0..nl {
        let l = &robot.links[i];
        if let Some(p) = l.parent {
            let rel = robot.link_pose_from_parent(i, &identity, s.q);
            poses.push(poses[p] * rel);
            // Parent motion into this frame: w_c = R^T w_p, v_c = R^T (v_p + w_p x r).
            let rt = rel.rotation.inverse();
            let r = rel.translation.vector;
            let (wp, vp, dwp, dvp) = (ws.w[p], ws.v[p], ws.dw[p], ws.dv[p]);
            let mut w = rt * wp;
            let mut v = rt * (vp + wp.cross(&r));
            let mut dw = rt * dwp;
            let mut dv = rt * (dvp + dwp.cross(&r));
            if let Some(d) = l.dof {
                let a = l.axis.into_inner();
                match l.kind {
                    JointKind::Revolute => {
                        let sq = a * s.qd[d];
                        w += sq;
                        // v x (S qd), as in table 5.1 (the S qd x S qd term vanishes).
                        dw += a * s.qdd[d] + w.cross(&sq);
                        dv += v.cross(&sq);
                    }
                    JointKind::Prismatic => {
                        let sq = a * s.qd[d];
                        v += sq;
                        dv += a * s.qdd[d] + w.cross(&sq);
                    }
                    JointKind::Fixed => {}
                }
            }
            ws.w[i] = w;
            ws.v[i] = v;
            ws.dw[i] = dw;
            ws.dv[i] = dv;
            ws.rel.push(rel);
        }
        let ine = &l.inertial;
        let (m, c, ic) = (ine.mass_kg, ine.com_m, ine.inertia_kgm2);
        let (w, v) = (ws.w[i], ws.v[i]);
        let (na, fa) = inertia_times(m, &c, &ic, &ws.dw[i], &ws.dv[i]);
        let (nh, fh) = inertia_times(m, &c, &ic, &w, &v);
        // f = I a + v x* (I v), with (w, v) x* (n, f) = (w x n + v x f, w x f).
        ws.n[i] = na + w.cross(&nh) + v.cross(&fh);
        ws.f[i] = fa + w.cross(&fh);
    }
    // Backward pass: joint torques, forces carried to the parents.
    let mut tau = vec![0.0; nd];
    for i in (1..nl).rev() {
        let l = &robot.links[i];
        if let Some(d) = l.dof {
            let a = l.axis.into_inner();
            tau[d] = match l.kind {
                JointKind::Revolute => a.dot(&ws.n[i]),
                JointKind::Prismatic => a.dot(&ws.f[i]),
                JointKind::Fixed => 0.0,
            };
        }
        let p = l.parent.expect("non-root");
        let rel = ws.rel[i];
        let f = rel.rotation * ws.f[i];
        let n = rel.rotation * ws.n[i] + rel.translation.vector.cross(&f);
        ws.f[p] += f;
        ws.n[p] += n;
    }
    let com = center_of_mass(robot, &poses);
    // Centroidal momentum, link by link in world axes about the centre of mass.
    let (mut hl, mut k) = (Vector3::zeros(), Vector3::zeros());
    for (i, l) in robot.links.iter().enumerate() {
        let ine = &l.inertial;
        if ine.mass_kg == 0.0 {
            continue;
        }
        let r = poses[i].rotation;
        let v_com = r * (ws.v[i] + ws.w[i].cross(&ine.com_m));
        let p_com = poses[i] * nalgebra::Point3::from(ine.com_m);
        let mv = ine.mass_kg * v_com;
        hl += mv;
        k += r * (ine.inertia_kgm2 * ws.w[i]) + (p_com.coords - com).cross(&mv);
    }
    InverseDynamics {
        base_wrench: [
            ws.f[0].x, ws.f[0].y, ws.f[0].z, ws.n[0].x, ws.n[0].y, ws.n[0].z,
        ],
        joint_torques: tau,
        com_m: com,
        centroidal_momentum: [hl.x, hl.y, hl.z, k.x, k.y, k.z],
        poses,
    }
}
