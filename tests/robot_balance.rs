//! The balance filter (`robot::balance`) on the Unitree G1 at 50 Hz: after it, the ZMP of the real
//! HumanML3D 012314 and of the shipped model's walk, wave and kick stays within 2 cm of the
//! support polygon on at least 95 % of the contact frames (the bound), the mapped bodies
//! stay within reach of their
//! (unshifted) targets, the
//! filter never makes the balance worse than the plain kinematic retarget, and what it reports
//! is what the dynamics check finds on the trajectory it returns. The numbers are printed for
//! docs/robot.md (`cargo test --release --test robot_balance -- --nocapture --test-threads 1`).
mod common;
use rand::SeedableRng;
use reindiffuse::robot::balance::{BalanceFilter, BalanceParams, BalanceReport};
use reindiffuse::robot::{Target, Trajectory};
use reindiffuse::synth::{families::Family, generate_family};
use std::path::Path;

const RATE_HZ: f64 = 50.0;
/// Share of contact frames with the ZMP within 2 cm of the support that the filter reaches on
/// the real motion, the walk, the wave and the kick (the bound; measured 97-100 % with
/// the default 3 passes, the kick's one-legged stance with its foot moved 3.3 cm).
const MIN_BALANCED_FRACTION: f64 = 0.95;
/// The body-tracking tolerance: after the filter no mapped body is farther than this from its
/// target, metres (the bound; the filter's own `balance::MAX_TRACKING_M` is the same
/// number, kept apart so that a change there cannot loosen the test).
const MAX_TRACKING_M: f64 = 0.10;

/// Largest share of the kinematic retarget's mean flight residual that is left after the filter
/// (measured 0.20-0.23 on the corpus's jumps and the model's: the lift is bounded by the
/// tracking tolerance the bodies leave).
const MAX_FLIGHT_RESIDUAL_SHARE: f64 = 0.5;

fn g1() -> Target {
    let map = Path::new(env!("CARGO_MANIFEST_DIR")).join("urdf/g1.yaml");
    Target::load(None, Some(&map)).unwrap()
}

fn real_or_synthetic() -> ndarray::Array3<f32> {
    common::real_or_synthetic().0
}

fn balance(
    target: &Target,
    joints: &ndarray::Array3<f32>,
    what: &str,
) -> (Trajectory, BalanceReport) {
    let filter = BalanceFilter::new(target.clone()).unwrap();
    let t0 = std::time::Instant::now();
    let (traj, r) = filter
        .retarget(joints.view(), 20.0, RATE_HZ, &BalanceParams::default())
        .unwrap();
    eprintln!(
        "{what}: retarget + filter + check {:.0} ms (IK {:.0}, output {:.0}, checks {:.0}, QP \
         {:.0} ms)",
        t0.elapsed().as_secs_f64() * 1e3,
        r.timing.ik_s * 1e3,
        r.timing.output_s * 1e3,
        r.timing.check_s * 1e3,
        r.timing.qp_s * 1e3,
    );
    let (b, a) = (&r.before, &r.after);
    eprintln!(
        "{what}: contact frames {} | ZMP within 2 cm {:.1} % -> smoothed {:.1} % -> {:.1} % | \
         outside p95 {:.3} -> {:.3} m, max {:.3} -> {:.3} m | tracking max {:.3} -> {:.3} m, \
         mean {:.3} -> {:.3} m | pass {}, pelvis shift max {:.3} m, foot offset max {:.3} m | flight \
         frames {}, residual \
         {:.2} -> {:.2} m g",
        a.contact_frames,
        100.0 * b.zmp_balanced_fraction,
        100.0 * r.smoothed.zmp_balanced_fraction,
        100.0 * a.zmp_balanced_fraction,
        b.zmp_outside_p95_m,
        a.zmp_outside_p95_m,
        b.zmp_outside_max_m,
        a.zmp_outside_max_m,
        b.tracking_max_m,
        a.tracking_max_m,
        b.tracking_mean_m,
        a.tracking_mean_m,
        r.pass,
        r.max_pelvis_shift_m,
        r.max_foot_offset_m,
        a.flight_frames,
        b.flight_residual_mean,
        a.flight_residual_mean,
    );
    assert!(
        a.zmp_balanced_fraction >= b.zmp_balanced_fraction,
        "{what}: {b:?} -> {a:?}"
    );
    (traj, r)
}

fn assert_balanced(r: &BalanceReport, what: &str, min_fraction: f64) {
    assert!(
        r.after.zmp_balanced_fraction >= min_fraction,
        "{what}: ZMP within 2 cm on {:.1} % of contact frames",
        100.0 * r.after.zmp_balanced_fraction
    );
    assert!(
        r.after.tracking_max_m <= MAX_TRACKING_M,
        "{what}: a body {:.3} m from its target (before the filter {:.3} m)",
        r.after.tracking_max_m,
        r.before.tracking_max_m
    );
}

#[test]
fn the_real_motion_is_balanced_on_the_g1() {
    let g1 = g1();
    let (traj, r) = balance(&g1, &real_or_synthetic(), "012314 -> G1");
    assert_balanced(&r, "012314", MIN_BALANCED_FRACTION);
    // Still a valid trajectory: inside every position limit, no velocity above its limit.
    let limits = traj.limits.as_ref().unwrap();
    assert_eq!(limits.position_violations, 0);
    assert!(limits.max_velocity_ratio <= 1.0 + 1e-9, "{limits:?}");
}

#[test]
fn the_shipped_models_motions_are_balanced_on_the_g1() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/default");
    tch::set_num_threads(1);
    let ck = reindiffuse::model::Checkpoint::load(&dir, tch::Device::Cpu).unwrap();
    let texts = [
        "a person walks forward",
        "a person waves with the right hand",
        "a man kicks with his left leg",
    ];
    let frames = 4 * ck.skeleton.fps as usize;
    let motions = ck
        .sample_joints(&texts, &[frames; 3], 11, 50, ck.guidance(None))
        .unwrap();
    let g1 = g1();
    for (p, m) in texts.iter().zip(&motions) {
        let (_, r) = balance(&g1, m, &format!("`{p}` -> G1"));
        assert_balanced(&r, p, MIN_BALANCED_FRACTION);
    }
}

/// Flights are made ballistic vertically: on the corpus's jumps and the shipped model's jump the
/// mean flight residual (the force no contact can supply, over m g; ~1-2 on the kinematic
/// retarget) falls to [`MAX_FLIGHT_RESIDUAL_SHARE`] of the kinematic retarget's or less, the
/// bodies within the tolerance, the balance no worse than the retarget's (`balance`).
#[test]
fn flights_are_ballistic_on_the_g1() {
    let g1 = g1();
    let mut rng = rand::rngs::StdRng::seed_from_u64(3);
    let mut jumps = vec![
        (
            "corpus jump_in_place",
            generate_family(Family::JumpInPlace, &mut rng).joints,
        ),
        (
            "corpus jump_forward",
            generate_family(Family::JumpForward, &mut rng).joints,
        ),
    ];
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/default");
    tch::set_num_threads(1);
    let ck = reindiffuse::model::Checkpoint::load(&dir, tch::Device::Cpu).unwrap();
    let frames = 4 * ck.skeleton.fps as usize;
    let m = ck
        .sample_joints(
            &["someone jumps in place"],
            &[frames],
            11,
            50,
            ck.guidance(None),
        )
        .unwrap();
    jumps.push(("model `someone jumps in place`", m[0].clone()));
    for (what, joints) in &jumps {
        let (_, r) = balance(&g1, joints, &format!("{what} -> G1"));
        eprintln!("{what}: flight lift max {:.3} m", r.max_flight_lift_m);
        assert!(r.after.flight_frames > 0, "{what}: no flight");
        assert!(
            r.after.flight_residual_mean
                <= MAX_FLIGHT_RESIDUAL_SHARE * r.before.flight_residual_mean,
            "{what}: flight residual {:.2} -> {:.2} m g",
            r.before.flight_residual_mean,
            r.after.flight_residual_mean
        );
        assert!(r.max_flight_lift_m > 0.0, "{what}: no lift");
        assert!(r.after.tracking_max_m <= MAX_TRACKING_M.max(r.before.tracking_max_m));
    }
}

/// The report is the truth about the returned trajectory: checking it again gives the same
/// balance, and it is a valid trajectory (inside every position limit, no velocity above its
/// limit); with no passes, no smoothing and no flight lift the filter returns the plain
/// retarget.
#[test]
fn the_report_is_what_the_returned_trajectory_does() {
    use reindiffuse::robot::balance::BalanceSummary;
    let g1 = g1();
    let filter = BalanceFilter::new(g1.clone()).unwrap();
    let mut rng = rand::rngs::StdRng::seed_from_u64(5);
    let walk = generate_family(Family::Walk, &mut rng).joints;
    let (traj, r) = filter
        .retarget(walk.view(), 20.0, RATE_HZ, &BalanceParams::default())
        .unwrap();
    let again = filter
        .model()
        .check(&traj, &BalanceParams::default().dynamics)
        .unwrap();
    assert_eq!(BalanceSummary::of(&again, &traj), r.after);
    let limits = traj.limits.as_ref().unwrap();
    assert_eq!(limits.position_violations, 0);
    assert!(limits.max_velocity_ratio <= 1.0 + 1e-9, "{limits:?}");
    let off = BalanceParams {
        passes: 0,
        smoothing_sigma_s: 0.0,
        ballistic_flights: false,
        ..BalanceParams::default()
    };
    let (plain, r0) = filter.retarget(walk.view(), 20.0, RATE_HZ, &off).unwrap();
    let direct = g1.retarget(walk.view(), 20.0, Some(RATE_HZ)).unwrap();
    assert_eq!(r0.pass, 0);
    for (a, b) in plain.frames.iter().zip(&direct.frames) {
        assert_eq!(a.positions, b.positions);
        assert_eq!(a.root, b.root);
    }
}

/// `reindiffuse retarget --robot MAP --balance` writes the filtered trajectory and says what the
/// filter did; without `--robot` it is refused.
#[test]
fn the_cli_writes_the_balanced_trajectory() {
    let dir = tempfile::tempdir().unwrap();
    let mut rng = rand::rngs::StdRng::seed_from_u64(5);
    let walk = generate_family(Family::Walk, &mut rng).joints;
    let npy = dir.path().join("walk.npy");
    reindiffuse::motion::io::write_npy(&npy, &walk.into_dyn()).unwrap();
    let map = Path::new(env!("CARGO_MANIFEST_DIR")).join("urdf/g1.yaml");
    let run = |balance: bool, out: &str| {
        let mut c = common::reindiffuse();
        c.args([
            "retarget",
            npy.to_str().unwrap(),
            "--robot",
            map.to_str().unwrap(),
        ]);
        c.args(["--rate", "50", "-o", dir.path().join(out).to_str().unwrap()]);
        if balance {
            c.arg("--balance");
        }
        let o = c.output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8(o.stdout).unwrap()
    };
    let text = run(true, "balanced.json");
    for line in [
        "balance before:",
        "balance smoothed:",
        "balance after:",
        "kept pass",
    ] {
        assert!(text.contains(line), "{line}: {text}");
    }
    run(false, "plain.json");
    let read = |f: &str| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(dir.path().join(f)).unwrap()).unwrap()
    };
    let (b, p) = (read("balanced.json"), read("plain.json"));
    assert_eq!(
        b["frames"].as_array().unwrap().len(),
        p["frames"].as_array().unwrap().len()
    );
    assert_ne!(b["frames"][50]["root"], p["frames"][50]["root"]);
    let o = common::reindiffuse()
        .args([
            "retarget",
            npy.to_str().unwrap(),
            "--balance",
            "-o",
            "/dev/null",
        ])
        .output()
        .unwrap();
    assert!(!o.status.success());
}

/// The full dynamics check on the filtered trajectory (`BalanceReport::dynamics`) of real 012314
/// and of every corpus family, the 13 added ones included (the seeds of
/// `tests/robot_dynamics.rs`), against the same check on the plain retarget: more motions are
/// feasible after the filter, and the motions that stand in place (`IN_PLACE`: no step, no
/// flight) all are. The table is printed for docs/robot.md.
#[test]
fn the_check_passes_the_filtered_motions() {
    let g1 = g1();
    let filter = BalanceFilter::new(g1.clone()).unwrap();
    let params = BalanceParams::default();
    let mut motions = vec![("HumanML3D 012314".to_string(), None, real_or_synthetic())];
    for (i, fam) in Family::EXTENDED.into_iter().enumerate() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(100 + i as u64);
        let name = format!("corpus {}", fam.name());
        motions.push((name, Some(fam), generate_family(fam, &mut rng).joints));
    }
    eprintln!(
        "| motion | frames | flight | ZMP > 2 cm | residual over | effort max (joint) | frames \
         over effort | feasible |"
    );
    let mut infeasible_in_place = vec![];
    let mut feasible = [0usize; 2];
    for (what, fam, j) in &motions {
        let plain = g1.retarget(j.view(), 20.0, Some(RATE_HZ)).unwrap();
        let before = filter
            .model()
            .check(&plain, &params.dynamics)
            .unwrap()
            .summary;
        let (_, r) = filter.retarget(j.view(), 20.0, RATE_HZ, &params).unwrap();
        let s = &r.dynamics.as_ref().unwrap().summary;
        let pct = |b: f64, a: f64| format!("{:.0} -> {:.0} %", 100.0 * b, 100.0 * a);
        eprintln!(
            "| {what} | {} | {} | {} | {} | {:.2} -> {:.2} ({}) | {} | {} -> {} |",
            s.frames,
            s.flight_frames,
            pct(before.zmp_outside_fraction, s.zmp_outside_fraction),
            pct(before.residual_over_fraction, s.residual_over_fraction),
            before.max_effort_ratio,
            s.max_effort_ratio,
            s.max_effort_joint.trim_end_matches("_joint"),
            pct(before.effort_over_fraction, s.effort_over_fraction),
            if before.feasible { "yes" } else { "no" },
            if s.feasible { "yes" } else { "no" }
        );
        feasible[0] += before.feasible as usize;
        feasible[1] += s.feasible as usize;
        if fam.is_some_and(|f| IN_PLACE.contains(&f)) && !s.feasible {
            infeasible_in_place.push(what.clone());
        }
    }
    eprintln!(
        "feasible: {} of {} motions on the plain retarget, {} after the filter",
        feasible[0],
        motions.len(),
        feasible[1]
    );
    assert!(feasible[1] > feasible[0], "{feasible:?}");
    assert!(
        infeasible_in_place.is_empty(),
        "in place, judged infeasible after the filter: {infeasible_in_place:?}"
    );
}

/// The corpus's families that stand in place, on both feet or on one: no walk, no flight
/// (sit_stand is not one: it sits on a chair the scene does not have; a lunge steps forward).
const IN_PLACE: [Family; 17] = [
    Family::Idle,
    Family::Wave,
    Family::Punch,
    Family::PickUp,
    Family::Squat,
    Family::TurnInPlace,
    Family::Kick,
    Family::Bow,
    Family::Clap,
    Family::Salute,
    Family::Point,
    Family::RaiseArms,
    Family::HandsOnHips,
    Family::ShakeHands,
    Family::Stretch,
    Family::MarchInPlace,
    Family::StandOnOneLeg,
];
