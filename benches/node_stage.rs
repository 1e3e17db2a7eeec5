//! Benchmark of the node's retarget + check stage on one G1 goal of 4 s (divan, one core):
//! `TargetRetargeter` with the balance filter, then `RapierChecker` with the G1's dynamics check,
//! the filter's dynamics check reused (what the node runs) against checked again.
//! `cargo bench --bench node_stage` (`make bench`); results in docs/robot.md.
#[path = "../crates/core/benches/common/mod.rs"]
mod common;

use divan::Bencher;
use reindiffuse::pipeline::{
    Candidate, MotionChecker, RapierChecker, Retargeter, TargetRetargeter,
};
use reindiffuse::robot::balance::BalanceParams;
use reindiffuse::robot::dynamics::{DynamicsModel, DynamicsParams};
use reindiffuse::robot::{Humanoid, Target};
use std::sync::Arc;

fn main() {
    divan::main();
}

/// The stage as the node runs it (`reuse`: the filter's check travels with the motion) or with
/// the carried check dropped, so the checker runs it again.
#[divan::bench(args = [true, false], sample_count = 10)]
fn g1_goal(b: Bencher, reuse: bool) {
    let g1 = common::g1();
    let Target::Mapped(map) = &g1 else {
        unreachable!("urdf/g1.yaml is a joint map")
    };
    let model = DynamicsModel::from_map(map).unwrap();
    let c = Candidate {
        joints_m: common::four_s(),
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
    let mut ck = RapierChecker::new(Arc::new(Humanoid::t2m())).with_dynamics(
        model,
        DynamicsParams::default(),
        true,
    );
    b.bench_local(|| {
        let mut m = rt.retarget(&c).unwrap();
        if !reuse {
            m.dynamics = None;
        }
        ck.check(&c, &m).unwrap()
    });
}
