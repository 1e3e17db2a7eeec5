//! The evaluation protocol on a tiny dataset with a random tiny evaluator: the Real row scores
//! better than a generator that returns noise, and the table lists both.
mod common;
use reindiffuse::eval::{
    evaluator::{Config, Evaluator, WordVectors, WordVectorsSpec},
    protocol,
};
use reindiffuse::motion::{
    dataset::{Dataset, Split},
    skeleton::T2M,
};
use tch::{Device, Kind, Tensor};

struct Noise;
impl protocol::MotionGenerator for Noise {
    fn name(&self) -> String {
        "Noise".into()
    }
    fn generate(&mut self, texts: &[String], lengths: &[usize]) -> anyhow::Result<Tensor> {
        let t = *lengths.iter().max().unwrap() as i64;
        Ok(Tensor::randn([texts.len() as i64, t, 263], (Kind::Float, Device::Cpu)) * 2.0)
    }
}

struct Wrong;
impl protocol::MotionGenerator for Wrong {
    fn name(&self) -> String {
        "Wrong".into()
    }
    fn generate(&mut self, texts: &[String], lengths: &[usize]) -> anyhow::Result<Tensor> {
        let t = *lengths.iter().max().unwrap() as i64;
        Ok(Tensor::zeros(
            [texts.len() as i64, t, 251],
            (Kind::Float, Device::Cpu),
        ))
    }
}

#[test]
fn real_row_beats_noise_and_table_has_both_rows() {
    let dir = reindiffuse::eval::evaluator::words::default_minilm_dir();
    if !dir.join("model.safetensors").exists() {
        eprintln!("skipping: no MiniLM");
        return;
    }
    tch::set_num_threads(1);
    tch::manual_seed(0);
    let data = tempfile::tempdir().unwrap();
    common::eval_data::build(data.path(), 1, 0, 6, 3);
    let ds = Dataset::open(data.path(), Split::Test, &T2M).unwrap();
    let spec = WordVectorsSpec::MiniLm { dir: Some(dir) };
    let cfg = Config {
        dim_movement_enc_hidden: 16,
        dim_movement_latent: 16,
        dim_text_hidden: 16,
        dim_motion_hidden: 16,
        dim_coemb_hidden: 8,
        word_vectors: spec.clone(),
        ..Config::default()
    };
    let words = WordVectors::load(&spec, data.path()).unwrap();
    let ev = Evaluator::new(
        cfg,
        ds.normalizer.mean.shallow_clone(),
        ds.normalizer.std.shallow_clone(),
        words,
        Device::Cpu,
    )
    .unwrap();
    let opts = protocol::ProtocolOptions {
        reps: 3,
        batch: 16,
        seed: 0,
        diversity_times: 10,
        mm_texts: 4,
        mm_generations: 3,
        mm_times: 3,
    };
    let real = protocol::real_stats(&ev, &ds, &opts).unwrap();
    let pb = indicatif::ProgressBar::hidden();
    let r = protocol::evaluate_row(&ev, &ds, &real, None, &opts, &pb).unwrap();
    let mut g = Noise;
    let n = protocol::evaluate_row(&ev, &ds, &real, Some(&mut g), &opts, &pb).unwrap();
    assert!(
        r.fid.mean < n.fid.mean,
        "real {:?} noise {:?}",
        r.fid,
        n.fid
    );
    assert!(r.fid.ci95.is_finite() && r.skate_ratio.mean.is_finite() && n.clip_m.mean.is_finite());
    assert!(r.diversity.is_some());
    // Multimodality only for generators: noise generations of one caption are far apart.
    assert!(r.multimodality.is_none());
    let mm = n.multimodality.expect("noise row multimodality");
    assert!(mm.mean > 1e-3 && mm.mean.is_finite(), "{mm:?}");
    // A generator with the wrong feature size is a clear error.
    let mut w = Wrong;
    let err = format!(
        "{:#}",
        protocol::evaluate_row(&ev, &ds, &real, Some(&mut w), &opts, &pb).unwrap_err()
    );
    assert!(err.contains("251") && err.contains("263"), "{err}");
    let md = protocol::markdown_table(&[r, n]);
    assert!(
        md.lines().nth(2).unwrap().starts_with("| Real |") && md.contains("| Noise |"),
        "{md}"
    );
}
