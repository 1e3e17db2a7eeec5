//! The typed result of the dynamics check: per-frame quantities and a summary against named
//! thresholds, with the verdict [`DynamicsReport::feasible`].

use serde::Serialize;

/// A residual force beyond this fraction of `m g` is a wrench no contact explains.
pub const MAX_RESIDUAL_FRACTION: f64 = 0.1;
/// A zero-moment point further than this outside the support polygon is a loss of balance,
/// metres.
pub const MAX_ZMP_OUTSIDE_M: f64 = 0.02;
/// A joint torque beyond this multiple of its URDF effort limit cannot be produced.
pub const MAX_EFFORT_RATIO: f64 = 1.0;
/// The verdict allows each failure on at most this fraction of the frames it applies to
/// (finite differences of a trajectory resampled from 20 fps spike at single frames).
pub const ALLOWED_FRAME_FRACTION: f64 = 0.05;
/// Below this fraction of `m g` of normal force the motion presses on nothing: no ZMP.
pub const ZMP_MIN_NORMAL_FRACTION: f64 = 0.05;

/// One frame of the dynamics check. Positions are world (REP 103, z up), metres.
#[derive(Debug, Clone, Serialize)]
pub struct DynamicsFrame {
    /// Frame index.
    pub frame: usize,
    /// Time from the start, seconds.
    pub t_s: f64,
    /// Whether the left / right foot (the map's `feet`) has a point on the floor.
    pub feet_in_contact: [bool; 2],
    /// The contact points (per foot, the corners of its contact patch), z at the point.
    pub contact_points_m: Vec<[f64; 3]>,
    /// The support polygon: convex hull of the contact points on the floor, counter-clockwise
    /// `[x, y]` (z = the ground height); empty in flight, 1-2 vertices for a point or an edge.
    pub support_polygon_m: Vec<[f64; 2]>,
    /// Centre of mass.
    pub com_m: [f64; 3],
    /// Centre-of-mass acceleration from the inverse dynamics, `F / m + g`, m/s^2.
    pub com_acceleration_mps2: [f64; 3],
    /// Centroidal momentum `[m v_G; k_G]` (kg m/s; kg m^2/s).
    pub centroidal_momentum: [f64; 6],
    /// The wrench the motion needs from the floor: force (N), then moment about the CoM (N m).
    pub needed_wrench: [f64; 6],
    /// Zero-moment point `[x, y]` on the floor; `None` without normal force.
    pub zmp_m: Option<[f64; 2]>,
    /// ZMP distance outside the support polygon (0 inside); `None` in flight or without ZMP.
    pub zmp_outside_m: Option<f64>,
    /// No foot touches the floor.
    pub flight: bool,
    /// The solved contact force at each contact point, N.
    pub contact_forces_n: Vec<[f64; 3]>,
    /// Residual force no admissible contact force explains, as a fraction of `m g`.
    pub residual_force_fraction: f64,
    /// Residual moment about the CoM, N m.
    pub residual_moment_nm: f64,
    /// Residual moment over `m g` times the leg length.
    pub residual_moment_fraction: f64,
    /// Joint torques `tau - J_c^T f`, in the trajectory's joint order, N m (N if prismatic).
    pub joint_torques_nm: Vec<f64>,
    /// Largest `|tau_j| / effort_limit_j` of the frame.
    pub effort_ratio: f64,
    /// The joint of that maximum.
    pub effort_joint: String,
}

/// Mean, median, 95th percentile and maximum of a per-frame quantity (0 when there are no
/// frames).
#[derive(Debug, Clone, Copy, Default, Serialize, PartialEq)]
pub struct Stats {
    /// Number of values.
    pub count: usize,
    /// Mean.
    pub mean: f64,
    /// Median (nearest rank).
    pub p50: f64,
    /// 95th percentile (nearest rank).
    pub p95: f64,
    /// Maximum.
    pub max: f64,
}

impl Stats {
    /// Of the given values.
    pub fn of(values: impl IntoIterator<Item = f64>) -> Self {
        let mut v: Vec<f64> = values.into_iter().collect();
        if v.is_empty() {
            return Stats::default();
        }
        v.sort_by(f64::total_cmp);
        let n = v.len();
        let rank = |p: f64| ((p * n as f64).ceil() as usize).clamp(1, n) - 1;
        Stats {
            count: n,
            mean: v.iter().sum::<f64>() / n as f64,
            p50: v[rank(0.5)],
            p95: v[rank(0.95)],
            max: v[n - 1],
        }
    }
}

/// The thresholds a summary is measured against.
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct Thresholds {
    /// [`MAX_RESIDUAL_FRACTION`].
    pub max_residual_fraction: f64,
    /// [`MAX_ZMP_OUTSIDE_M`].
    pub max_zmp_outside_m: f64,
    /// [`MAX_EFFORT_RATIO`].
    pub max_effort_ratio: f64,
    /// [`ALLOWED_FRAME_FRACTION`].
    pub allowed_frame_fraction: f64,
}

impl Default for Thresholds {
    fn default() -> Self {
        Thresholds {
            max_residual_fraction: MAX_RESIDUAL_FRACTION,
            max_zmp_outside_m: MAX_ZMP_OUTSIDE_M,
            max_effort_ratio: MAX_EFFORT_RATIO,
            allowed_frame_fraction: ALLOWED_FRAME_FRACTION,
        }
    }
}

/// The summary of a dynamics check.
#[derive(Debug, Clone, Serialize)]
pub struct DynamicsSummary {
    /// Frames checked.
    pub frames: usize,
    /// Rate the derivatives were taken at, Hz.
    pub rate_hz: f64,
    /// Total mass, kg.
    pub mass_kg: f64,
    /// Leg length (root origin above the soles in the rest pose), metres: the moment scale.
    pub leg_length_m: f64,
    /// Friction coefficient used.
    pub friction_mu: f64,
    /// Frames with a foot on the floor.
    pub contact_frames: usize,
    /// Frames with no foot on the floor.
    pub flight_frames: usize,
    /// Residual force / `m g` over the contact frames.
    pub residual_contact: Stats,
    /// Residual force / `m g` over the flight frames (0 for a ballistic flight).
    pub residual_flight: Stats,
    /// Residual moment / (`m g` leg length) over the contact frames.
    pub residual_moment_contact: Stats,
    /// ZMP distance outside the support polygon over the contact frames that have a ZMP, m.
    pub zmp_outside_m: Stats,
    /// Fraction of all frames whose residual force exceeds the threshold.
    pub residual_over_fraction: f64,
    /// Fraction of the contact frames whose ZMP is outside the support by more than the
    /// threshold (or has none).
    pub zmp_outside_fraction: f64,
    /// Fraction of frames with a joint beyond its effort limit.
    pub effort_over_fraction: f64,
    /// Largest torque / effort-limit ratio, its joint and frame.
    pub max_effort_ratio: f64,
    /// Joint of [`Self::max_effort_ratio`].
    pub max_effort_joint: String,
    /// Frame of [`Self::max_effort_ratio`].
    pub max_effort_frame: usize,
    /// The thresholds.
    pub thresholds: Thresholds,
    /// The verdict (see [`DynamicsReport::feasible`]).
    pub feasible: bool,
}

/// The dynamics check of a trajectory.
#[derive(Debug, Clone, Serialize)]
pub struct DynamicsReport {
    /// The summary.
    pub summary: DynamicsSummary,
    /// Per frame (cleared by callers that print only the summary).
    pub per_frame: Vec<DynamicsFrame>,
}

impl DynamicsReport {
    /// Summarises per-frame results against `th`.
    pub fn from_frames(
        frames: Vec<DynamicsFrame>,
        rate_hz: f64,
        mass_kg: f64,
        leg_length_m: f64,
        friction_mu: f64,
        th: Thresholds,
    ) -> Self {
        let n = frames.len();
        let contact: Vec<&DynamicsFrame> = frames.iter().filter(|f| !f.flight).collect();
        let flight: Vec<&DynamicsFrame> = frames.iter().filter(|f| f.flight).collect();
        let frac = |k: usize, of: usize| if of == 0 { 0.0 } else { k as f64 / of as f64 };
        let zmp_bad = contact
            .iter()
            .filter(|f| f.zmp_outside_m.is_none_or(|d| d > th.max_zmp_outside_m))
            .count();
        let (mut max_r, mut max_j, mut max_f) = (0.0f64, String::new(), 0usize);
        for f in &frames {
            if f.effort_ratio > max_r {
                (max_r, max_j, max_f) = (f.effort_ratio, f.effort_joint.clone(), f.frame);
            }
        }
        let residual_over = frac(
            frames
                .iter()
                .filter(|f| f.residual_force_fraction > th.max_residual_fraction)
                .count(),
            n,
        );
        let zmp_outside_fraction = frac(zmp_bad, contact.len());
        let effort_over = frac(
            frames
                .iter()
                .filter(|f| f.effort_ratio > th.max_effort_ratio)
                .count(),
            n,
        );
        let a = th.allowed_frame_fraction;
        let summary = DynamicsSummary {
            frames: n,
            rate_hz,
            mass_kg,
            leg_length_m,
            friction_mu,
            contact_frames: contact.len(),
            flight_frames: flight.len(),
            residual_contact: Stats::of(contact.iter().map(|f| f.residual_force_fraction)),
            residual_flight: Stats::of(flight.iter().map(|f| f.residual_force_fraction)),
            residual_moment_contact: Stats::of(contact.iter().map(|f| f.residual_moment_fraction)),
            zmp_outside_m: Stats::of(contact.iter().filter_map(|f| f.zmp_outside_m)),
            residual_over_fraction: residual_over,
            zmp_outside_fraction,
            effort_over_fraction: effort_over,
            max_effort_ratio: max_r,
            max_effort_joint: max_j,
            max_effort_frame: max_f,
            thresholds: th,
            feasible: residual_over <= a && zmp_outside_fraction <= a && effort_over <= a,
        };
        DynamicsReport {
            summary,
            per_frame: frames,
        }
    }

    /// Whether the robot can do the motion: on at most [`ALLOWED_FRAME_FRACTION`] of the frames
    /// each, a residual force over [`MAX_RESIDUAL_FRACTION`] of `m g`, a ZMP more than
    /// [`MAX_ZMP_OUTSIDE_M`] outside the support (of the contact frames), a torque over its
    /// effort limit.
    pub fn feasible(&self) -> bool {
        self.summary.feasible
    }
}
