//! The physical rewards' optimum is the data: every motion of the procedural corpus (every
//! family, jumps and runs included, both sides) scores the maximum on each of the four terms to
//! within 1 % on sliding and 0.5 % / 0.05 % / 0.1 % on floating, penetration and clipping
//! ([`CORPUS_FLOOR`]), under the default rewards and the shipped recipes' (models/finetune-default.yaml
//! and models/finetune-tight-anchor.yaml: contact ramp, flight limits 0.6 / 0.55 s;
//! models/finetune-low-flight.yaml, whose low-flight limit costs them nothing at
//! all); samples of the shipped default score like the data ([`MODEL_FLOOR`]) and those of its
//! pretrained start measurably lower.
use rand::SeedableRng;
use reindiffuse::model::Checkpoint;
use reindiffuse::motion::skeleton::T2M;
use reindiffuse::rl::config::FinetuneConfig;
use reindiffuse::rl::rewards::{frame_rewards, RewardConfig};
use reindiffuse::synth::{generate_family_mirrored, Family};
use std::path::Path;
use tch::{Device, Kind, Tensor};

/// Mean reward per term (sliding, floating, penetration, clipping) of joints `[T, 22, 3]`.
fn term_means(joints: &ndarray::Array3<f32>) -> [f64; 4] {
    term_means_with(joints, &RewardConfig::default())
}

/// [`term_means`] under the rewards `cfg`.
fn term_means_with(joints: &ndarray::Array3<f32>, cfg: &RewardConfig) -> [f64; 4] {
    let (t, j, _) = joints.dim();
    let x = Tensor::from_slice(joints.as_standard_layout().as_slice().unwrap())
        .view([1, t as i64, j as i64, 3]);
    let mask = Tensor::ones([1, t as i64], (Kind::Float, Device::Cpu));
    let m = frame_rewards(&x, None, &mask, &T2M, cfg).means(&mask);
    [m[0], m[1], m[2], m[3]]
}

/// The rewards of a fine-tuning config in models/.
fn shipped(name: &str) -> RewardConfig {
    FinetuneConfig::load(
        &Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("models")
            .join(name),
    )
    .unwrap()
    .rewards
}

/// Per term, what every corpus motion scores at least (the maximum is 1): [`MODEL_FLOOR`]
/// with sliding at 0.99. The pretrained model's samples fail it on sliding (0.9657) and
/// penetration (0.9977); a floor of 0.99 on every term let them pass on three of the four.
const CORPUS_FLOOR: [f64; 4] = [0.99, 0.995, 0.9995, 0.999];

/// Every motion of the corpus sample [`assert_corpus_scores_the_maximum`] scores.
fn corpus_motions() -> Vec<ndarray::Array3<f32>> {
    let mut out = Vec::new();
    for fam in Family::ALL {
        for seed in 0..6u64 {
            for mirror in [false, true] {
                let mut rng = rand::rngs::StdRng::seed_from_u64(77 + seed);
                out.push(generate_family_mirrored(fam, &mut rng, mirror).joints);
            }
        }
    }
    out
}

#[test]
fn every_corpus_motion_scores_the_maximum_on_every_term() {
    for cfg in [
        RewardConfig::default(),
        shipped("finetune-default.yaml"),
        shipped("finetune-tight-anchor.yaml"),
        shipped("finetune-low-flight.yaml"),
    ] {
        assert_corpus_scores_the_maximum(&cfg);
    }
}

fn assert_corpus_scores_the_maximum(cfg: &RewardConfig) {
    let mut worst = [1.0f64; 4];
    let motions = corpus_motions();
    for m in &motions {
        for (w, r) in worst.iter_mut().zip(term_means_with(m, cfg)) {
            *w = w.min(r);
        }
    }
    assert!(motions.len() >= 200);
    eprintln!("worst corpus motion per term: {worst:?}");
    for ((name, w), floor) in ["sliding", "floating", "penetration", "clipping"]
        .iter()
        .zip(worst)
        .zip(CORPUS_FLOOR)
    {
        assert!(
            w >= floor,
            "a corpus motion scores {w:.4} on {name} (max 1, floor {floor}) under {cfg:?}"
        );
    }
}

/// The low-flight limit of models/finetune-low-flight.yaml costs the corpus nothing at all: every
/// motion's floating term is the one without the limit (the runs' strides, the sequences' hops
/// stay flight), while a limit of 2 frames would cost the runs' 3-frame strides.
#[test]
fn the_low_flight_limit_costs_no_corpus_motion_anything() {
    let with = shipped("finetune-low-flight.yaml");
    assert!(with.max_low_flight_s.is_some());
    let without = RewardConfig {
        max_low_flight_s: None,
        ..with
    };
    let tight = RewardConfig {
        max_low_flight_s: Some(0.1),
        ..with
    };
    let mut tight_costs = 0;
    for m in &corpus_motions() {
        let free = term_means_with(m, &without)[1];
        assert_eq!(
            term_means_with(m, &with)[1],
            free,
            "a corpus motion pays the limit"
        );
        tight_costs += usize::from(term_means_with(m, &tight)[1] < free);
    }
    assert!(
        tight_costs > 0,
        "a 2-frame limit costs no corpus motion: the check cannot fail"
    );
}

/// Mean reward per term of the samples of checkpoint `dir` (4 locomotion prompts, 4 s, seed 5,
/// the model's guidance).
fn sample_term_means(dir: &str) -> [f64; 4] {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join(dir);
    tch::set_num_threads(1);
    let ck = Checkpoint::load(&dir, Device::Cpu).expect("checkpoint loads");
    let texts = [
        "a person walks forward",
        "someone jogs in a straight line",
        "a man walks backwards",
        "a person runs forward",
    ];
    let joints = ck
        .sample_joints(&texts, &[80; 4], 5, 50, ck.guidance(None))
        .unwrap();
    let mut model = [0.0f64; 4];
    for j in &joints {
        for (acc, r) in model.iter_mut().zip(term_means(j)) {
            *acc += r / joints.len() as f64;
        }
    }
    eprintln!("{}: term means {model:?}", dir.display());
    model
}

/// The terms (by name) on which the samples of `dir` score below [`MODEL_FLOOR`].
fn terms_below_the_floor(dir: &str) -> Vec<String> {
    ["sliding", "floating", "penetration", "clipping"]
        .iter()
        .zip(sample_term_means(dir))
        .zip(MODEL_FLOOR)
        .filter(|((_, m), f)| m < f)
        .map(|((n, m), f)| format!("{n} {m:.4} < {f}"))
        .collect()
}

/// Per term (sliding, floating, penetration, clipping), the mean reward of
/// [`sample_term_means`]' samples a model must reach to score like the data. Measured
/// (`cargo test --test rl_rewards -- samples --nocapture`): the default 0.9894 / 0.9986 /
/// 0.99998 / 1, the pretrained model 0.9657 / 0.9995 / 0.9977 / 1; the corpus's worst motion
/// 0.9962 / 0.9987 / 1 / 1. The pretrained model falls below on sliding and penetration, the
/// artifacts the fine-tuning removes; on these prompts it floats no more than the default (its
/// floating term is higher), and neither model clips.
const MODEL_FLOOR: [f64; 4] = [0.98, 0.995, 0.9995, 0.999];

#[test]
fn samples_of_the_default_model_score_like_the_data() {
    let below = terms_below_the_floor("models/default");
    assert!(below.is_empty(), "the default model's samples: {below:?}");
}

#[test]
fn samples_of_the_pretrained_model_score_lower_than_the_data() {
    let below = terms_below_the_floor("models/default/pretrained");
    assert!(
        below.len() >= 2,
        "the pretrained model's samples: only {below:?} below the floor"
    );
}
