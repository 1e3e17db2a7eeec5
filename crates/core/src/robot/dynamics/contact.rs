//! The contact problem of one frame: which foot points touch the floor, the support polygon
//! they span, the zero-moment point of the wrench the motion needs, and the contact forces
//! (unilateral, inside the friction cone) that best supply that wrench, solved as a small
//! second-order-cone QP with Clarabel (Goulart & Chen, "Clarabel: an interior-point solver for
//! conic programs with quadratic objectives", 2024).

use anyhow::{bail, Result};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use nalgebra::{Isometry3, Point3, Vector3};

use crate::robot::model::Robot;

/// A foot point within this of the floor touches it, metres (the G1's sole spheres in a
/// planted foot sit within a few millimetres of it; 1 cm leaves room for a sole on an edge).
pub const CONTACT_TOLERANCE_M: f64 = 0.01;

/// Weight of the regulariser `||f / (m g)||^2` beside the dimensionless residual: picks the
/// least-force solution among equally good ones without moving the residual measurably.
pub const FORCE_REGULARISATION: f64 = 1e-6;

/// Most support points kept per foot (the corners of its contact patch's convex hull).
pub const MAX_POINTS_PER_FOOT: usize = 8;

/// A point of a foot's collision geometry that can touch the floor: a hull vertex or box corner
/// (`radius_m` 0), or a sphere / capsule-end centre whose lowest point is `radius_m` below it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FootPoint {
    /// In the foot link's frame, metres.
    pub local_m: Vector3<f64>,
    /// Radius of the rounded shape it is the centre of, metres.
    pub radius_m: f64,
}

impl FootPoint {
    /// Lowest point in the world for the link pose (straight below a sphere centre).
    pub fn world(&self, pose: &Isometry3<f64>) -> Vector3<f64> {
        (pose * Point3::from(self.local_m)).coords - Vector3::new(0.0, 0.0, self.radius_m)
    }
}

/// The candidate contact points of a link's collision geometry.
pub fn foot_points(robot: &Robot, link: usize) -> Vec<FootPoint> {
    let mut out = Vec::new();
    for c in &robot.links[link].collisions {
        c.shape.for_each_rounded_point(|p, r| {
            out.push(FootPoint {
                local_m: (c.origin * Point3::from(p)).coords,
                radius_m: r,
            })
        });
    }
    out
}

/// Convex hull of points in the plane (Andrew's monotone chain), counter-clockwise, without
/// collinear points; one or two points come back as they are (deduplicated).
pub fn convex_hull_2d(points: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut p: Vec<[f64; 2]> = points.to_vec();
    p.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    p.dedup_by(|a, b| (a[0] - b[0]).abs() < 1e-12 && (a[1] - b[1]).abs() < 1e-12);
    if p.len() < 3 {
        return p;
    }
    let cross = |o: &[f64; 2], a: &[f64; 2], b: &[f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut h: Vec<[f64; 2]> = Vec::with_capacity(2 * p.len());
    for pass in 0..2 {
        let start = h.len();
        let iter: Box<dyn Iterator<Item = &[f64; 2]>> = if pass == 0 {
            Box::new(p.iter())
        } else {
            Box::new(p.iter().rev())
        };
        for q in iter {
            while h.len() >= start + 2 && cross(&h[h.len() - 2], &h[h.len() - 1], q) <= 1e-14 {
                h.pop();
            }
            h.push(*q);
        }
        h.pop();
    }
    h
}

/// Distance of `p` outside a convex polygon (counter-clockwise, as [`convex_hull_2d`] gives),
/// metres: 0 inside or on it; to the segment or point for a degenerate polygon of one or two
/// vertices; infinite for an empty one.
pub fn distance_outside(poly: &[[f64; 2]], p: [f64; 2]) -> f64 {
    let seg = |a: &[f64; 2], b: &[f64; 2]| {
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let l2 = dx * dx + dy * dy;
        let t = if l2 > 0.0 {
            (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / l2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        ((p[0] - a[0] - t * dx).powi(2) + (p[1] - a[1] - t * dy).powi(2)).sqrt()
    };
    match poly.len() {
        0 => f64::INFINITY,
        1 => seg(&poly[0], &poly[0]),
        2 => seg(&poly[0], &poly[1]),
        n => {
            let inside = (0..n).all(|i| {
                let (a, b) = (&poly[i], &poly[(i + 1) % n]);
                (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]) >= -1e-12
            });
            if inside {
                0.0
            } else {
                (0..n)
                    .map(|i| seg(&poly[i], &poly[(i + 1) % n]))
                    .fold(f64::INFINITY, f64::min)
            }
        }
    }
}

/// The zero-moment point on the plane `z = ground_m` of a contact wrench (force `f`, moment
/// `n_g` about the centre of mass `com`): where the wrench's moment has no horizontal part
/// (Vukobratovic & Borovac 2004; Sardain & Bessonnet 2004). `None` when the normal force is below
/// `min_normal_n` (no pressure: flight, or a pull on the floor).
pub fn zero_moment_point(
    f: &Vector3<f64>,
    n_g: &Vector3<f64>,
    com: &Vector3<f64>,
    ground_m: f64,
    min_normal_n: f64,
) -> Option<[f64; 2]> {
    if f.z <= min_normal_n {
        return None;
    }
    let h = com.z - ground_m;
    Some([
        com.x - (n_g.y + h * f.x) / f.z,
        com.y - (h * f.y - n_g.x) / f.z,
    ])
}

/// One frame's contact problem: supply `wrench` (world axes; force, then moment about `com`)
/// with forces at `points` (world), each in the friction cone `||f_t|| <= mu f_n`.
#[derive(Debug, Clone)]
pub struct ContactProblem {
    /// The wrench the motion needs from the floor: `[f (N); n about the CoM (N m)]`.
    pub wrench: [f64; 6],
    /// Centre of mass, world, metres (the moment reference).
    pub com_m: Vector3<f64>,
    /// Contact points, world, metres.
    pub points_m: Vec<Vector3<f64>>,
    /// Friction coefficient.
    pub mu: f64,
    /// The force scale `m g`, N: the residual's force rows are divided by it.
    pub force_scale_n: f64,
    /// The length scale, metres: the moment rows are divided by `m g` times it.
    pub length_scale_m: f64,
}

/// The solution of a [`ContactProblem`].
#[derive(Debug, Clone, Default)]
pub struct ContactSolution {
    /// Force at each point, world, N.
    pub forces_n: Vec<Vector3<f64>>,
    /// What no admissible force explains: `wrench - sum G_i f_i` (N; N m about the CoM).
    pub residual: [f64; 6],
}

impl ContactProblem {
    /// Minimises `||D (W - sum_i G_i f_i)||^2 + eps ||f / (m g)||^2` over the friction cones,
    /// with `G_i = [I; [p_i - c]x]` and `D` the force / moment scales, as a QP with one
    /// second-order cone per point (Clarabel's standard form `A x + s = b, s in K`).
    pub fn solve(&self) -> Result<ContactSolution> {
        let np = self.points_m.len();
        let w = self.wrench;
        if np == 0 {
            return Ok(ContactSolution {
                forces_n: vec![],
                residual: w,
            });
        }
        let (fs, ls) = (self.force_scale_n, self.length_scale_m);
        if fs.is_nan() || ls.is_nan() || self.mu.is_nan() || fs <= 0.0 || ls <= 0.0 || self.mu < 0.0
        {
            bail!(
                "contact problem: scales {fs} N, {ls} m and mu {} must be positive",
                self.mu
            );
        }
        // Unknowns x = f / (m g); rows of G~ = D G (m g): force rows I, moment rows [r]x / L.
        let nx = 3 * np;
        let mut g = vec![[0.0f64; 6]; nx]; // column j of G~ (6 rows)
        for (i, p) in self.points_m.iter().enumerate() {
            let r = p - self.com_m;
            for k in 0..3 {
                let mut e = Vector3::zeros();
                e[k] = 1.0;
                let m = r.cross(&e) / ls;
                g[3 * i + k] = [e.x, e.y, e.z, m.x, m.y, m.z];
            }
        }
        let wt = [
            w[0] / fs,
            w[1] / fs,
            w[2] / fs,
            w[3] / (fs * ls),
            w[4] / (fs * ls),
            w[5] / (fs * ls),
        ];
        // P = 2 (G~^T G~ + eps I), upper triangle, column-major; q = -2 G~^T w~.
        let dot = |a: &[f64; 6], b: &[f64; 6]| (0..6).map(|k| a[k] * b[k]).sum::<f64>();
        let (mut colptr, mut rowval, mut nzval) = (vec![0usize], vec![], vec![]);
        for j in 0..nx {
            for i in 0..=j {
                let mut v = 2.0 * dot(&g[i], &g[j]);
                if i == j {
                    v += 2.0 * FORCE_REGULARISATION;
                }
                rowval.push(i);
                nzval.push(v);
            }
            colptr.push(rowval.len());
        }
        let p_mat = CscMatrix::new(nx, nx, colptr, rowval, nzval);
        let q: Vec<f64> = g.iter().map(|c| -2.0 * dot(c, &wt)).collect();
        // Per point the cone (mu f_z, f_x, f_y) in SOC(3): s = b - A x with A = -C, b = 0.
        let (mut colptr, mut rowval, mut nzval) = (vec![0usize], vec![], vec![]);
        for i in 0..np {
            // x-column: row 3i+1; y-column: row 3i+2; z-column: row 3i.
            for (row, val) in [(3 * i + 1, -1.0), (3 * i + 2, -1.0), (3 * i, -self.mu)] {
                rowval.push(row);
                nzval.push(val);
                colptr.push(rowval.len());
            }
        }
        let a_mat = CscMatrix::new(nx, nx, colptr, rowval, nzval);
        let b = vec![0.0; nx];
        let cones = vec![SupportedConeT::SecondOrderConeT(3); np];
        // Iterative refinement of each KKT solve cost a third of the check's time and no digit
        // the cross-checks read (tests/robot_dynamics.rs: every frame against the reference).
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .iterative_refinement_enable(false)
            .build()
            .expect("valid Clarabel settings");
        let mut solver = DefaultSolver::new(&p_mat, &q, &a_mat, &b, &cones, settings)
            .map_err(|e| anyhow::anyhow!("contact problem: Clarabel refused it: {e:?}"))?;
        solver.solve();
        let st = solver.solution.status;
        if !matches!(st, SolverStatus::Solved | SolverStatus::AlmostSolved) {
            bail!("contact problem: Clarabel ended with {st:?}");
        }
        let x = &solver.solution.x;
        let forces_n: Vec<Vector3<f64>> = (0..np)
            .map(|i| Vector3::new(x[3 * i], x[3 * i + 1], x[3 * i + 2]) * fs)
            .collect();
        let mut residual = w;
        for (p, f) in self.points_m.iter().zip(&forces_n) {
            let m = (p - self.com_m).cross(f);
            for k in 0..3 {
                residual[k] -= f[k];
                residual[3 + k] -= m[k];
            }
        }
        Ok(ContactSolution { forces_n, residual })
    }
}
