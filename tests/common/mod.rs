//! Support shared by the integration tests (`mod common;` in each test crate that needs it).
#![allow(dead_code)]
pub mod eval_data;
pub mod ros;
/// The reference data and the repository's root, as the core crate's tests find them.
#[path = "../../crates/core/tests/common/shared.rs"]
pub mod shared;

// Each test crate uses some of them.
#[allow(unused_imports)]
pub use shared::{shared, shared_root};

use std::path::PathBuf;
use std::process::Command;

/// The crate's `reindiffuse` binary (built by cargo for the integration tests).
pub fn reindiffuse() -> Command {
    Command::new(env!("CARGO_BIN_EXE_reindiffuse"))
}

/// The MiniLM folder (`text::default_minilm_dir`), or `None` with the reason printed: a test that
/// needs it returns early (skips) on a machine where `scripts/setup.sh` has not run.
pub fn minilm() -> Option<PathBuf> {
    let d = reindiffuse::text::default_minilm_dir();
    if d.join("model.safetensors").exists() {
        Some(d)
    } else {
        eprintln!(
            "skipping: MiniLM not installed at {} (run scripts/setup.sh)",
            d.display()
        );
        None
    }
}

/// The device the model tests run on: `REINDIFFUSE_TEST_DEVICE` (`cpu`, `cuda`, `cuda:N`; default
/// `cpu`), so `scripts/gpu.sh` can run the same parity tests on a GPU. CI never sets it.
#[allow(dead_code)]
pub fn test_device() -> tch::Device {
    let spec = std::env::var("REINDIFFUSE_TEST_DEVICE").unwrap_or_else(|_| "cpu".into());
    spec.parse::<reindiffuse::device::DeviceSpec>()
        .map_err(anyhow::Error::msg)
        .and_then(|d| d.resolve())
        .unwrap_or_else(|e| panic!("REINDIFFUSE_TEST_DEVICE={spec}: {e}"))
}

/// The real HumanML3D motion 012314 (`../shared`) as joints `[T, 22, 3]`, or, where it is
/// absent, a procedural walk (seed 3) with the reason printed; the name says which.
pub fn real_or_synthetic() -> (ndarray::Array3<f32>, &'static str) {
    use rand::SeedableRng;
    match shared("reference/humanml3d/new_joints/012314.npy") {
        Some(p) => (
            reindiffuse::motion::io::read_npy(&p)
                .unwrap()
                .into_dimensionality()
                .unwrap(),
            "012314",
        ),
        None => {
            eprintln!("../shared absent: a synthetic walk instead of 012314");
            let mut rng = rand::rngs::StdRng::seed_from_u64(3);
            let walk = reindiffuse::synth::generate_family(
                reindiffuse::synth::families::Family::Walk,
                &mut rng,
            );
            (walk.joints, "synthetic walk")
        }
    }
}
