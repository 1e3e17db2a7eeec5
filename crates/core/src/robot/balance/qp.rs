//! The balance filter's quadratic programme: the smallest smooth horizontal shift of the centre
//! of mass that puts the zero-moment point inside the support polygon on every contact frame and
//! makes the horizontal centre-of-mass motion ballistic in flight.
//!
//! The ZMP of a multibody system whose every point is translated horizontally by `δ(t)` moves
//! exactly as the cart-table model's (Kajita et al., "Biped walking pattern generation by using
//! preview control of zero-moment point", ICRA 2003, eq. 5): the angular momentum about the
//! centre of mass does not change, the centre of mass moves by `δ` and accelerates by `δ̈`, so
//!
//! `p'(t) = p(t) + δ(t) − z_G(t) / (g + z̈_G(t)) · δ̈(t)`
//!
//! is affine in `δ`. Kajita solves this tracking problem causally with a preview gain; the whole
//! trajectory is known here, so it is solved in one sparse QP over all frames (as the dynamics
//! filter of Yamane and Nakamura, "Dynamics filter", IEEE T-RA 2003, corrects a whole motion),
//! with `clarabel` (min ½xᵀPx + qᵀx s.t. Ax + s = b, s ≥ 0).

use anyhow::{bail, Result};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus, SupportedConeT,
};

use super::super::dynamics::{convex_hull_2d, GRAVITY_MPS2};

/// What the programme knows of one output frame.
#[derive(Debug, Clone)]
pub struct ShiftFrame {
    /// The ZMP on the ground `[x, y]` (metres) when a foot touches, `None` in flight.
    pub zmp_m: Option<[f64; 2]>,
    /// The support polygon's vertices on the ground (any order; its convex hull is used).
    pub support_m: Vec<[f64; 2]>,
    /// Height of the centre of mass above the ground, metres.
    pub com_height_m: f64,
    /// Vertical acceleration of the centre of mass, m/s².
    pub com_accel_z_mps2: f64,
    /// Horizontal acceleration of the centre of mass `[x, y]`, m/s² (flights).
    pub com_accel_xy_mps2: [f64; 2],
    /// Bounds of this frame's shift per axis, `[[x_min, y_min], [x_max, y_max]]` metres
    /// (within `±max_shift_m` whatever they say).
    pub shift_bounds_m: [[f64; 2]; 2],
    /// The foot offset ([`FootOffsets`]) that translates this frame's whole support polygon: a
    /// frame on one foot, in one of its stance phases; `None` elsewhere (two feet, flights, a
    /// foot landing or lifting).
    pub stance: Option<usize>,
}

/// Offsets of the planted feet the programme may choose besides the shift: one per stance phase
/// (a foot planted on consecutive input frames), constant while the foot stands, so it moves
/// the support polygon without a slide. A one-legged stance whose centre of mass the shift
/// cannot carry over the foot within the tracking tolerance has its foot moved towards it.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FootOffsets {
    /// Per offset `[[x_min, y_min], [x_max, y_max]]`, metres.
    pub bounds_m: Vec<[[f64; 2]; 2]>,
}

/// What [`com_shift_in`] chose.
#[derive(Debug, Clone, PartialEq)]
pub struct ShiftSolution {
    /// The shift's variables `[x, y]`, metres of centre-of-mass shift.
    pub shift_m: Vec<[f64; 2]>,
    /// The feet's offsets `[x, y]`, metres (as [`FootOffsets::bounds_m`]).
    pub foot_offsets_m: Vec<[f64; 2]>,
}

/// Weights and bounds of the programme.
#[derive(Debug, Clone, Copy)]
pub struct ShiftParams {
    /// Largest shift per axis, metres (the body-tracking tolerance it may spend).
    pub max_shift_m: f64,
    /// How far inside the support polygon's edges the ZMP is asked to be, metres.
    pub margin_m: f64,
    /// Weight of `|δ|²` (m⁻²).
    pub w_shift: f64,
    /// Weight of `|δ̇|²` ((m/s)⁻²).
    pub w_velocity: f64,
    /// Weight of `|δ̈|²` ((m/s²)⁻²).
    pub w_accel: f64,
    /// Weight of the ZMP's distance outside the (shrunk) polygon, per metre and frame: an exact
    /// (L1) penalty, so a frame the shift can bring inside is brought inside, and a frame beyond
    /// its reach costs in proportion to its distance, not its square (a squared penalty spent the
    /// shift budget on the frames it cannot save: on 012314 balanced 93 % of the contact frames
    /// after 2 passes, against 96 %, docs/robot.md).
    pub w_outside_per_m: f64,
    /// Weight of the squared horizontal centre-of-mass acceleration in flight ((m/s²)⁻²).
    pub w_flight: f64,
    /// Weight of a foot offset's square per frame it moves the support of (m⁻²): ten times the
    /// shift's, so the shift balances what it can and a foot moves only where it cannot.
    pub w_foot_offset: f64,
}

impl Default for ShiftParams {
    fn default() -> Self {
        ShiftParams {
            max_shift_m: 0.06,
            margin_m: 0.005,
            w_shift: 1.0,
            w_velocity: 1e-2,
            w_accel: 1e-4,
            w_outside_per_m: 1.0,
            w_flight: 1e-2,
            w_foot_offset: 10.0,
        }
    }
}

/// Half-planes `n·x ≤ d` whose intersection is the hull (a segment or a point: the half-planes
/// that pin a point to it), each moved inwards by `margin_m` where the hull has an inside.
pub fn half_planes(hull: &[[f64; 2]], margin_m: f64) -> Vec<([f64; 2], f64)> {
    let dot = |n: [f64; 2], p: [f64; 2]| n[0] * p[0] + n[1] * p[1];
    match hull.len() {
        0 => vec![],
        1 => {
            let v = hull[0];
            [[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]]
                .into_iter()
                .map(|n| (n, dot(n, v)))
                .collect()
        }
        2 => {
            let (a, b) = (hull[0], hull[1]);
            let l = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
            let u = [(b[0] - a[0]) / l, (b[1] - a[1]) / l];
            let n = [-u[1], u[0]];
            vec![
                (n, dot(n, a)),
                ([-n[0], -n[1]], -dot(n, a)),
                (u, dot(u, b)),
                ([-u[0], -u[1]], -dot(u, a)),
            ]
        }
        k => (0..k)
            .map(|i| {
                let (a, b) = (hull[i], hull[(i + 1) % k]);
                let l = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
                // Counter-clockwise: the outward normal is the edge turned clockwise.
                let n = [(b[1] - a[1]) / l, -(b[0] - a[0]) / l];
                (n, dot(n, a) - margin_m)
            })
            .collect(),
    }
}

/// `½xᵀPx + qᵀx` built from squared sparse rows: `P` is dense over the first `nq` variables
/// (the shifts; the slacks enter linearly), its upper triangle handed to Clarabel.
struct Quadratic {
    nq: usize,
    p: Vec<f64>,
    q: Vec<f64>,
}

impl Quadratic {
    fn new(nq: usize, n: usize) -> Self {
        Quadratic {
            nq,
            p: vec![0.0; nq * nq],
            q: vec![0.0; n],
        }
    }

    /// Adds `w (row·x − target)²` (as ½xᵀPx + qᵀx: P += 2w rowᵀrow, q −= 2w target row); the
    /// row's variables are shifts.
    fn add(&mut self, w: f64, row: &[(usize, f64)], target: f64) {
        for &(i, a) in row {
            self.q[i] -= 2.0 * w * target * a;
            for &(j, b) in row {
                if i <= j {
                    self.p[i * self.nq + j] += 2.0 * w * a * b;
                }
            }
        }
    }

    /// The upper triangle of `P` (`n` × `n`) in compressed columns.
    fn upper(&self, n: usize) -> CscMatrix<f64> {
        let (mut colptr, mut rowval, mut nzval) = (vec![0usize], vec![], vec![]);
        for j in 0..n {
            if j < self.nq {
                for i in 0..=j {
                    let v = self.p[i * self.nq + j];
                    if v != 0.0 {
                        rowval.push(i);
                        nzval.push(v);
                    }
                }
            }
            colptr.push(rowval.len());
        }
        CscMatrix::new(n, n, colptr, rowval, nzval)
    }
}

/// `Σ c_i · row_i` of sparse rows, merged by variable (rows of a few entries: a linear scan).
fn combine<'a>(terms: impl IntoIterator<Item = (f64, &'a [(usize, f64)])>) -> Vec<(usize, f64)> {
    let mut out: Vec<(usize, f64)> = vec![];
    for (c, row) in terms {
        for &(j, w) in row {
            match out.iter_mut().find(|(i, _)| *i == j) {
                Some((_, v)) => *v += c * w,
                None => out.push((j, c * w)),
            }
        }
    }
    out.retain(|(_, v)| *v != 0.0);
    out
}

/// Coefficients of `δ̈_k` over frames (second difference at `dt`; the ends mirror their
/// neighbour, `δ_{-1} = δ_0`, so a shift at rest stays at rest).
fn second_difference(k: usize, n: usize, dt: f64) -> Vec<(usize, f64)> {
    let s = 1.0 / (dt * dt);
    let prev = k.saturating_sub(1);
    let next = (k + 1).min(n - 1);
    combine([
        (s, &[(prev, 1.0)][..]),
        (-2.0 * s, &[(k, 1.0)]),
        (s, &[(next, 1.0)]),
    ])
}

/// Clarabel's gap and feasibility tolerances for the shift programme.
const QP_TOLERANCE: f64 = 1e-6;

/// How the programme's variables make each frame's shift: `δ_k = Σ_j w_kj x_j` per axis (sparse
/// rows, one per frame). The identity lets every frame move on its own; the balance filter's
/// basis is its own pipeline (the shift applied at the IK's input frames, interpolated to the
/// output rate and smoothed), so the programme only asks for shifts that pipeline can realise.
#[derive(Debug, Clone, PartialEq)]
pub struct ShiftBasis {
    /// Per frame, `(variable, weight)`.
    pub rows: Vec<Vec<(usize, f64)>>,
    /// Number of variables per axis.
    pub vars: usize,
}

impl ShiftBasis {
    /// One variable per frame.
    pub fn identity(n: usize) -> Self {
        ShiftBasis {
            rows: (0..n).map(|k| vec![(k, 1.0)]).collect(),
            vars: n,
        }
    }
}

/// The horizontal centre-of-mass shift `δ_k = [x, y]` (metres) for every frame: least squares of
/// the weights in `params`, the shifted ZMP (eq. in the module docs) inside each contact frame's
/// support polygon up to a penalised slack, `|δ|` within `max_shift_m` per axis and within each
/// frame's `shift_bounds_m`.
pub fn com_shift(frames: &[ShiftFrame], dt_s: f64, params: &ShiftParams) -> Result<Vec<[f64; 2]>> {
    let bounds: Vec<[[f64; 2]; 2]> = frames.iter().map(|f| f.shift_bounds_m).collect();
    let basis = ShiftBasis::identity(frames.len());
    let none = FootOffsets::default();
    Ok(com_shift_in(frames, &basis, &bounds, &none, dt_s, params)?.shift_m)
}

/// [`com_shift`] over the variables of `basis` (`frames.len()` rows) and the `feet`'s offsets:
/// the variables `[x, y]` (metres of centre-of-mass shift), each within `var_bounds_m` (per
/// variable `[[x_min, y_min], [x_max, y_max]]`, clamped to `±max_shift_m`), and the offsets
/// within theirs. The weights apply to the frames' shifts `δ_k`, the second differences at
/// `dt_s`; a frame's support polygon moves with the offset its [`ShiftFrame::stance`] names.
pub fn com_shift_in(
    frames: &[ShiftFrame],
    basis: &ShiftBasis,
    var_bounds_m: &[[[f64; 2]; 2]],
    feet: &FootOffsets,
    dt_s: f64,
    params: &ShiftParams,
) -> Result<ShiftSolution> {
    let n = frames.len();
    if n == 0 {
        return Ok(ShiftSolution {
            shift_m: vec![[0.0; 2]; basis.vars],
            foot_offsets_m: vec![[0.0; 2]; feet.bounds_m.len()],
        });
    }
    if !(dt_s > 0.0 && dt_s.is_finite()) {
        bail!("balance: the frame period must be positive, got {dt_s}");
    }
    if basis.rows.len() != n || var_bounds_m.len() != basis.vars {
        bail!(
            "balance: {} frames, a basis of {} rows over {} variables, {} bounds",
            n,
            basis.rows.len(),
            basis.vars,
            var_bounds_m.len()
        );
    }
    let m = basis.vars;
    let no = feet.bounds_m.len();
    if let Some(k) = (0..n).find(|&k| frames[k].stance.is_some_and(|i| i >= no)) {
        bail!(
            "balance: frame {k} names foot offset {:?} of {no}",
            frames[k].stance
        );
    }
    let contact: Vec<usize> = (0..n)
        .filter(|&k| frames[k].zmp_m.is_some() && !frames[k].support_m.is_empty())
        .collect();
    // Variables: x (m), y (m), the feet's offsets x, y (no each), one slack per contact frame.
    let (ox, oy, slack) = (2 * m, 2 * m + no, 2 * m + 2 * no);
    let nv = slack + contact.len();
    // Per frame, over the x variables (the y row is the same at offset m): δ_k, δ̇_k, δ̈_k.
    let shift = &basis.rows;
    let accel: Vec<Vec<(usize, f64)>> = (0..n)
        .map(|k| {
            let sd = second_difference(k, n, dt_s);
            combine(sd.iter().map(|&(c, v)| (v, &shift[c][..])))
        })
        .collect();
    let mut obj = smoothness(frames, shift, &accel, m, (ox, oy, slack), nv, dt_s, params);
    let mut rows: Vec<(Vec<(usize, f64)>, f64)> = vec![];
    for (ci, &k) in contact.iter().enumerate() {
        let f = &frames[k];
        let s = slack + ci;
        obj.q[s] += params.w_outside_per_m;
        let p = f.zmp_m.expect("contact frames have a ZMP");
        let gain = f.com_height_m / (GRAVITY_MPS2 + f.com_accel_z_mps2).max(1.0);
        // p'_axis = p_axis + δ_k − gain δ̈_k, as coefficients over one axis's variables.
        let e = combine([(1.0, &shift[k][..]), (-gain, &accel[k][..])]);
        let hull = convex_hull_2d(&f.support_m);
        for (nrm, d) in half_planes(&hull, params.margin_m) {
            let mut row: Vec<(usize, f64)> = vec![];
            for &(c, v) in &e {
                row.push((c, nrm[0] * v));
                row.push((m + c, nrm[1] * v));
            }
            if let Some(i) = f.stance {
                // The polygon translated by the offset: n·(p' − o) ≤ d.
                row.push((ox + i, -nrm[0]));
                row.push((oy + i, -nrm[1]));
            }
            row.push((s, -1.0));
            rows.push((row, d - nrm[0] * p[0] - nrm[1] * p[1]));
        }
        rows.push((vec![(s, -1.0)], 0.0));
    }
    for (j, b) in var_bounds_m.iter().enumerate() {
        for (a, axis) in [j, m + j].into_iter().enumerate() {
            let [lo, hi] = [0, 1].map(|i| b[i][a].clamp(-params.max_shift_m, params.max_shift_m));
            rows.push((vec![(axis, 1.0)], hi));
            rows.push((vec![(axis, -1.0)], -lo.min(hi)));
        }
    }
    for (i, b) in feet.bounds_m.iter().enumerate() {
        for (a, var) in [ox + i, oy + i].into_iter().enumerate() {
            rows.push((vec![(var, 1.0)], b[1][a]));
            rows.push((vec![(var, -1.0)], -b[0][a].min(b[1][a])));
        }
    }
    let x = solve(&obj, &rows, nv)?;
    Ok(ShiftSolution {
        shift_m: (0..m).map(|j| [x[j], x[m + j]]).collect(),
        foot_offsets_m: (0..no).map(|i| [x[ox + i], x[oy + i]]).collect(),
    })
}

/// The programme's quadratic terms: each frame's shift, its rate and its acceleration over the
/// `m` variables per axis (`shift`, `accel`: the x rows), the horizontal acceleration in flight,
/// the feet's offsets (at `ox`, `oy`) per frame they move; the slacks (from `slack`) enter
/// linearly and are added by the caller.
#[allow(clippy::too_many_arguments)]
fn smoothness(
    frames: &[ShiftFrame],
    shift: &[Vec<(usize, f64)>],
    accel: &[Vec<(usize, f64)>],
    m: usize,
    (ox, oy, slack): (usize, usize, usize),
    nv: usize,
    dt_s: f64,
    params: &ShiftParams,
) -> Quadratic {
    let n = frames.len();
    let y = |row: &[(usize, f64)]| -> Vec<(usize, f64)> {
        row.iter().map(|&(j, w)| (m + j, w)).collect()
    };
    let mut obj = Quadratic::new(slack, nv);
    for f in frames {
        if let Some(i) = f.stance {
            obj.add(params.w_foot_offset, &[(ox + i, 1.0)], 0.0);
            obj.add(params.w_foot_offset, &[(oy + i, 1.0)], 0.0);
        }
    }
    for (k, frame) in frames.iter().enumerate() {
        let mut terms = vec![(params.w_shift, shift[k].clone())];
        if k + 1 < n {
            let v = 1.0 / dt_s;
            let vel = combine([(v, &shift[k + 1][..]), (-v, &shift[k][..])]);
            terms.push((params.w_velocity, vel));
        }
        terms.push((params.w_accel, accel[k].clone()));
        for (w, row) in &terms {
            obj.add(*w, row, 0.0);
            obj.add(*w, &y(row), 0.0);
        }
        if frame.zmp_m.is_none() {
            // Ballistic flight: the shifted horizontal acceleration is zero.
            obj.add(params.w_flight, &accel[k], -frame.com_accel_xy_mps2[0]);
            obj.add(params.w_flight, &y(&accel[k]), -frame.com_accel_xy_mps2[1]);
        }
    }
    obj
}

/// Minimises `obj` over `nv` variables subject to `rows` (`row·x ≤ rhs`) with Clarabel.
fn solve(obj: &Quadratic, rows: &[(Vec<(usize, f64)>, f64)], nv: usize) -> Result<Vec<f64>> {
    let p = obj.upper(nv);
    let (mut ai, mut aj, mut av, mut b) = (vec![], vec![], vec![], vec![]);
    for (r, (row, rhs)) in rows.iter().enumerate() {
        for &(c, v) in row {
            ai.push(r);
            aj.push(c);
            av.push(v);
        }
        b.push(*rhs);
    }
    let a = CscMatrix::new_from_triplets(rows.len(), nv, ai, aj, av);
    let cones: [SupportedConeT<f64>; 1] = [NonnegativeConeT(rows.len())];
    // A micrometre of shift is far below what the IK realises: tolerances of 1e-6 instead of
    // Clarabel's 1e-8 save a third of the iterations. Iterative refinement of each KKT solve
    // doubled the solve time and changed no shift the filter applies (docs/robot.md).
    let settings = DefaultSettings {
        verbose: false,
        iterative_refinement_enable: false,
        tol_gap_abs: QP_TOLERANCE,
        tol_gap_rel: QP_TOLERANCE,
        tol_feas: QP_TOLERANCE,
        tol_ktratio: QP_TOLERANCE,
        ..DefaultSettings::default()
    };
    let mut solver = DefaultSolver::new(&p, &obj.q, &a, &b, &cones, settings)
        .map_err(|e| anyhow::anyhow!("balance: setting up the QP: {e:?}"))?;
    solver.solve();
    match solver.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {}
        s => bail!("balance: the QP ended {s:?}"),
    }
    Ok(solver.solution.x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::dynamics::distance_outside;

    fn square(c: [f64; 2], h: f64) -> Vec<[f64; 2]> {
        vec![
            [c[0] - h, c[1] - h],
            [c[0] + h, c[1] - h],
            [c[0] + h, c[1] + h],
            [c[0] - h, c[1] + h],
        ]
    }

    /// A contact frame over a 20 cm square foot at the origin, the CoM 0.7 m up, not accelerating.
    fn on_the_foot(zmp_m: [f64; 2]) -> ShiftFrame {
        ShiftFrame {
            zmp_m: Some(zmp_m),
            support_m: square([0.0, 0.0], 0.1),
            com_height_m: 0.7,
            com_accel_z_mps2: 0.0,
            com_accel_xy_mps2: [0.0, 0.0],
            shift_bounds_m: [[-1.0; 2], [1.0; 2]],
            stance: None,
        }
    }

    #[test]
    fn hull_and_distance() {
        let mut pts = square([0.0, 0.0], 0.1);
        pts.push([0.0, 0.0]);
        pts.push([0.05, 0.1]);
        let hull = convex_hull_2d(&pts);
        assert_eq!(hull.len(), 4);
        assert_eq!(distance_outside(&hull, [0.0, 0.05]), 0.0);
        assert!((distance_outside(&hull, [0.3, 0.0]) - 0.2).abs() < 1e-12);
        let seg = convex_hull_2d(&[[0.0, 0.0], [1.0, 0.0]]);
        assert!((distance_outside(&seg, [0.5, 0.2]) - 0.2).abs() < 1e-12);
    }

    /// A static stance whose ZMP is 4 cm in front of the foot: the shift moves it back inside
    /// (by 4 cm plus the margin), steadily, and the shifted ZMP by the cart-table equation is
    /// inside on every frame.
    #[test]
    fn a_static_lean_is_shifted_back_inside() {
        let n = 100;
        let dt = 0.02;
        let frames: Vec<ShiftFrame> = (0..n).map(|_| on_the_foot([0.14, 0.0])).collect();
        let p = ShiftParams::default();
        let d = com_shift(&frames, dt, &p).unwrap();
        for (k, s) in d.iter().enumerate() {
            assert!((s[0] + 0.04 + p.margin_m).abs() < 2e-3, "frame {k}: {s:?}");
            assert!(s[1].abs() < 1e-4);
        }
    }

    /// A ZMP that leaves the foot for a stretch: the shifted ZMP (cart-table, as the module docs
    /// derive) stays inside the polygon on every frame, the shift is bounded and smooth.
    #[test]
    fn a_transient_excursion_is_absorbed() {
        let n = 150;
        let dt = 0.02;
        let frames: Vec<ShiftFrame> = (0..n)
            .map(|k| {
                let t = k as f64 * dt;
                let bump = 0.05 * (-((t - 1.5) / 0.3).powi(2)).exp();
                on_the_foot([0.08 + bump, 0.02])
            })
            .collect();
        let p = ShiftParams::default();
        let d = com_shift(&frames, dt, &p).unwrap();
        let hull = square([0.0, 0.0], 0.1);
        for k in 0..n {
            let d2 = second_difference(k, n, dt)
                .iter()
                .map(|&(c, v)| v * d[c][0])
                .sum::<f64>();
            let zmp = frames[k].zmp_m.unwrap();
            let shifted = [zmp[0] + d[k][0] - 0.7 / GRAVITY_MPS2 * d2, zmp[1] + d[k][1]];
            assert!(
                distance_outside(&hull, shifted) < 1e-3,
                "frame {k}: {shifted:?}"
            );
            assert!(d[k][0].abs() <= p.max_shift_m + 1e-6);
        }
        // Frames far from the bump need (almost) no shift.
        assert!(
            d[5][0].abs() < 5e-3 && d[n - 5][0].abs() < 5e-3,
            "{:?}",
            (d[5], d[n - 5])
        );
    }

    /// A one-legged stance whose ZMP is 10 cm in front of the foot, beyond the shift's 6 cm:
    /// without a foot offset it stays outside; with one for its stance phase the foot moves
    /// forward by the rest and the ZMP is inside the moved polygon. Within the shift's reach the
    /// foot moves by a tenth of the shift (its weight is ten times the shift's).
    #[test]
    fn a_foot_moves_where_the_shift_cannot_reach() {
        let (n, dt) = (60, 0.02);
        let p = ShiftParams::default();
        let stance = |zmp_x: f64| -> Vec<ShiftFrame> {
            (0..n)
                .map(|_| ShiftFrame {
                    stance: Some(0),
                    ..on_the_foot([zmp_x, 0.0])
                })
                .collect()
        };
        let basis = ShiftBasis::identity(n);
        let bounds = vec![[[-1.0; 2], [1.0; 2]]; n];
        let feet = FootOffsets {
            bounds_m: vec![[[-0.06; 2], [0.06; 2]]],
        };
        let frames = stance(0.2);
        let unmoved: Vec<ShiftFrame> = frames
            .iter()
            .map(|f| ShiftFrame {
                stance: None,
                ..f.clone()
            })
            .collect();
        let alone = com_shift(&unmoved, dt, &p).unwrap();
        assert!(
            alone.iter().all(|d| (d[0] + p.max_shift_m).abs() < 1e-4),
            "{alone:?}"
        );
        let sol = com_shift_in(&frames, &basis, &bounds, &feet, dt, &p).unwrap();
        let o = sol.foot_offsets_m[0];
        for (k, d) in sol.shift_m.iter().enumerate() {
            // The ZMP (moved by the shift) against the foot (moved by the offset).
            let rel = 0.2 + d[0] - o[0];
            assert!(rel <= 0.1 - p.margin_m + 1e-4, "frame {k}: {d:?} {o:?}");
        }
        assert!(o[0] > 0.035 && o[0] <= 0.06 + 1e-9, "{o:?}");
        let near = com_shift_in(&stance(0.13), &basis, &bounds, &feet, dt, &p).unwrap();
        let (d, o) = (near.shift_m[n / 2][0], near.foot_offsets_m[0][0]);
        assert!(d < -0.025 && o > 0.0 && o < -d / 5.0, "shift {d}, foot {o}");
    }
}
