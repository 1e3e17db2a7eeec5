//! Paths the unit tests read: the repository's files and the reference data.
use std::path::PathBuf;

/// `rel` inside the repository (the workspace root: `urdf/`, `tests/data/`, ...).
pub fn repo(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(rel)
}

/// `rel` inside the reference data (`../shared` beside the repository, or
/// `$REINDIFFUSE_SHARED`), or `None` with the reason printed: the test skips without it.
pub fn shared(rel: &str) -> Option<PathBuf> {
    let root = std::env::var_os("REINDIFFUSE_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| repo("../shared"));
    let p = root.join(rel);
    if p.exists() {
        Some(p)
    } else {
        eprintln!("skipping: {} is absent", p.display());
        None
    }
}
