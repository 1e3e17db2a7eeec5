//! Support shared by the core crate's integration tests (`mod common;` in each that needs it).
#![allow(dead_code)]
pub mod faults;

use std::path::PathBuf;
use std::process::Command;

/// The crate's `reindiffuse-core` binary (built by cargo for the integration tests).
pub fn reindiffuse() -> Command {
    Command::new(env!("CARGO_BIN_EXE_reindiffuse-core"))
}

/// The repository (the workspace root: `urdf/`, `scripts/`, `tests/data/`).
pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The reference-data folder (`../shared` beside the repository; `$REINDIFFUSE_SHARED` names
/// another, and an empty one simulates a fresh clone without it: `scripts/test.sh` runs the
/// tests that read it that way too).
pub fn shared_root() -> PathBuf {
    std::env::var_os("REINDIFFUSE_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| repo().join("../shared"))
}

/// `rel` inside the reference data, or `None` with the reason printed: a test that needs it
/// returns early (skips) on a machine without the folder.
pub fn shared(rel: &str) -> Option<PathBuf> {
    let p = shared_root().join(rel);
    if p.exists() {
        Some(p)
    } else {
        eprintln!(
            "skipping: {} is absent (reference data, ../shared)",
            p.display()
        );
        None
    }
}
