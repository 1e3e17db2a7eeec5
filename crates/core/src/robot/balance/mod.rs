//! The balance filter: makes a kinematically retargeted trajectory one the robot can balance, by
//! moving what the human motion leaves free, the pelvis's horizontal path (the upper body with
//! it, the planted feet fixed), so that the zero-moment point stays inside the support polygon
//! and flights stay ballistic (the vertical part: [`flight`]).
//!
//! In the spirit of ZMP preview control (Kajita et al. 2003) and of the dynamics filter of Yamane
//! and Nakamura (2003): the robot's own dynamics check ([`super::dynamics`]) gives, per output
//! frame, the ZMP, the support polygon and the centre of mass; [`qp::com_shift_in`] finds the
//! smallest smooth centre-of-mass shift that puts the ZMP inside (the cart-table relation is
//! exact for a horizontal translation of the whole body), its variables the shift at the IK's
//! input frames as the pipeline carries it to the output frames ([`shift_basis`]: interpolated,
//! smoothed); the shift moves the IK targets of every body above the feet (the knees by half, a
//! swinging foot with the body, a planted one not: [`body_shares`]), the IK runs again, and the
//! check measures the result. Where the shift cannot reach (a one-legged stance), the programme
//! moves the planted foot instead, by one offset per stance phase ([`stance_phases`],
//! [`FootOffsets`]): constant while it stands, blended while it swings ([`foot_displacements`]).
//! The centre of mass does not move one for one with the pelvis (the legs stay behind),
//! so the ratio is measured on each pass and the next pass corrects what is left
//! ([`BalanceParams::passes`]). Before the passes the flights are made ballistic vertically
//! ([`flight::ballistic_lifts_m`]: the whole robot lifted onto the parabola, a lift every pass's
//! output carries, so that the programme sees its vertical accelerations). The best pass (most
//! contact frames within [`BALANCED_ZMP_DISTANCE_M`] of the support) is kept, with the check
//! before and after.

pub mod flight;
pub mod qp;
pub mod smooth;

use anyhow::{bail, Result};
use ndarray::ArrayView3;
use serde::Serialize;

use super::dynamics::{DynamicsModel, DynamicsParams, DynamicsReport, ZmpFrame};
use super::ik::Targets;
use super::joint_map::JointMap;
use super::retarget::Trajectory;
use super::target::Target;
use super::timing::{limit_report, resample_points, resampled_times};
use flight::{ballistic_lifts_m, LiftBounds};
pub use qp::{
    com_shift, com_shift_in, FootOffsets, ShiftBasis, ShiftFrame, ShiftParams, ShiftSolution,
};
pub use smooth::{smooth, smooth_envelope, smooth_series, SMOOTHING_SIGMA_S};

/// A contact frame counts as balanced when its ZMP is within this distance of the support
/// polygon (metres): the acceptance bound, and the verdict of [`BalanceSummary`].
pub const BALANCED_ZMP_DISTANCE_M: f64 = 0.02;

/// The body-tracking tolerance a balanced pass keeps (metres): no mapped body farther than this
/// from its target ([`BalanceParams::max_tracking_m`]).
pub const MAX_TRACKING_M: f64 = 0.10;

/// Smallest share of the pelvis's reach (the tracking budgets) a pass's programme is solved with
/// (halving from 1) before the pass gives up on staying within the tracking tolerance.
pub const MIN_PASS_REACH: f64 = 0.25;

/// Share of the pelvis shift the knees' targets take (the feet stay planted: the shank tilts).
pub const KNEE_SHIFT_SHARE: f64 = 0.5;

/// A foot counts as swinging at an input frame when it is off the floor on every output frame
/// within this time of it (seconds): its target then moves with the body, and it is back in place
/// before it lands.
pub const SWING_MARGIN_S: f64 = 0.1;

/// What the filter does.
#[derive(Debug, Clone)]
pub struct BalanceParams {
    /// The shift programme's weights and bounds.
    pub shift: ShiftParams,
    /// Share of the pelvis shift the upper body's targets (spine, chest, arms) take: 1 moves
    /// them with the pelvis, more leans the trunk towards the shift (the upper body's mass
    /// moves the centre of mass farther for the same pelvis travel).
    pub upper_body_share: f64,
    /// Share of the pelvis shift a swinging foot's target takes ([`SWING_MARGIN_S`]; 0: the
    /// feet stay where the human has them; a planted foot never moves).
    pub swing_foot_share: f64,
    /// Largest offset of a planted foot per axis, metres ([`FootOffsets`]: a stance phase's foot
    /// moved towards the centre of mass where the shift cannot reach; 0 keeps the feet where
    /// the human has them).
    pub max_foot_offset_m: f64,
    /// Re-targeting passes after the first check (each: solve, shift, IK, check).
    pub passes: usize,
    /// The body-tracking tolerance, metres: a pass that takes a mapped body on a frame farther
    /// than this from its (unshifted) target, or than the pass's start has it there where that
    /// is farther, is solved again with a narrower reach ([`MIN_PASS_REACH`]), and if it still
    /// does is not kept and ends the passes (BeyondMimic's trackers hold bodies to ~10 cm).
    pub max_tracking_m: f64,
    /// Whether the flights are made ballistic vertically before the passes ([`flight`]; within
    /// the tracking tolerance, kept where the flight residual falls).
    pub ballistic_flights: bool,
    /// The dynamics check's parameters (friction, contact tolerance, thresholds).
    pub dynamics: DynamicsParams,
    /// Standard deviation of the Gaussian that smooths the output ([`smooth::smooth`]), seconds;
    /// 0 leaves the interpolated trajectory as it is.
    pub smoothing_sigma_s: f64,
}

impl Default for BalanceParams {
    fn default() -> Self {
        BalanceParams {
            shift: ShiftParams::default(),
            upper_body_share: 1.0,
            swing_foot_share: 1.0,
            max_foot_offset_m: 0.08,
            passes: 3,
            max_tracking_m: MAX_TRACKING_M,
            ballistic_flights: true,
            dynamics: DynamicsParams::default(),
            smoothing_sigma_s: SMOOTHING_SIGMA_S,
        }
    }
}

/// The balance of one trajectory, as the filter measures it.
#[derive(Debug, Clone, Default, Serialize, PartialEq)]
pub struct BalanceSummary {
    /// Frames with a foot on the floor.
    pub contact_frames: usize,
    /// Share of contact frames whose ZMP is within [`BALANCED_ZMP_DISTANCE_M`] of the support.
    pub zmp_balanced_fraction: f64,
    /// 95th percentile of the ZMP's distance outside the support on contact frames, metres.
    pub zmp_outside_p95_m: f64,
    /// Largest such distance, metres.
    pub zmp_outside_max_m: f64,
    /// Frames with no foot on the floor.
    pub flight_frames: usize,
    /// Mean residual force in flight as a fraction of m g (0 for a ballistic flight).
    pub flight_residual_mean: f64,
    /// Largest distance of a mapped body from its (unshifted) target, metres.
    pub tracking_max_m: f64,
    /// Mean distance of the mapped bodies from their targets, metres.
    pub tracking_mean_m: f64,
}

impl BalanceSummary {
    /// From a dynamics report and the trajectory it checked.
    pub fn of(report: &DynamicsReport, traj: &Trajectory) -> Self {
        let frames: Vec<ZmpFrame> = report.per_frame.iter().map(ZmpFrame::from).collect();
        Self::of_zmp(&frames, traj)
    }

    /// From the balance part of a check ([`DynamicsModel::zmp_frames`]) and the trajectory.
    pub fn of_zmp(frames: &[ZmpFrame], traj: &Trajectory) -> Self {
        let mut outside: Vec<f64> = frames
            .iter()
            .filter(|f| !f.flight)
            .map(|f| f.zmp_outside_m.unwrap_or(f64::INFINITY))
            .collect();
        outside.sort_by(f64::total_cmp);
        let n = outside.len();
        let flight: Vec<f64> = frames
            .iter()
            .filter(|f| f.flight)
            .map(|f| f.flight_residual_fraction)
            .collect();
        BalanceSummary {
            contact_frames: n,
            zmp_balanced_fraction: if n == 0 {
                1.0
            } else {
                outside
                    .iter()
                    .filter(|d| **d <= BALANCED_ZMP_DISTANCE_M)
                    .count() as f64
                    / n as f64
            },
            zmp_outside_p95_m: if n == 0 {
                0.0
            } else {
                outside[((n as f64 * 0.95).ceil() as usize).clamp(1, n) - 1]
            },
            zmp_outside_max_m: outside.last().copied().unwrap_or(0.0),
            flight_frames: flight.len(),
            flight_residual_mean: if flight.is_empty() {
                0.0
            } else {
                flight.iter().sum::<f64>() / flight.len() as f64
            },
            tracking_max_m: traj.fk_error.max_m,
            tracking_mean_m: traj.fk_error.mean_m,
        }
    }
}

/// Where the filter's time went, seconds summed over its passes (the first retarget and check
/// included): the node's diagnostics and the benchmark print it.
#[derive(Debug, Clone, Copy, Default, Serialize, PartialEq)]
pub struct BalanceTiming {
    /// The IK solves.
    pub ik_s: f64,
    /// Smoothing, lifting and measuring the outputs.
    pub output_s: f64,
    /// The dynamics checks.
    pub check_s: f64,
    /// The centre-of-mass shift programmes.
    pub qp_s: f64,
}

/// Adds the seconds `f` takes to `acc`.
fn timed<T>(acc: &mut f64, f: impl FnOnce() -> T) -> T {
    let t0 = std::time::Instant::now();
    let out = f();
    *acc += t0.elapsed().as_secs_f64();
    out
}

/// What the filter did: the check before and after, and the shift it applied.
#[derive(Debug, Clone, Serialize)]
pub struct BalanceReport {
    /// The kinematic retarget's balance.
    pub before: BalanceSummary,
    /// After smoothing alone (the first pass's start).
    pub smoothed: BalanceSummary,
    /// The kept pass's balance.
    pub after: BalanceSummary,
    /// The kept pass (0: the kinematic retarget was best).
    pub pass: usize,
    /// Largest horizontal pelvis shift applied, metres.
    pub max_pelvis_shift_m: f64,
    /// Largest horizontal offset of a planted foot applied, metres.
    pub max_foot_offset_m: f64,
    /// Largest vertical translation of the robot in flight applied, metres
    /// ([`BalanceParams::ballistic_flights`]; 0 when none was kept).
    pub max_flight_lift_m: f64,
    /// Where the time went.
    pub timing: BalanceTiming,
    /// The dynamics check of the kept trajectory.
    #[serde(skip)]
    pub dynamics: Option<DynamicsReport>,
}

/// The balance filter of one joint-mapped robot: its [`Target`] and its dynamics model.
pub struct BalanceFilter {
    target: Target,
    model: DynamicsModel,
}

impl BalanceFilter {
    /// For `target`, which must be a joint-mapped robot (the dynamics check needs the robot's
    /// inertias and feet: the t2m humanoid's URDF is a skeleton's).
    pub fn new(target: Target) -> Result<Self> {
        let Target::Mapped(map) = &target else {
            bail!("the balance filter needs a joint-mapped robot (--robot MAP.yaml)");
        };
        let model = DynamicsModel::from_map(map)?;
        Ok(BalanceFilter { target, model })
    }

    /// The robot retargeted onto.
    pub fn target(&self) -> &Target {
        &self.target
    }

    fn map(&self) -> &JointMap {
        match &self.target {
            Target::Mapped(m) => m,
            Target::Humanoid(_) => unreachable!("BalanceFilter::new admits mapped robots only"),
        }
    }

    /// The robot's dynamics model.
    pub fn model(&self) -> &DynamicsModel {
        &self.model
    }

    /// Retargets `joints` `[T, 22, 3]` at `fps` to `rate_hz` and balances the result: returns
    /// the kept trajectory (its `fk_error` measured against the unshifted targets) and the
    /// report.
    // Over 120 lines: the first retarget and check, then the passes, which share their state
    // (the shift and the feet's offsets so far, the measured ratio, the best pass) from one to
    // the next; each step of a pass is a call.
    pub fn retarget(
        &self,
        joints: ArrayView3<f32>,
        fps: f64,
        rate_hz: f64,
        params: &BalanceParams,
    ) -> Result<(Trajectory, BalanceReport)> {
        let targets = self.map().targets(joints, fps)?;
        let n_in = targets.positions.len();
        let times = resampled_times(n_in, fps, rate_hz)?;
        let mut shift_in = vec![[0.0f64; 2]; n_in];
        // The programme's variables are the shift at the IK's input frames, seen at the output
        // frames through the pipeline that realises it: a shift the interpolation and the
        // smoothing would remove is not asked for.
        let basis = shift_basis(n_in, fps, &times, rate_hz, params.smoothing_sigma_s);
        let mut tm = BalanceTiming::default();
        let (raw, mut warm) = timed(&mut tm.ik_s, || {
            self.target
                .retarget_from_targets(&targets, fps, rate_hz, None, true)
        })?;
        let before = timed(&mut tm.check_s, || {
            self.model.zmp_frames(&raw, &params.dynamics)
        })?;
        let before = BalanceSummary::of_zmp(&before, &raw);
        let traj = timed(&mut tm.output_s, || {
            self.executable(raw, &targets, fps, params, None)
        })?;
        let mut report = timed(&mut tm.check_s, || {
            self.model.zmp_frames(&traj, &params.dynamics)
        })?;
        let start = BalanceSummary::of_zmp(&report, &traj);
        // The flights made ballistic first, so that every pass's programme sees the vertical
        // accelerations the output will have (the lift changes the take-off and landing
        // frames' normal force, hence their ZMP); the same lift goes into every pass's output.
        // The human's targets at the output frames, what every pass's tracking is checked on.
        let at_output = resample_points(&targets.positions, fps, &times);
        let (mut traj, mut lift, mut max_flight_lift_m) = (traj, None, 0.0);
        if params.ballistic_flights && report.iter().any(|f| f.flight) {
            let (lifted, l) = timed(&mut tm.output_s, || {
                self.lifted_flights(&traj, &report, &targets, &at_output, fps, params)
            })?;
            let r = timed(&mut tm.check_s, || {
                self.model.zmp_frames(&lifted, &params.dynamics)
            })?;
            if BalanceSummary::of_zmp(&r, &lifted).flight_residual_mean < start.flight_residual_mean
            {
                max_flight_lift_m = l.iter().map(|v| v.abs()).fold(0.0, f64::max);
                (traj, report, lift) = (lifted, r, Some(l));
            }
        }
        let lifted = BalanceSummary::of_zmp(&report, &traj);
        // Which feet swing, from the smoothed retarget (before any shift): fixed over the
        // passes, so that each pass's ratio measures the same kind of step.
        let swing = swing_weights(&report, &times, fps, n_in);
        let shares = body_shares(self.map(), &swing, params);
        let stances = stance_phases(&report, &times, fps, n_in);
        let foot_shares = foot_offset_shares(self.map());
        let mut offsets = vec![[0.0f64; 2]; stances.iter().map(Vec::len).sum()];
        let fmax = vec![params.max_foot_offset_m; offsets.len()];
        let mut errors = self.map().body_errors_m(&warm, &targets.positions);
        if let Some(l) = &lift {
            // The lift moves every body vertically: what it takes of the tolerance is not the
            // shift's (the triangle inequality; at the output frames around each input frame).
            for (j, e) in errors.iter_mut().enumerate() {
                let t = j as f64 / fps;
                let near = times
                    .iter()
                    .zip(l)
                    .filter(|(tk, _)| (**tk - t).abs() <= 1.0 / fps)
                    .map(|(_, v)| v.abs())
                    .fold(0.0, f64::max);
                e.iter_mut().for_each(|e| *e += near);
            }
        }
        let max = tracking_budgets_m(&errors, &shares, fps, params);
        // What a pass may not do: take a body farther from its target than the tolerance, or
        // than the pass's start has it where that is farther (an arm the robot cannot reach
        // with is not the shift's doing), per output frame.
        let start_errors = self.map().body_errors_m(&traj, &at_output);
        let mut best = (lifted.zmp_balanced_fraction, 0usize, traj, report.clone());
        // The best pass's IK trajectory and targets: its output is made again with the planted
        // frames re-solved, which the passes skip.
        let mut kept_ik: Option<(Trajectory, Targets)> = None;
        let (mut best_shift, mut best_foot) = (0.0f64, 0.0f64);
        // CoM displacement per unit pelvis displacement; measured after the first pass.
        let mut ratio = 0.8f64;
        let mut prev_com: Option<Vec<[f64; 3]>> = None;
        let mut last_applied: Vec<[f64; 2]> = vec![];
        for pass in 1..=params.passes {
            if best.0 >= 1.0 {
                break; // every contact frame balanced: nothing left to move
            }
            let com: Vec<[f64; 3]> = report.iter().map(|f| f.com_m).collect();
            if let Some(prev) = &prev_com {
                ratio = measured_ratio(prev, &com, &last_applied).unwrap_or(ratio);
            }
            let ground_m = params.dynamics.ground_height_m;
            let frames: Vec<ShiftFrame> = report
                .iter()
                .zip(&times)
                .map(|(f, &t)| ShiftFrame {
                    stance: stance_of(f, t * fps, &stances),
                    ..ShiftFrame::of(f, ground_m, params.shift.max_shift_m * ratio)
                })
                .collect();
            let feet = FootOffsets {
                bounds_m: remaining_bounds(&offsets, &fmax, 1.0),
            };
            // The programme, with the pelvis's reach narrowed while the pass it makes leaves
            // the tracking tolerance (the budgets bound the shift, not the IK's realisation of
            // it): the planted feet's offsets then take more of the balance, as a one-legged
            // stance needs.
            let (offsets0, shift0) = (offsets.clone(), shift_in.clone());
            let mut reach_share = 1.0;
            let (applied, shifted, t, ik, r, s, within) = loop {
                let reach: Vec<f64> = max.iter().map(|m| m * reach_share).collect();
                // The pelvis shift so far, at the input frames: what the CoM may still move
                // (never bounds that exclude staying where it is).
                let bounds: Vec<[[f64; 2]; 2]> = remaining_bounds(&shift0, &reach, ratio)
                    .into_iter()
                    .map(|[lo, hi]| [lo.map(|v| v.min(0.0)), hi.map(|v| v.max(0.0))])
                    .collect();
                let sol = timed(&mut tm.qp_s, || {
                    com_shift_in(
                        &frames,
                        &basis,
                        &bounds,
                        &feet,
                        1.0 / rate_hz,
                        &params.shift,
                    )
                })?;
                offsets.clone_from(&offsets0);
                shift_in.clone_from(&shift0);
                add_clamped(&mut offsets, &sol.foot_offsets_m, 1.0, &fmax);
                // The pelvis shift that moves the CoM by delta, at the input frames.
                let applied = add_clamped(&mut shift_in, &sol.shift_m, 1.0 / ratio, &max);
                let feet_in = foot_displacements(&stances, &offsets, n_in);
                let shifted = shift_targets(&targets, &shift_in, &shares, &feet_in, &foot_shares);
                let (t, ik) = timed(&mut tm.ik_s, || {
                    self.target
                        .retarget_from_targets(&shifted, fps, rate_hz, Some(&warm), false)
                })?;
                let t = timed(&mut tm.output_s, || {
                    self.executable(t, &targets, fps, params, lift.as_deref())
                })?;
                let r = timed(&mut tm.check_s, || {
                    self.model.zmp_frames(&t, &params.dynamics)
                })?;
                let s = BalanceSummary::of_zmp(&r, &t);
                let within = self
                    .map()
                    .body_errors_m(&t, &at_output)
                    .iter()
                    .zip(&start_errors)
                    .all(|(e, e0)| {
                        e.iter()
                            .zip(e0)
                            .all(|(e, e0)| *e <= params.max_tracking_m.max(*e0))
                    });
                // Narrower only where the wide pass balances more (else there is nothing to
                // keep of it).
                if within || reach_share <= MIN_PASS_REACH || s.zmp_balanced_fraction <= best.0 {
                    break (applied, shifted, t, ik, r, s, within);
                }
                reach_share *= 0.5;
            };
            last_applied = apply_basis(&basis, &applied);
            prev_com = Some(com);
            warm = ik;
            if s.zmp_balanced_fraction > best.0 && within {
                (best_shift, best_foot) = (largest(&shift_in), largest(&offsets));
                best = (s.zmp_balanced_fraction, pass, t.clone(), r.clone());
                kept_ik = Some((warm.clone(), shifted));
            } else {
                // A pass that balances no more frames than the best: what is left is beyond
                // the shift's reach (its bounds); further passes repeat it. One that leaves
                // the tracking tolerance at its narrowest reach: further passes shift more.
                break;
            }
            report = r;
        }
        let (_, pass, mut traj, mut zmp) = best;
        if let Some((ik, shifted)) = kept_ik {
            traj = timed(&mut tm.output_s, || {
                let out = self
                    .target
                    .output_from_ik(ik, &shifted, fps, rate_hz, true)?;
                self.executable(out, &targets, fps, params, lift.as_deref())
            })?;
            zmp = timed(&mut tm.check_s, || {
                self.model.zmp_frames(&traj, &params.dynamics)
            })?;
        }
        let after = BalanceSummary::of_zmp(&zmp, &traj);
        // The full check (contact forces, torques) once, on the kept trajectory.
        let report = timed(&mut tm.check_s, || {
            self.model.check(&traj, &params.dynamics)
        })?;
        Ok((
            traj,
            BalanceReport {
                before,
                smoothed: start,
                after,
                pass,
                max_pelvis_shift_m: best_shift,
                max_foot_offset_m: best_foot,
                max_flight_lift_m,
                timing: tm,
                dynamics: Some(report),
            },
        ))
    }

    /// The output stage of every pass: smoothed ([`smooth::smooth`]), lifted where a foot went
    /// below the floor by a smooth envelope of the depth (a per-frame lift would be a step in
    /// the root's height, i.e. an acceleration spike), raised by `lift` (per output frame, the
    /// flights' [`Self::lifted_flights`]), measured against the human's `targets` (not the
    /// shifted ones), limits reported again.
    fn executable(
        &self,
        mut traj: Trajectory,
        targets: &Targets,
        fps: f64,
        params: &BalanceParams,
        lift: Option<&[f64]>,
    ) -> Result<Trajectory> {
        if params.smoothing_sigma_s > 0.0 {
            smooth(&mut traj, params.smoothing_sigma_s);
            let mut poses = vec![];
            let depth: Vec<f64> = traj
                .frames
                .iter()
                .map(|f| {
                    let low = self.map().lowest_foot_z(f, &mut poses);
                    (params.dynamics.ground_height_m - low).max(0.0)
                })
                .collect();
            let lift = smooth_envelope(&depth, traj.fps, params.smoothing_sigma_s);
            for (f, l) in traj.frames.iter_mut().zip(lift) {
                f.root.position[2] += l;
            }
        }
        for (f, l) in traj.frames.iter_mut().zip(lift.unwrap_or_default()) {
            f.root.position[2] += l;
        }
        self.target.measure_against(&mut traj, targets, fps)?;
        let held = traj.limits.as_ref().map_or(0, |l| l.velocity_limited);
        traj.limits = Some(limit_report(&self.map().robot, &traj, held));
        Ok(traj)
    }
}

impl BalanceFilter {
    /// `traj` with its flights lifted onto their ballistic parabolas ([`ballistic_lifts_m`],
    /// `zmp`: its check), each frame within the tracking tolerance its bodies leave (from
    /// `at_output`, the targets at its frames) and with its feet above the contact band;
    /// measured against `targets` again. Returns it and the lift per frame, metres.
    fn lifted_flights(
        &self,
        traj: &Trajectory,
        zmp: &[ZmpFrame],
        targets: &Targets,
        at_output: &[Vec<nalgebra::Vector3<f64>>],
        fps: f64,
        params: &BalanceParams,
    ) -> Result<(Trajectory, Vec<f64>)> {
        let map = self.map();
        let times: Vec<f64> = traj.frames.iter().map(|f| f.t_s).collect();
        let errors = map.body_errors_m(traj, at_output);
        let floor_m = params.dynamics.ground_height_m + params.dynamics.contact_tolerance_m;
        let mut poses = vec![];
        let bounds: Vec<LiftBounds> = traj
            .frames
            .iter()
            .zip(&errors)
            .map(|(f, e)| {
                // A vertical translation moves every body by its length: what the worst body
                // leaves of the tolerance.
                let left = (params.max_tracking_m - e.iter().copied().fold(0.0, f64::max)).max(0.0);
                let clearance = (map.lowest_foot_z(f, &mut poses) - floor_m).max(0.0);
                LiftBounds {
                    up_m: left,
                    down_m: left.min(clearance),
                }
            })
            .collect();
        let lift = ballistic_lifts_m(zmp, &times, &bounds);
        let mut out = traj.clone();
        for (f, l) in out.frames.iter_mut().zip(&lift) {
            f.root.position[2] += l;
        }
        self.target.measure_against(&mut out, targets, fps)?;
        Ok((out, lift))
    }
}

impl ShiftFrame {
    /// The programme's view of a checked frame: its ZMP (none in flight), support and centre of
    /// mass above `ground_m`, its shift within `±bound_m` per axis, no foot offset.
    fn of(f: &ZmpFrame, ground_m: f64, bound_m: f64) -> Self {
        let a = f.com_acceleration_mps2;
        ShiftFrame {
            zmp_m: if f.flight { None } else { f.zmp_m },
            support_m: f.support_polygon_m.clone(),
            com_height_m: f.com_m[2] - ground_m,
            com_accel_z_mps2: a[2],
            com_accel_xy_mps2: [a[0], a[1]],
            shift_bounds_m: [[-bound_m; 2], [bound_m; 2]],
            stance: None,
        }
    }
}

/// Per value, how far it may still move within its `±max` per axis (`[[x_min, y_min], [x_max,
/// y_max]]`), times `scale`.
fn remaining_bounds(acc: &[[f64; 2]], max: &[f64], scale: f64) -> Vec<[[f64; 2]; 2]> {
    acc.iter()
        .zip(max)
        .map(|(v, &max)| {
            [
                [0, 1].map(|a| (-max - v[a]) * scale),
                [0, 1].map(|a| (max - v[a]) * scale),
            ]
        })
        .collect()
}

/// Adds `scale` times `step` to `acc`, each axis held within its `±max`; returns what was
/// added.
fn add_clamped(acc: &mut [[f64; 2]], step: &[[f64; 2]], scale: f64, max: &[f64]) -> Vec<[f64; 2]> {
    acc.iter_mut()
        .zip(step)
        .zip(max)
        .map(|((v, d), &max)| {
            [0, 1].map(|a| {
                let old = v[a];
                v[a] = (old + scale * d[a]).clamp(-max, max);
                v[a] - old
            })
        })
        .collect()
}

/// Per input frame, the largest pelvis shift per axis ([`ShiftParams::max_shift_m`] at most)
/// that keeps every body it carries within [`BalanceParams::max_tracking_m`] of its target:
/// a body `e` from its target and moved at `share` of the shift has `(tolerance - e) / share`
/// left (`errors`: the plain retarget's, per input frame and body; `shares`: [`body_shares`]).
/// Each frame's budget is the least over the frames whose shift the interpolation and the
/// smoothing carry into it (two standard deviations and one input frame, at `fps`). A bound,
/// not the exact reach: the shift may also bring a body closer.
fn tracking_budgets_m(
    errors: &[Vec<f64>],
    shares: &[Vec<f64>],
    fps: f64,
    params: &BalanceParams,
) -> Vec<f64> {
    let own: Vec<f64> = errors
        .iter()
        .zip(shares)
        .map(|(e, sh)| {
            e.iter()
                .zip(sh)
                .filter(|(_, &w)| w > 0.0)
                .map(|(&e, &w)| (params.max_tracking_m - e).max(0.0) / w)
                .fold(params.shift.max_shift_m, f64::min)
        })
        .collect();
    let reach = (2.0 * params.smoothing_sigma_s * fps).ceil() as usize + 1;
    (0..own.len())
        .map(|i| {
            own[i.saturating_sub(reach)..(i + reach + 1).min(own.len())]
                .iter()
                .copied()
                .fold(f64::INFINITY, f64::min)
        })
        .collect()
}

/// The largest horizontal length among `values`.
fn largest(values: &[[f64; 2]]) -> f64 {
    values.iter().map(|v| v[0].hypot(v[1])).fold(0.0, f64::max)
}

/// The output frames (at `times`) within [`SWING_MARGIN_S`] of time `t_s`.
fn frames_near<'a>(
    report: &'a [ZmpFrame],
    times: &'a [f64],
    t_s: f64,
) -> impl Iterator<Item = &'a ZmpFrame> {
    times
        .iter()
        .zip(report)
        .filter(move |(tk, _)| (**tk - t_s).abs() <= SWING_MARGIN_S)
        .map(|(_, f)| f)
}

/// A foot's end of a leg: one of its joints (ankle, toe) or its knee, with its side (0 left,
/// 1 right).
#[derive(Debug, Clone, Copy, PartialEq)]
enum LegEnd {
    Foot(usize),
    Knee(usize),
}

/// Which [`LegEnd`] each mapped body is, if any.
fn leg_ends(map: &JointMap) -> Vec<Option<LegEnd>> {
    let sk = map.skeleton;
    let feet = [sk.left_foot, sk.right_foot];
    let knees = [sk.joint_index("left_knee"), sk.joint_index("right_knee")];
    map.bodies
        .iter()
        .map(|b| {
            let foot = (0..2)
                .find(|&f| feet[f].contains(&b.joint))
                .map(LegEnd::Foot);
            foot.or_else(|| {
                (0..2)
                    .find(|&f| knees[f] == Some(b.joint))
                    .map(LegEnd::Knee)
            })
        })
        .collect()
}

/// Per input frame (at `fps`) and foot (left, right), 1 where the foot swings: off the floor on
/// every output frame (at `times`) within [`SWING_MARGIN_S`], else 0, averaged with its two
/// neighbours (a swing's first and last input frames take half: they are a margin away from any
/// contact).
fn swing_weights(report: &[ZmpFrame], times: &[f64], fps: f64, n_in: usize) -> Vec<[f64; 2]> {
    let off: Vec<[f64; 2]> = (0..n_in)
        .map(|j| {
            let mut w = [1.0, 1.0];
            for f in frames_near(report, times, j as f64 / fps) {
                for (foot, wf) in w.iter_mut().enumerate() {
                    if f.feet_in_contact[foot] || f.flight {
                        *wf = 0.0;
                    }
                }
            }
            w
        })
        .collect();
    (0..n_in)
        .map(|j| {
            let at = |i: usize| off[i.min(n_in - 1)];
            let (a, b, c) = (at(j.saturating_sub(1)), at(j), at(j + 1));
            [0, 1].map(|f| 0.25 * a[f] + 0.5 * b[f] + 0.25 * c[f])
        })
        .collect()
}

/// Per input frame, the share of the pelvis shift each mapped body's target takes: the upper
/// body (every joint that is neither the root nor on a leg) [`BalanceParams::upper_body_share`],
/// the pelvis and hips 1, the knees [`KNEE_SHIFT_SHARE`], the feet
/// [`BalanceParams::swing_foot_share`] while they swing (`swing`, `swing_weights`) and 0 when
/// planted; a swinging foot's knee moves halfway between.
pub fn body_shares(map: &JointMap, swing: &[[f64; 2]], params: &BalanceParams) -> Vec<Vec<f64>> {
    let sk = map.skeleton;
    // The legs: from each ankle up to (not including) the root.
    let leg_of = |ankle: usize| -> Vec<usize> {
        let mut out = vec![];
        let mut j = Some(ankle);
        while let Some(k) = j {
            if sk.parents[k].is_none() {
                break;
            }
            out.push(k);
            j = sk.parents[k];
        }
        out
    };
    let legs = [leg_of(sk.left_foot[0]), leg_of(sk.right_foot[0])];
    let ends = leg_ends(map);
    swing
        .iter()
        .map(|sw| {
            map.bodies
                .iter()
                .zip(&ends)
                .map(|(b, end)| {
                    let foot_share = |f: usize| params.swing_foot_share * sw[f];
                    match end {
                        Some(LegEnd::Foot(f)) => foot_share(*f),
                        Some(LegEnd::Knee(f)) => {
                            KNEE_SHIFT_SHARE + (1.0 - KNEE_SHIFT_SHARE) * foot_share(*f)
                        }
                        None if legs.iter().any(|l| l.contains(&b.joint))
                            || sk.parents[b.joint].is_none() =>
                        {
                            1.0
                        }
                        None => params.upper_body_share,
                    }
                })
                .collect()
        })
        .collect()
}

/// The targets with every mapped body moved horizontally by its share (`shares`, per input frame
/// and body: [`body_shares`]) of `shift` (per input frame), and by its share (`foot_shares`, per
/// body: [`foot_offset_shares`]) of each foot's displacement (`feet`, per input frame:
/// [`foot_displacements`]), its planted feet's flat poses (`Targets::stance`) with them.
pub fn shift_targets(
    targets: &Targets,
    shift: &[[f64; 2]],
    shares: &[Vec<f64>],
    feet: &[[[f64; 2]; 2]],
    foot_shares: &[[f64; 2]],
) -> Targets {
    let mut out = targets.clone();
    for (((frame, s), share), f) in out.positions.iter_mut().zip(shift).zip(shares).zip(feet) {
        for ((p, w), fw) in frame.iter_mut().zip(share).zip(foot_shares) {
            p.x += w * s[0] + fw[0] * f[0][0] + fw[1] * f[1][0];
            p.y += w * s[1] + fw[0] * f[0][1] + fw[1] * f[1][1];
        }
    }
    // A planted foot's flat pose (the IK's stance task) moves with it.
    for (stance, f) in out.stance.iter_mut().zip(feet) {
        for (pose, d) in stance.iter_mut().zip(f) {
            if let Some(pose) = pose {
                pose.translation.vector.x += d[0];
                pose.translation.vector.y += d[1];
            }
        }
    }
    out
}

/// Per foot (left, right), its stance phases: maximal runs of input frames (at `fps`, inclusive
/// `(first, last)`) on which it touches the floor on every output frame (at `times`) within
/// [`SWING_MARGIN_S`]. Their offsets are numbered left's first, then right's.
pub fn stance_phases(
    report: &[ZmpFrame],
    times: &[f64],
    fps: f64,
    n_in: usize,
) -> [Vec<(usize, usize)>; 2] {
    [0, 1].map(|foot| {
        let planted =
            |j: usize| frames_near(report, times, j as f64 / fps).all(|f| f.feet_in_contact[foot]);
        let mut phases: Vec<(usize, usize)> = vec![];
        for j in (0..n_in).filter(|&j| planted(j)) {
            match phases.last_mut() {
                Some((_, last)) if *last + 1 == j => *last = j,
                _ => phases.push((j, j)),
            }
        }
        phases
    })
}

/// The offset (numbered as [`stance_phases`]) whose foot alone carries output frame `f`, at
/// input frame position `x` (fractional): `None` on two feet, in flight, or outside a phase.
fn stance_of(f: &ZmpFrame, x: f64, stances: &[Vec<(usize, usize)>; 2]) -> Option<usize> {
    let foot = match f.feet_in_contact {
        [true, false] => 0,
        [false, true] => 1,
        _ => return None,
    };
    let j = x.round().max(0.0) as usize;
    let i = stances[foot].iter().position(|&(a, b)| a <= j && j <= b)?;
    Some(if foot == 0 { i } else { stances[0].len() + i })
}

/// Per input frame, each foot's displacement `[x, y]`: its phase's offset while it stands, a
/// smooth blend (cubic smoothstep) from the last phase's offset to the next one's while it swings
/// (the first or last held where there is no other), 0 for a foot that never stands.
pub fn foot_displacements(
    stances: &[Vec<(usize, usize)>; 2],
    offsets: &[[f64; 2]],
    n_in: usize,
) -> Vec<[[f64; 2]; 2]> {
    let mut out = vec![[[0.0; 2]; 2]; n_in];
    let mut first = 0;
    for (foot, phases) in stances.iter().enumerate() {
        let off = &offsets[first..first + phases.len()];
        first += phases.len();
        for (j, o) in out.iter_mut().enumerate() {
            let before = phases.iter().rposition(|&(a, _)| a <= j);
            o[foot] = match before {
                Some(i) if j <= phases[i].1 => off[i],
                Some(i) if i + 1 < phases.len() => {
                    let (end, start) = (phases[i].1, phases[i + 1].0);
                    let u = (j - end) as f64 / (start - end) as f64;
                    let u = u * u * (3.0 - 2.0 * u);
                    [0, 1].map(|a| off[i][a] + u * (off[i + 1][a] - off[i][a]))
                }
                Some(i) => off[i],
                None if !phases.is_empty() => off[0],
                None => [0.0; 2],
            };
        }
    }
    out
}

/// Per mapped body, its share of the left and right foot's displacement: the foot's bodies all
/// of it, its knee [`KNEE_SHIFT_SHARE`].
pub fn foot_offset_shares(map: &JointMap) -> Vec<[f64; 2]> {
    leg_ends(map)
        .into_iter()
        .map(|end| {
            [0, 1].map(|side| match end {
                Some(LegEnd::Foot(f)) if f == side => 1.0,
                Some(LegEnd::Knee(f)) if f == side => KNEE_SHIFT_SHARE,
                _ => 0.0,
            })
        })
        .collect()
}

/// Least-squares ratio of the CoM's horizontal displacement to the pelvis step that caused it;
/// `None` when the step was too small to measure, clamped to a plausible range.
fn measured_ratio(before: &[[f64; 3]], after: &[[f64; 3]], step: &[[f64; 2]]) -> Option<f64> {
    let (mut num, mut den) = (0.0, 0.0);
    for ((b, a), s) in before.iter().zip(after).zip(step) {
        for k in 0..2 {
            num += (a[k] - b[k]) * s[k];
            den += s[k] * s[k];
        }
    }
    (den > 1e-8).then(|| (num / den).clamp(0.3, 2.0))
}

/// Linear interpolation of per-input-frame values (at `fps`) to the output `times`.
fn to_output_frames(values: &[[f64; 2]], fps: f64, times: &[f64]) -> Vec<[f64; 2]> {
    let n = values.len();
    times
        .iter()
        .map(|&t| {
            let x = (t * fps).max(0.0);
            let i = (x.floor() as usize).min(n.saturating_sub(2));
            if n < 2 {
                return values[0];
            }
            let u = (x - i as f64).clamp(0.0, 1.0);
            [
                values[i][0] + u * (values[i + 1][0] - values[i][0]),
                values[i][1] + u * (values[i + 1][1] - values[i][1]),
            ]
        })
        .collect()
}

/// How a shift of the pelvis at the `n_in` input frames (at `fps`) reaches the output frames at
/// `times` (`rate_hz`): linearly interpolated, as the root is (`to_output_frames`), then
/// smoothed with `sigma_s` ([`smooth_series`], as [`BalanceFilter`]'s output stage smooths the
/// root). Row `k` holds the weights of the input frames in output frame `k`.
pub fn shift_basis(n_in: usize, fps: f64, times: &[f64], rate_hz: f64, sigma_s: f64) -> ShiftBasis {
    let mut rows: Vec<Vec<(usize, f64)>> = vec![vec![]; times.len()];
    for j in 0..n_in {
        let mut unit = vec![[0.0; 2]; n_in];
        unit[j][0] = 1.0;
        let lin: Vec<f64> = to_output_frames(&unit, fps, times)
            .iter()
            .map(|v| v[0])
            .collect();
        for (k, w) in smooth_series(&lin, rate_hz, sigma_s)
            .into_iter()
            .enumerate()
        {
            // Weights below a micrometre per metre change nothing the IK can realise.
            if w.abs() > 1e-6 {
                rows[k].push((j, w));
            }
        }
    }
    ShiftBasis { rows, vars: n_in }
}

/// Per-variable values `[x, y]` seen at the basis's frames.
fn apply_basis(basis: &ShiftBasis, values: &[[f64; 2]]) -> Vec<[f64; 2]> {
    basis
        .rows
        .iter()
        .map(|row| {
            row.iter().fold([0.0; 2], |acc, &(j, w)| {
                [acc[0] + w * values[j][0], acc[1] + w * values[j][1]]
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A foot's displacement is its phase's offset on every frame it stands (no slide), moves
    /// between two phases' offsets only while it swings, monotonically, and a foot that never
    /// stands is not moved.
    #[test]
    fn a_planted_foot_holds_its_offset_and_moves_only_in_the_air() {
        let stances = [vec![(0, 9), (20, 29)], vec![]];
        let offsets = [[0.02, -0.01], [0.06, 0.03]];
        let d = foot_displacements(&stances, &offsets, 30);
        for (j, f) in d.iter().enumerate() {
            assert_eq!(f[1], [0.0; 2], "frame {j}");
            match j {
                0..=9 => assert_eq!(f[0], offsets[0], "frame {j}"),
                20..=29 => assert_eq!(f[0], offsets[1], "frame {j}"),
                _ => assert!(d[j - 1][0][0] < f[0][0] && f[0][0] < d[j + 1][0][0]),
            }
        }
    }
}
