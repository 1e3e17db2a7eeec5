//! `reindiffuse evaluate --model`: a 1-step tiny MDM from `reindiffuse pretrain` evaluated with a
//! random tiny evaluator (Real row + model row with multimodality), its chart (and `reindiffuse
//! chart` on its JSON and on tools/pool_seeds.py's), and the clear error when the model's Mean/Std
//! are not the dataset's.
mod common;
use reindiffuse::eval::evaluator::{Config, Evaluator, WordVectors, WordVectorsSpec};
use reindiffuse::motion::io::write_npy;
use std::path::Path;
use std::process::Command;

use common::reindiffuse as bin;

fn run(cmd: &mut Command) -> (bool, String) {
    let out = cmd.output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    (out.status.success(), err)
}

fn tiny_evaluator(dir: &Path, data: &Path) {
    let spec = WordVectorsSpec::MiniLm { dir: None };
    let cfg = Config {
        dim_movement_enc_hidden: 16,
        dim_movement_latent: 16,
        dim_text_hidden: 16,
        dim_motion_hidden: 16,
        dim_coemb_hidden: 8,
        word_vectors: spec.clone(),
        ..Config::default()
    };
    let norm = reindiffuse::motion::normalize::Normalizer::from_dir(data).unwrap();
    let words = WordVectors::load(&spec, dir).unwrap();
    Evaluator::new(cfg, norm.mean, norm.std, words, tch::Device::Cpu)
        .unwrap()
        .save(dir)
        .unwrap();
}

// Over 120 lines: one end-to-end scenario (train a tiny model and evaluator, evaluate, check
// the tables) whose steps read the files the previous ones wrote.
#[test]
fn evaluate_a_pretrained_model_with_multimodality() {
    if common::minilm().is_none() {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let (data, ev, ck) = (
        tmp.path().join("data"),
        tmp.path().join("ev"),
        tmp.path().join("ck"),
    );
    common::eval_data::build(&data, 2, 0, 2, 5);
    tiny_evaluator(&ev, &data);
    let cfg = reindiffuse::model::Config {
        latent_dim: 32,
        ff_size: 64,
        num_layers: 1,
        diffusion_steps: 10,
        ..reindiffuse::model::Config::small()
    };
    let cfg_path = tmp.path().join("tiny.json");
    cfg.save(&cfg_path).unwrap();
    let (ok, err) = run(bin().args([
        "pretrain",
        "--config",
        cfg_path.to_str().unwrap(),
        "--steps",
        "1",
        "--batch",
        "4",
        "--device",
        "cpu",
        "--data",
        data.to_str().unwrap(),
        "--out",
        ck.to_str().unwrap(),
    ]));
    assert!(ok, "pretrain failed: {err}");
    let stem = tmp.path().join("table");
    let evaluate = |data: &Path| {
        let mut c = bin();
        c.args([
            "evaluate",
            "--data",
            data.to_str().unwrap(),
            "--evaluator",
            ev.to_str().unwrap(),
            "--model",
            ck.to_str().unwrap(),
            "--reps",
            "2",
            "--steps",
            "2",
            "--mm-texts",
            "3",
            "--mm-generations",
            "2",
            "--device",
            "cpu",
            "--out",
            stem.to_str().unwrap(),
        ]);
        run(&mut c)
    };
    let (ok, err) = evaluate(&data);
    assert!(ok, "evaluate failed: {err}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(tmp.path().join("table.json")).unwrap())
            .unwrap();
    let rows = json["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 2, "{json}");
    assert_eq!(rows[0]["name"], "Real");
    assert_eq!(rows[1]["name"], "ck");
    assert!(rows[0]["multimodality"].is_null());
    let mm = rows[1]["multimodality"]["mean"].as_f64().unwrap();
    assert!(mm.is_finite() && mm > 0.0, "{mm}");
    assert!(rows[1]["timing"]["sampling_s"].as_f64().unwrap() > 0.0);
    let md = std::fs::read_to_string(tmp.path().join("table.md")).unwrap();
    assert!(md.contains("| Real |") && md.contains("| ck |"), "{md}");
    // Its chart: six panels in two rows over a legend of the two rows.
    let png = image::open(tmp.path().join("table.png")).unwrap().to_rgb8();
    assert_eq!(png.dimensions(), (990, 40 + 2 * 270 + 12 + 2 * 24));
    // `chart` draws the same from the JSON (same default title: the file's name and guidance).
    let redrawn = tmp.path().join("redrawn.png");
    let chart = |table: &Path, out: &Path| {
        run(bin().args([
            "chart",
            table.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ]))
    };
    let (ok, err) = chart(&tmp.path().join("table.json"), &redrawn);
    assert!(ok, "chart failed: {err}");
    assert!(
        image::open(&redrawn).unwrap().to_rgb8() == png,
        "chart of table.json differs from evaluate's table.png"
    );
    // tools/pool_seeds.py's pooled JSON is a table `chart` reads (python3, or the test peers').
    let py = std::env::var_os("REINDIFFUSE_PYTHON").unwrap_or_else(|| "python3".into());
    let pool = Command::new(py)
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("tools/pool_seeds.py"))
        .arg(tmp.path().join("table.json"))
        .arg(tmp.path().join("pooled.md"))
        .output()
        .unwrap();
    assert!(
        pool.status.success(),
        "{}",
        String::from_utf8_lossy(&pool.stderr)
    );
    let pooled: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(tmp.path().join("pooled.json")).unwrap())
            .unwrap();
    assert_eq!(pooled["rows"][1]["reps"], 2, "{pooled}");
    let (ok, err) = chart(
        &tmp.path().join("pooled.json"),
        &tmp.path().join("pooled.png"),
    );
    assert!(ok, "chart of the pooled table failed: {err}");
    // A JSON that is no table: a clear error naming the file.
    let (ok, err) = chart(&tmp.path().join("ck/config.json"), &redrawn);
    assert!(
        !ok && err.contains("config.json") && err.contains("not a table"),
        "{err}"
    );

    // The same model against a dataset with other statistics: refused before any sampling.
    let other = tmp.path().join("other");
    common::eval_data::build(&other, 2, 0, 2, 5);
    write_npy(
        other.join("Std.npy"),
        &ndarray::Array1::<f32>::from_elem(263, 2.0).into_dyn(),
    )
    .unwrap();
    let (ok, err) = evaluate(&other);
    assert!(!ok && err.contains("Mean/Std"), "{err}");
}

/// The shipped `models/evaluator` (float16 weights) loads with the small sizes and embeds text
/// and motion to finite vectors (its retrieval numbers are in docs/evaluation.md).
#[test]
fn shipped_evaluator_loads() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/evaluator");
    if common::minilm().is_none() {
        return;
    }
    if !dir.join("model.safetensors").exists() {
        eprintln!("skipping: no models/evaluator");
        return;
    }
    let ev = Evaluator::load(&dir, tch::Device::Cpu).unwrap();
    assert_eq!((ev.config.dim_pose, ev.config.dim_coemb_hidden), (263, 128));
    let toks = vec![vec![
        "a/DET".to_string(),
        "person/NOUN".into(),
        "walk/VERB".into(),
    ]];
    let t = ev.text_embeddings(&toks);
    assert_eq!(t.size(), [1, 128]);
    let m = ev.motion_embeddings(
        &tch::Tensor::zeros([1, 40, 263], (tch::Kind::Float, tch::Device::Cpu)),
        &[40],
    );
    assert!(
        bool::try_from(t.isfinite().all()).unwrap() && bool::try_from(m.isfinite().all()).unwrap()
    );
}
