//! The balance filter (`robot::balance`) on the Unitree G1 at 50 Hz: after it, the ZMP of the real
//! HumanML3D 012314 and of the shipped model's walk, wave and kick stays within 2 cm of the
//! support polygon on at least 95 % of the contact frames, the mapped bodies stay within 10 cm
//! of their (unshifted) targets, and the filter never makes the balance worse than the plain
//! kinematic retarget. The numbers are printed for docs/robot.md
//! (`cargo test --release --test robot_balance -- --nocapture`).
mod common;
use rand::SeedableRng;
use reindiffuse::robot::balance::{BalanceFilter, BalanceParams, BalanceReport};
use reindiffuse::robot::{Target, Trajectory};
use reindiffuse::synth::{families::Family, generate_family};
use std::path::Path;

const RATE_HZ: f64 = 50.0;
/// The acceptance bounds: share of contact frames with the ZMP within 2 cm of the support, and
/// the largest distance of a mapped body from its target.
const MIN_BALANCED_FRACTION: f64 = 0.95;
const MAX_TRACKING_M: f64 = 0.10;

fn g1() -> Target {
    let map = Path::new(env!("CARGO_MANIFEST_DIR")).join("urdf/g1.yaml");
    Target::load(None, Some(&map)).unwrap()
}

fn real_or_synthetic() -> ndarray::Array3<f32> {
    match common::shared("reference/humanml3d/new_joints/012314.npy") {
        Some(p) => reindiffuse::motion::io::read_npy(&p)
            .unwrap()
            .into_dimensionality()
            .unwrap(),
        None => {
            eprintln!("../shared absent: a synthetic walk instead of 012314");
            let mut rng = rand::rngs::StdRng::seed_from_u64(3);
            generate_family(Family::Walk, &mut rng).joints
        }
    }
}

fn balance(target: &Target, joints: &ndarray::Array3<f32>, what: &str) -> (Trajectory, BalanceReport) {
    let filter = BalanceFilter::new(target.clone()).unwrap();
    let t0 = std::time::Instant::now();
    let (traj, r) = filter
        .retarget(joints.view(), 20.0, RATE_HZ, &BalanceParams::default())
        .unwrap();
    eprintln!("{what}: retarget + filter + check {:.0} ms", t0.elapsed().as_secs_f64() * 1e3);
    let (b, a) = (&r.before, &r.after);
    eprintln!(
        "{what}: contact frames {} | ZMP within 2 cm {:.1} % -> smoothed {:.1} % -> {:.1} % | \
         outside p95 {:.3} -> {:.3} m, max {:.3} -> {:.3} m | tracking max {:.3} -> {:.3} m, \
         mean {:.3} -> {:.3} m | pass {}, pelvis shift max {:.3} m | flight frames {}, residual \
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

fn assert_balanced(r: &BalanceReport, what: &str) {
    assert!(
        r.after.zmp_balanced_fraction >= MIN_BALANCED_FRACTION,
        "{what}: ZMP within 2 cm on {:.1} % of contact frames",
        100.0 * r.after.zmp_balanced_fraction
    );
    assert!(
        r.after.tracking_max_m <= MAX_TRACKING_M,
        "{what}: a body {:.3} m from its target",
        r.after.tracking_max_m
    );
}

#[test]
fn the_real_motion_is_balanced_on_the_g1() {
    let g1 = g1();
    let (traj, r) = balance(&g1, &real_or_synthetic(), "012314 -> G1");
    assert_balanced(&r, "012314");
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
    let prompts = [
        "a person walks forward",
        "a person waves with the right hand",
        "a man kicks with his left leg",
    ];
    let frames = 4 * ck.skeleton.fps as usize;
    let motions = ck
        .sample_joints(&prompts, &[frames; 3], 11, 50, ck.guidance(None))
        .unwrap();
    let g1 = g1();
    for (p, m) in prompts.iter().zip(&motions) {
        let (_, r) = balance(&g1, m, &format!("`{p}` -> G1"));
        assert_balanced(&r, p);
    }
}

/// A planted fault the filter cannot hide: standing still with everything above the ankles
/// 25 cm ahead of the feet (the centre of mass far beyond the toes) asks for more than the
/// tracking tolerance lets it move, and the ZMP stays outside the support.
#[test]
fn a_lean_beyond_the_tolerance_stays_reported() {
    let real = real_or_synthetic();
    let mut j = ndarray::Array3::<f32>::zeros((60, 22, 3));
    for t in 0..60 {
        j.slice_mut(ndarray::s![t, .., ..]).assign(&real.slice(ndarray::s![0, .., ..]));
        for k in 0..22 {
            // HumanML3D: z is forward; the ankles (7, 8) and toes (10, 11) stay.
            if ![7, 8, 10, 11].contains(&k) {
                j[[t, k, 2]] += 0.25;
            }
        }
    }
    let (_, r) = balance(&g1(), &j, "standing, leaning 25 cm -> G1");
    assert!(r.before.zmp_balanced_fraction < 0.1, "{:?}", r.before);
    assert!(r.after.zmp_balanced_fraction < 0.2, "{:?}", r.after);
}
