//! Parity of FID, R-precision and matching score with the reference (numpy/scipy) numbers in
//! `../shared/fixtures/stats_shared.*`. The file stem comes from `REINDIFFUSE_STATS_FIXTURE` so the
//! test passes on any fixture set made the same way.
mod common;
use reindiffuse::{eval::stats, motion::io::read_matrix};
use std::path::{Path, PathBuf};

fn fixture_stem() -> PathBuf {
    match std::env::var_os("REINDIFFUSE_STATS_FIXTURE") {
        Some(s) => PathBuf::from(s),
        None => common::shared_root().join("fixtures/stats_shared"),
    }
}

fn with_suffix(stem: &Path, suffix: &str) -> PathBuf {
    let mut s = stem.as_os_str().to_os_string();
    s.push(suffix);
    PathBuf::from(s)
}

fn load() -> Option<(PathBuf, serde_json::Value)> {
    let stem = fixture_stem();
    let json = with_suffix(&stem, ".json");
    if !json.exists() {
        eprintln!(
            "skipping: fixture {} not found (set REINDIFFUSE_STATS_FIXTURE)",
            json.display()
        );
        return None;
    }
    let v = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    Some((stem, v))
}

#[test]
fn fid_matches_reference() {
    let Some((stem, v)) = load() else { return };
    let a = read_matrix(with_suffix(&stem, "_a.npy")).unwrap();
    let b = read_matrix(with_suffix(&stem, "_b.npy")).unwrap();
    let want = v["fid_a_b"].as_f64().unwrap();
    let got = stats::fid(a.view(), b.view()).unwrap();
    assert!(
        (got - want).abs() <= 1e-3 * want.abs(),
        "FID {got} vs reference {want}"
    );
    let self_fid = stats::fid(a.view(), a.view()).unwrap();
    let want_self = v["fid_a_a"].as_f64().unwrap();
    assert!(
        (self_fid - want_self).abs() < 1e-6,
        "FID(a, a) {self_fid} vs {want_self}"
    );
    // Symmetric in its arguments.
    let ba = stats::fid(b.view(), a.view()).unwrap();
    assert!((ba - got).abs() <= 1e-9 * got.abs().max(1.0));
}

#[test]
fn r_precision_and_matching_score_match_reference() {
    let Some((stem, v)) = load() else { return };
    let text = read_matrix(with_suffix(&stem, "_text_emb.npy")).unwrap();
    let motion = read_matrix(with_suffix(&stem, "_motion_emb.npy")).unwrap();
    let r = stats::retrieval(text.view(), motion.view()).unwrap();
    let want: Vec<f64> = v["r_precision_top1_2_3"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    // Exact: counts over the batch divided by its size.
    assert_eq!(r.r_precision.to_vec(), want, "R-precision");
    let ms = v["matching_score"].as_f64().unwrap();
    assert!(
        (r.matching_score - ms).abs() <= 1e-5 * ms,
        "matching {} vs {ms}",
        r.matching_score
    );
}
