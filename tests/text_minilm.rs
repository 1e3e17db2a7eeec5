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
    let (json, st) = (stem.with_extension("json"), stem.with_extension("safetensors"));
    if !json.exists() || !st.exists() {
        eprintln!("skipping: MiniLM fixture {} not found", stem.display());
        return None;
    }
    let dir = default_minilm_dir();
    if !dir.join("model.safetensors").exists() {
        eprintln!("skipping: MiniLM not installed at {} (scripts/setup.sh)", dir.display());
        return None;
    }
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let sentences = v["sentences"].as_array().unwrap().iter().map(|s| s.as_str().unwrap().to_string()).collect();
    let tensors = Tensor::read_safetensors(&st).unwrap().into_iter().collect();
    Some((MiniLm::load(&dir, Device::Cpu).unwrap(), sentences, tensors))
}

#[test]
fn minilm_matches_reference() {
    let Some((m, sentences, r)) = setup() else { return };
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
    let Some((m, sentences, r)) = setup() else { return };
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
