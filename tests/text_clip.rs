//! CLIP text tower on a small random config with a tiny BPE tokenizer: layout, MDM truncation,
//! causal masking and EOT pooling. (No real CLIP weights are available offline.)
use reindiffuse::text::{clip, load_encoder, ClipText, TextEncoder};
use tch::{Device, Kind, Tensor};

/// A CLIP-style BPE tokenizer (lower-casing, whitespace split, `</w>` word ends) over a-z, with two
/// merges, written as tokenizer.json.
fn tiny_tokenizer_json() -> String {
    let mut vocab = serde_json::Map::new();
    let mut id = 0u32;
    let mut add = |t: String, vocab: &mut serde_json::Map<String, serde_json::Value>| {
        vocab.insert(t, id.into());
        id += 1;
    };
    for c in 'a'..='z' {
        add(c.to_string(), &mut vocab);
        add(format!("{c}</w>"), &mut vocab);
    }
    add("th".into(), &mut vocab);
    add("the</w>".into(), &mut vocab);
    add(clip::SOT.into(), &mut vocab);
    add(clip::EOT.into(), &mut vocab);
    let n = vocab.len();
    serde_json::json!({
        "version": "1.0",
        "truncation": null,
        "padding": null,
        "added_tokens": [
            {"id": n - 2, "content": clip::SOT, "single_word": false, "lstrip": false, "rstrip": false, "normalized": true, "special": true},
            {"id": n - 1, "content": clip::EOT, "single_word": false, "lstrip": false, "rstrip": false, "normalized": true, "special": true}
        ],
        "normalizer": {"type": "Lowercase"},
        "pre_tokenizer": {"type": "Whitespace"},
        "post_processor": null,
        "decoder": null,
        "model": {
            "type": "BPE", "dropout": null, "unk_token": null, "continuing_subword_prefix": null,
            "end_of_word_suffix": "</w>", "fuse_unk": false, "byte_fallback": false,
            "vocab": vocab, "merges": ["t h", "th e</w>"]
        }
    })
    .to_string()
}

fn write_folder(dir: &std::path::Path) -> usize {
    let tok = tiny_tokenizer_json();
    std::fs::write(dir.join("tokenizer.json"), &tok).unwrap();
    let vocab_size = 2 * 26 + 4;
    let cfg = serde_json::json!({
        "projection_dim": 24,
        "text_config": {"vocab_size": vocab_size, "hidden_size": 32, "intermediate_size": 64,
            "num_attention_heads": 4, "num_hidden_layers": 2, "max_position_embeddings": 77,
            "hidden_act": "quick_gelu", "layer_norm_eps": 1e-5}
    });
    std::fs::write(dir.join("config.json"), cfg.to_string()).unwrap();
    let c: clip::ClipTextConfig = serde_json::from_value(cfg["text_config"].clone()).unwrap();
    let c = clip::ClipTextConfig {
        projection_dim: Some(24),
        ..c
    };
    let t = tokenizers::Tokenizer::from_bytes(tok.as_bytes()).unwrap();
    tch::manual_seed(3);
    let m = ClipText::random(&c, t, Device::Cpu).unwrap();
    m.save_weights(dir.join("model.safetensors")).unwrap();
    vocab_size
}

#[test]
fn clip_tower_layout_truncation_and_pooling() {
    let dir = tempfile::tempdir().unwrap();
    let vocab = write_folder(dir.path());
    let m = ClipText::load(dir.path(), Device::Cpu).unwrap();
    assert_eq!(m.dim(), 24);
    let (sot, eot) = (vocab as i64 - 2, vocab as i64 - 1);

    // Tokens: sot, BPE pieces, eot, zero padding to 77.
    let ids = m
        .tokenize(&[
            "The cat",
            "a b c d e f g h i j k l m n o p q r s t u v w x y z",
        ])
        .unwrap();
    assert_eq!(ids.size(), vec![2, 77]);
    let row0: Vec<i64> = Vec::try_from(ids.get(0)).unwrap();
    // "the" -> the</w> (two merges), "cat" -> c a t</w>
    assert_eq!(row0[0], sot);
    assert_eq!(row0[1], 53, "the</w> merged");
    assert_eq!(&row0[2..5], &[4, 0, 39]);
    assert_eq!(row0[5], eot);
    assert!(row0[6..].iter().all(|&v| v == 0));
    // 26 one-letter words truncated to MDM's 20 tokens, eot at position 21.
    let row1: Vec<i64> = Vec::try_from(ids.get(1)).unwrap();
    assert_eq!(row1[21], eot);
    assert!(row1[22..].iter().all(|&v| v == 0));
    assert_eq!(row1[20], 2 * 19 + 1, "the 20th word (t) is the last kept");

    let e = m.encode(&["The cat", "the dog", "The cat"]).unwrap();
    assert_eq!(e.size(), vec![3, 24]);
    assert_eq!(e.kind(), Kind::Float);
    assert!((&e.get(0) - e.get(2)).abs().max().double_value(&[]) == 0.0);
    assert!((&e.get(0) - e.get(1)).abs().max().double_value(&[]) > 1e-4);

    // Texts equal in their first 20 tokens embed identically (MDM truncation).
    let long_a = "a b c d e f g h i j k l m n o p q r s t u v";
    let long_b = "a b c d e f g h i j k l m n o p q r s t x y z";
    let e2 = m.encode(&[long_a, long_b]).unwrap();
    assert!((&e2.get(0) - e2.get(1)).abs().max().double_value(&[]) == 0.0);

    // Causal mask + EOT pooling: whatever follows the EOT token cannot change the output.
    let ids2 = ids.copy();
    let _ = ids2.get(0).narrow(0, 6, 71).fill_(7);
    let (a, b) = tch::no_grad(|| (m.forward_tokens(&ids), m.forward_tokens(&ids2)));
    assert!((&a - &b).abs().max().double_value(&[]) < 1e-6);
    // ... but tokens before it do.
    let ids3 = ids.copy();
    let _ = ids3.get(0).narrow(0, 2, 1).fill_(9);
    let c = tch::no_grad(|| m.forward_tokens(&ids3));
    assert!((&a.get(0) - c.get(0)).abs().max().double_value(&[]) > 1e-5);
    let _ = Tensor::zeros([1], (Kind::Float, Device::Cpu));

    // The loader by name.
    let enc = load_encoder(&format!("clip:{}", dir.path().display()), Device::Cpu).unwrap();
    assert_eq!(enc.name(), "clip");
    assert!(load_encoder("nope", Device::Cpu).is_err());
    assert!(ClipText::load(dir.path().join("missing"), Device::Cpu).is_err());
}
