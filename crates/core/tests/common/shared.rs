//! The repository's root and the reference data (`../shared` beside it), for both crates' tests,
//! the core's unit tests (`reindiffuse_core::testing`) and the benches: each includes this file.
use std::path::PathBuf;

/// The repository (the workspace root, holding Cargo.lock: `urdf/`, `scripts/`, `tests/data/`),
/// from either crate's tests.
pub fn repo() -> PathBuf {
    let mut d = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    while !d.join("Cargo.lock").exists() && d.pop() {}
    d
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
