//! all-MiniLM-L6-v2 parity with the reference sentence-transformers embeddings
//! (`REINDIFFUSE_MINILM_FIXTURE` = file stem, default `../shared/fixtures/minilm_shared`).
mod common;
use reindiffuse::text::{default_minilm_dir, CachedEncoder, MiniLm, TextEncoder};
use std::collections::HashMap;
use std::path::PathBuf;
use tch::{Device, Tensor};

fn setup() -> Option<(MiniLm, Vec<String>, HashMap<String, Tensor>)> {
    let stem = std::env::var_os("REINDIFFUSE_MINILM_FIXTURE")
        .map(PathBuf::from)
        .unwrap_or_else(|| common::shared_root().join("fixtures/minilm_shared"));
    let (json, st) = (
        stem.with_extension("json"),
        stem.with_extension("safetensors"),
    );
    if !json.exists() || !st.exists() {
        eprintln!("skipping: MiniLM fixture {} not found", stem.display());
        return None;
    }
    let dir = default_minilm_dir();
    if !dir.join("model.safetensors").exists() {
        eprintln!(
            "skipping: MiniLM not installed at {} (scripts/setup.sh)",
            dir.display()
        );
        return None;
    }
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let sentences = v["sentences"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s.as_str().unwrap().to_string())
        .collect();
    let tensors = Tensor::read_safetensors(&st).unwrap().into_iter().collect();
    Some((MiniLm::load(&dir, Device::Cpu).unwrap(), sentences, tensors))
}

#[test]
fn minilm_matches_reference() {
    let Some((m, sentences, r)) = setup() else {
        return;
    };
    let s: Vec<&str> = sentences.iter().map(String::as_str).collect();
    let (ids, mask) = m.tokenize(&s).unwrap();
    assert_eq!(ids, r["input_ids"], "token ids differ");
    assert_eq!(mask, r["attention_mask"], "attention mask differs");
    let e = m.encode(&s).unwrap();
    assert_eq!(e.size(), vec![s.len() as i64, 384]);
    let err = (&e - &r["embeddings"]).abs().max().double_value(&[]);
    eprintln!("max |diff| {err:e}");
    assert!(err < 1e-4, "embeddings differ by {err}");
}

#[test]
fn cache_returns_the_same_embeddings_and_encodes_each_text_once() {
    let Some((m, sentences, r)) = setup() else {
        return;
    };
    let c = CachedEncoder::new(Box::new(m));
    let s: Vec<&str> = sentences.iter().map(String::as_str).collect();
    let a = c.encode(&s).unwrap();
    let distinct: std::collections::HashSet<&str> = s.iter().copied().collect();
    assert_eq!(c.len(), distinct.len());
    let b = c.encode(&[s[2], s[0]]).unwrap();
    assert_eq!(c.len(), distinct.len());
    assert!((&b.get(0) - a.get(2)).abs().max().double_value(&[]) == 0.0);
    assert!((&a - &r["embeddings"]).abs().max().double_value(&[]) < 1e-4);
    assert_eq!(c.dim(), 384);
}

/// `minilm-tokens`: one unit vector per real token in its slot, zeros after, the same tokens
/// whether a text is encoded alone or in a batch with a longer one; mean-pooling the slots
/// gives back the sentence embedding's direction; a one-word side swap changes its token only.
#[test]
fn token_features_fill_one_slot_per_token() {
    use reindiffuse::text::bert::TOKEN_SLOTS;
    use reindiffuse::text::MiniLmTokens;
    let Some(dir) = common::minilm() else { return };
    let tok = MiniLmTokens::load(&dir, Device::Cpu).unwrap();
    let pooled = MiniLm::load(&dir, Device::Cpu).unwrap();
    assert_eq!(tok.dim(), TOKEN_SLOTS * 384);
    assert_eq!(tok.name(), "minilm-tokens");
    let texts = [
        "a man waves with his left hand",
        "a man waves with his right hand",
        "a person walks forward and then turns around slowly",
    ];
    let t = tok.encode(&texts).unwrap().view([3, TOKEN_SLOTS, 384]);
    let norms = t.norm_scalaropt_dim(2.0, [2], false); // [3, slots]
    let (ids, mask) = pooled.tokenize(&texts).unwrap();
    for i in 0..3 {
        let n = mask.get(i as i64).sum(tch::Kind::Int64).int64_value(&[]);
        for s in 0..TOKEN_SLOTS {
            let v = norms.double_value(&[i as i64, s]);
            if s < n {
                assert!((v - 1.0).abs() < 1e-4, "text {i} slot {s}: norm {v}");
            } else {
                assert!(v == 0.0, "text {i} padding slot {s}: norm {v}");
            }
        }
    }
    // Alone or beside a longer text: the same features (padding does not leak into tokens).
    let alone = tok.encode(&texts[..1]).unwrap().view([1, TOKEN_SLOTS, 384]);
    assert!(alone.get(0).allclose(&t.get(0), 1e-4, 1e-5, false));
    // Left vs right: the slot of the one differing word piece moves the most.
    let id = |i: i64, s: i64| ids.int64_value(&[i, s]);
    let n = mask.get(0).sum(tch::Kind::Int64).int64_value(&[]);
    let differing: Vec<i64> = (0..n).filter(|&s| id(0, s) != id(1, s)).collect();
    assert_eq!(
        differing.len(),
        1,
        "left/right should differ in one word piece"
    );
    let cos = (t.get(0) * t.get(1))
        .sum_dim_intlist(-1, false, tch::Kind::Float)
        .narrow(0, 0, n);
    assert_eq!(
        cos.argmin(0, false).int64_value(&[]),
        differing[0],
        "token cosines {cos:?}"
    );
    assert!(
        cos.double_value(&[differing[0]]) < 0.95,
        "token cosines {cos:?}"
    );
}
