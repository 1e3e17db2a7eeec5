//! Benchmarks of the robot side on one core (divan: each a median over samples, with its spread):
//! retargeting and the full ground-scene check (FK, collider placement, all queries) of a
//! 196-frame motion on the t2m humanoid; retargeting it to the Unitree G1 through urdf/g1.yaml;
//! the G1's ground-scene and dynamics checks (`robot::dynamics`) on 196 frames at 50 Hz; the
//! balance filter (`robot::balance`) on a 4 s motion at 1, 2, 3 and 6 passes. Before timing, it
//! prints one filter run per pass count stage by stage (IK, output, checks, QP) with its balance.
//! `cargo bench -p reindiffuse-core --bench robot_physics` (`make bench`); results in
//! docs/robot.md. Uses ../shared's MDM output when present, else the rest pose swaying.
mod common;

use divan::{black_box, Bencher};
use reindiffuse_core::physics::{GroundParams, GroundScene};
use reindiffuse_core::robot::balance::{BalanceFilter, BalanceParams};
use reindiffuse_core::robot::dynamics::{DynamicsModel, DynamicsParams};
use reindiffuse_core::robot::{retarget, Humanoid, Target, Trajectory};
use std::sync::LazyLock;

static MOTION: LazyLock<ndarray::Array3<f32>> = LazyLock::new(common::motion);
static FOUR_S: LazyLock<ndarray::Array3<f32>> = LazyLock::new(common::four_s);
static G1: LazyLock<Target> = LazyLock::new(common::g1);
static HUMANOID: LazyLock<Humanoid> = LazyLock::new(Humanoid::t2m);

/// The G1's 50 Hz retarget of the motion, its first 196 frames (a 4 s goal).
static TRAJ50: LazyLock<Trajectory> = LazyLock::new(|| {
    let mut t = G1.retarget(MOTION.view(), 20.0, Some(50.0)).unwrap();
    t.frames.truncate(196);
    t
});

fn g1_model() -> DynamicsModel {
    let Target::Mapped(map) = &*G1 else {
        unreachable!("urdf/g1.yaml is a joint map")
    };
    DynamicsModel::from_map(map).unwrap()
}

fn main() {
    stage_report();
    divan::main();
}

/// One filter run per pass count, stage by stage (`BalanceReport.timing`), with the share of
/// contact frames whose ZMP is within 2 cm of the support before and after.
fn stage_report() {
    let filter = BalanceFilter::new(G1.clone()).unwrap();
    for passes in [1, 2, 3, 6] {
        let bp = BalanceParams {
            passes,
            ..BalanceParams::default()
        };
        let (_, r) = filter.retarget(FOUR_S.view(), 20.0, 50.0, &bp).unwrap();
        println!(
            "balance filter, {passes} passes: IK {:.1} ms, output {:.1} ms, checks {:.1} ms, QP \
             {:.1} ms; ZMP within 2 cm {:.1} % -> {:.1} %",
            r.timing.ik_s * 1e3,
            r.timing.output_s * 1e3,
            r.timing.check_s * 1e3,
            r.timing.qp_s * 1e3,
            100.0 * r.before.zmp_balanced_fraction,
            100.0 * r.after.zmp_balanced_fraction,
        );
    }
}

/// The t2m humanoid's analytic retarget (IK + FK check), 196 frames.
#[divan::bench(sample_count = 100)]
fn humanoid_retarget() -> Trajectory {
    retarget(&HUMANOID, MOTION.view(), 20.0).unwrap()
}

/// Its ground-scene check: FK, collider placement, every parry query.
#[divan::bench(sample_count = 100)]
fn humanoid_check(b: Bencher) {
    let traj = retarget(&HUMANOID, MOTION.view(), 20.0).unwrap();
    let mut scene = GroundScene::new(GroundParams::default());
    b.bench_local(|| black_box(scene.check(&HUMANOID, &traj).unwrap()));
}

/// Of which FK alone.
#[divan::bench(sample_count = 100)]
fn humanoid_fk(b: Bencher) {
    let traj = retarget(&HUMANOID, MOTION.view(), 20.0).unwrap();
    let mut poses = Vec::new();
    b.bench_local(|| {
        for f in &traj.frames {
            HUMANOID.forward_kinematics(&f.root.isometry(), &f.positions, &mut poses);
            black_box(&poses);
        }
    });
}

/// Retarget + check in one call (`GroundScene::check_joints`).
#[divan::bench(sample_count = 100)]
fn humanoid_check_joints(b: Bencher) {
    let mut scene = GroundScene::new(GroundParams::default());
    b.bench_local(|| black_box(scene.check_joints(&HUMANOID, MOTION.view(), 20.0).unwrap()));
}

/// Loading urdf/g1.yaml: the URDF and its 51 STL hulls.
#[divan::bench(sample_count = 10)]
fn g1_load() -> Target {
    common::g1()
}

/// The G1 at 50 Hz: IK at 20 fps, resampled, velocity limits.
#[divan::bench(sample_count = 30)]
fn g1_retarget() -> Trajectory {
    G1.retarget(MOTION.view(), 20.0, Some(50.0)).unwrap()
}

/// The G1's dynamics check, 196 frames at 50 Hz.
#[divan::bench(sample_count = 30)]
fn g1_dynamics_check(b: Bencher) {
    let (model, params) = (g1_model(), DynamicsParams::default());
    b.bench(|| model.check(&TRAJ50, &params).unwrap());
}

/// The G1's ground-scene check plus its dynamics check, 196 frames at 50 Hz (what the node's
/// check stage runs on a G1 goal).
#[divan::bench(sample_count = 30)]
fn g1_ground_and_dynamics_check(b: Bencher) {
    let Target::Mapped(map) = &*G1 else {
        unreachable!("urdf/g1.yaml is a joint map")
    };
    let (model, params) = (g1_model(), DynamicsParams::default());
    let mut scene = GroundScene::new(GroundParams::default());
    b.bench_local(|| {
        black_box(scene.check_mapped(map, &TRAJ50).unwrap());
        black_box(model.check(&TRAJ50, &params).unwrap())
    });
}

/// The G1's retarget + balance filter + full check of a 4 s goal, by pass count.
#[divan::bench(args = [1, 2, 3, 6], sample_count = 10)]
fn g1_balance_filter(b: Bencher, passes: usize) {
    let filter = BalanceFilter::new(G1.clone()).unwrap();
    let bp = BalanceParams {
        passes,
        ..BalanceParams::default()
    };
    b.bench(|| filter.retarget(FOUR_S.view(), 20.0, 50.0, &bp).unwrap());
}
