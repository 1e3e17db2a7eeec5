//! Training a (tiny) evaluator separates the caption classes of a small dataset: held-out
//! R-precision far above chance, a loadable evaluator folder and a report.
mod common;
use reindiffuse::eval::{
    evaluator::{Config, Evaluator, WordVectorsSpec},
    train,
};
use std::path::Path;

#[test]
fn trained_evaluator_retrieves_held_out_motions() {
    let Some(minilm) = common::minilm() else {
        return;
    };
    tch::set_num_threads(1);
    let data = tempfile::tempdir().unwrap();
    let out = tempfile::tempdir().unwrap();
    common::eval_data::build(data.path(), 8, 2, 4, 1);
    let tiny = Config {
        dim_movement_enc_hidden: 32,
        dim_movement_latent: 32,
        dim_text_hidden: 32,
        dim_motion_hidden: 32,
        dim_coemb_hidden: 32,
        dim_word: 384,
        ..Config::default()
    };
    let opts = train::TrainOptions {
        steps: 300,
        ae_steps: 20,
        batch_size: 16,
        lr: 2e-3,
        ae_lr: 2e-3,
        eval_every: 200,
        margin: 3.0,
        config: Some(tiny),
        words: WordVectorsSpec::MiniLm { dir: Some(minilm) },
        progress: false,
        ..Default::default()
    };
    let r = train::train(data.path(), out.path(), &opts).unwrap();
    eprintln!("{r:?}");
    assert_eq!((r.train_pairs, r.test_pairs), (48, 24));
    // All embeddings collapsed to one point would cost margin^2 = 9 (negatives at distance 0):
    // training must do better than that.
    assert!(r.final_loss < 9.0, "final loss {}", r.final_loss);
    assert!(r.test.r_precision[0] <= r.test.r_precision[2]);
    assert!(r.final_ae_loss.is_finite() && r.best_val_loss.is_finite());
    let ev = Evaluator::load(out.path(), tch::Device::Cpu).unwrap();
    assert_eq!(ev.config.dim_coemb_hidden, 32);
    assert!(Path::new(&out.path().join("train_report.json")).exists());
}

/// Held-out retrieval of the small evaluator on 6 caption classes (4 test motions each): with
/// perfect class separation but no way to tell a class's motions apart, top-3 is about 3/4;
/// chance is 3/24. (It stayed at chance while the MiniLM tokenizer padded every word to 128
/// pieces.)
#[test]
fn trained_evaluator_separates_held_out_classes() {
    let Some(minilm) = common::minilm() else {
        return;
    };
    tch::set_num_threads(1);
    let data = tempfile::tempdir().unwrap();
    let out = tempfile::tempdir().unwrap();
    common::eval_data::build(data.path(), 8, 2, 4, 1);
    let opts = train::TrainOptions {
        steps: STEPS,
        ae_steps: 50,
        batch_size: 16,
        lr: 1e-3,
        ae_lr: 1e-3,
        margin: 3.0,
        eval_every: STEPS,
        size: train::Size::Small,
        words: WordVectorsSpec::MiniLm { dir: Some(minilm) },
        progress: false,
        ..Default::default()
    };
    let r = train::train(data.path(), out.path(), &opts).unwrap();
    eprintln!("{r:?}");
    assert!(
        r.test.r_precision[2] >= 0.5,
        "top-3 {:?}",
        r.test.r_precision
    );
}

const STEPS: usize = 150;

#[test]
fn bad_dataset_is_a_clear_error() {
    let data = tempfile::tempdir().unwrap();
    let out = tempfile::tempdir().unwrap();
    common::eval_data::build(data.path(), 1, 0, 1, 2);
    std::fs::remove_file(data.path().join("test.txt")).unwrap();
    let err = format!(
        "{:#}",
        train::train(
            data.path(),
            out.path(),
            &train::TrainOptions {
                progress: false,
                ..Default::default()
            }
        )
        .unwrap_err()
    );
    assert!(err.contains("test.txt") || err.contains("Test"), "{err}");
}
