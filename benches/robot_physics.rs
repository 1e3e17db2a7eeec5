//! Benchmark: retargeting and the full ground-scene check (FK, collider placement, all queries)
//! of a 196-frame motion on one core, retargeting it to the Unitree G1 through urdf/g1.yaml, and
//! the G1's ground-scene check plus dynamics check (`robot::dynamics`) on 196 frames at 50 Hz,
//! and the balance filter (`robot::balance`) on a 4 s motion, stage by stage.
//! `cargo bench --bench robot_physics`; results in docs/robot.md. Uses ../shared's MDM output
//! when present, else a synthetic walk.
use reindiffuse::physics::{GroundParams, GroundScene};
use reindiffuse::robot::balance::{BalanceFilter, BalanceParams};
use reindiffuse::robot::dynamics::{DynamicsModel, DynamicsParams};
use reindiffuse::robot::{retarget, Humanoid, JointMap, Target};
use std::time::Instant;

fn motion() -> ndarray::Array3<f32> {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/reference/mdm_outputs/running_in_circle_0.npy");
    if let Ok(a) = ndarray_npy::read_npy::<_, ndarray::Array3<f32>>(&p) {
        return a;
    }
    eprintln!("(../shared absent: using the rest pose swaying, 196 frames)");
    let sk = &reindiffuse::motion::skeleton::T2M;
    let off = sk.offsets_m();
    let mut a = ndarray::Array3::<f32>::zeros((196, 22, 3));
    for t in 0..196 {
        for c in 0..22 {
            let base = match sk.parents[c] {
                Some(p) => [a[[t, p, 0]], a[[t, p, 1]], a[[t, p, 2]]],
                None => [0.0, 0.92, 0.02 * t as f32],
            };
            let s = (t as f32 * 0.3).sin() * 0.05;
            for k in 0..3 {
                a[[t, c, k]] = base[k]
                    + off[c][k]
                    + if k == 2 && c > 0 {
                        s * off[c][1].abs()
                    } else {
                        0.0
                    };
            }
        }
    }
    a
}

/// Times `reps` runs; prints the minimum (least disturbed by other load on a shared machine)
/// and the median.
fn time<F: FnMut()>(name: &str, reps: usize, mut f: F) {
    f();
    let mut t: Vec<f64> = (0..reps)
        .map(|_| {
            let t0 = Instant::now();
            f();
            t0.elapsed().as_secs_f64()
        })
        .collect();
    t.sort_by(f64::total_cmp);
    println!(
        "{name}: min {:.3} ms, median {:.3} ms per 196-frame motion ({reps} reps)",
        t[0] * 1e3,
        t[reps / 2] * 1e3
    );
}

/// The node's retarget + check stage on one G1 goal (`TargetRetargeter` with the balance filter,
/// `RapierChecker` with the dynamics check): the filter's dynamics check reused by the checker,
/// and, as before it travelled with the motion, run again by the checker.
fn node_stage(g1: &Target, model: &DynamicsModel, four_s: &ndarray::Array3<f32>) {
    use reindiffuse::ros::source::{
        Candidate, MotionChecker, RapierChecker, Retargeter, TargetRetargeter,
    };
    let c = Candidate {
        joints_m: four_s.clone(),
        skeleton: &reindiffuse::motion::skeleton::T2M,
        fps: 20.0,
    };
    let rt = TargetRetargeter::with_balance(
        g1.clone(),
        Some(50.0),
        "g1",
        Some(BalanceParams::default()),
    )
    .unwrap();
    let mut ck = RapierChecker::new(std::sync::Arc::new(Humanoid::t2m())).with_dynamics(
        model.clone(),
        DynamicsParams::default(),
        true,
    );
    time(
        "node retarget + check stage, G1 goal of 4 s (the filter's dynamics check reused)",
        10,
        || {
            let m = rt.retarget(&c).unwrap();
            std::hint::black_box(ck.check(&c, &m).unwrap());
        },
    );
    time(
        "node retarget + check stage, G1 goal of 4 s (dynamics checked again, as before)",
        10,
        || {
            let mut m = rt.retarget(&c).unwrap();
            m.dynamics = None;
            std::hint::black_box(ck.check(&c, &m).unwrap());
        },
    );
}

fn main() {
    let j = motion();
    assert_eq!(j.shape()[0], 196);
    let h = Humanoid::t2m();
    let traj = retarget(&h, j.view(), 20.0).unwrap();
    let mut scene = GroundScene::new(GroundParams::default());
    time("retarget (analytic IK + FK check)", 200, || {
        std::hint::black_box(retarget(&h, j.view(), 20.0).unwrap());
    });
    time(
        "check (FK + collider placement + all parry queries)",
        200,
        || {
            std::hint::black_box(scene.check(&h, &traj).unwrap());
        },
    );
    time("  of which FK alone", 200, || fk_only(&h, &traj));
    time("check_joints (retarget + check)", 200, || {
        std::hint::black_box(scene.check_joints(&h, j.view(), 20.0).unwrap());
    });
    // A real robot through its joint map (IK at 20 fps, resampled to 50 Hz, velocity limits).
    let map = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("urdf/g1.yaml");
    let t0 = Instant::now();
    let g1 = Target::Mapped(Box::new(JointMap::load(&map).unwrap()));
    println!(
        "load urdf/g1.yaml (URDF + 51 STL hulls): {:.1} ms",
        t0.elapsed().as_secs_f64() * 1e3
    );
    time(
        "retarget to the G1 at 50 Hz (IK + resample + limits)",
        50,
        || {
            std::hint::black_box(g1.retarget(j.view(), 20.0, Some(50.0)).unwrap());
        },
    );
    // The dynamics check on 196 frames at 50 Hz (the first 196 of the 50 Hz retarget).
    let Target::Mapped(map) = &g1 else {
        unreachable!()
    };
    let mut traj50 = g1.retarget(j.view(), 20.0, Some(50.0)).unwrap();
    traj50.frames.truncate(196);
    let model = DynamicsModel::from_map(map).unwrap();
    let params = DynamicsParams::default();
    let mut g1_scene = GroundScene::new(GroundParams::default());
    time("G1 dynamics check, 196 frames at 50 Hz", 50, || {
        std::hint::black_box(model.check(&traj50, &params).unwrap());
    });
    time(
        "G1 ground-scene check + dynamics check, 196 frames at 50 Hz",
        50,
        || {
            std::hint::black_box(g1_scene.check_mapped(map, &traj50).unwrap());
            std::hint::black_box(model.check(&traj50, &params).unwrap());
        },
    );
    // The balance filter on the motion's first 4 s (80 frames at 20 fps: 196 frames at 50 Hz,
    // a goal's length), with the time of each stage summed over its passes.
    let four_s = j.slice(ndarray::s![..80, .., ..]).to_owned();
    let filter = BalanceFilter::new(g1.clone()).unwrap();
    node_stage(&g1, &model, &four_s);
    for passes in [1, 2, 3, 6] {
        let bp = BalanceParams {
            passes,
            ..BalanceParams::default()
        };
        let mut last = None;
        time(
            &format!("G1 retarget + balance filter ({passes} passes) + check, 4 s at 50 Hz"),
            10,
            || last = Some(filter.retarget(four_s.view(), 20.0, 50.0, &bp).unwrap()),
        );
        let (_, r) = last.unwrap();
        println!(
            "  stages (last run): IK {:.1} ms, output {:.1} ms, checks {:.1} ms, QP {:.1} ms; ZMP \
             within 2 cm {:.1} % -> {:.1} %",
            r.timing.ik_s * 1e3,
            r.timing.output_s * 1e3,
            r.timing.check_s * 1e3,
            r.timing.qp_s * 1e3,
            100.0 * r.before.zmp_balanced_fraction,
            100.0 * r.after.zmp_balanced_fraction,
        );
    }
}

#[allow(dead_code)]
fn fk_only(h: &Humanoid, traj: &reindiffuse::robot::Trajectory) {
    let mut poses = Vec::new();
    for f in &traj.frames {
        h.forward_kinematics(&f.root.isometry(), &f.positions, &mut poses);
        std::hint::black_box(&poses);
    }
}
