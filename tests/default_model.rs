//! The shipped default model (`models/default`): it loads, and paraphrases it never saw in
//! training (`tests/data/paraphrases.tsv`) give motions of the right kind, judged by the
//! model-free kinematic classifier (`eval::kinematic`), sampled as users sample it: with the
//! model's own guidance scale (`guidance_param` in config.json). `tests/data/heldout_sides.tsv`
//! adds the side: wave / kick / punch with either hand or leg, turns, side steps and circles both
//! ways, walking backwards.
use reindiffuse::eval::kinematic::{classify, kinematic_features, read_prompt_list, Expectation};
use reindiffuse::eval::physical::physical_metrics;
use reindiffuse::model::Checkpoint;
use std::path::Path;
use tch::Device;

const SECONDS: f64 = 4.0;
/// Motions per prompt (different seeds); a prompt is right when most of them are.
const TRIES: usize = 3;
/// Fraction of held-out side-prompt (prompt, seed) pairs the shipped model must get right, family
/// and side: a floor with a margin under what it reaches (44 of 48, 92 %, at its guidance 2.5;
/// models/README.md), so that a different CPU's rounding of one sample cannot fail it; the
/// model's target is 90 %.
const MIN_SIDE_PAIRS_RIGHT: f64 = 0.85;
/// The floor of [`blind_prompts_follow_the_side_they_name`], under what the shipped model
/// reaches on the blind list (41 of 48; models/README.md).
const MIN_BLIND_PAIRS_RIGHT: f64 = 0.75;

fn default_model() -> Checkpoint {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/default");
    tch::set_num_threads(1);
    Checkpoint::load(&dir, Device::Cpu).expect("models/default loads")
}

/// A prompt list of `tests/data` (`eval::kinematic::read_prompt_list`).
fn prompt_list(name: &str) -> Vec<(String, Expectation)> {
    read_prompt_list(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data")
            .join(name),
    )
    .unwrap()
}

/// `TRIES` motions of `SECONDS` per prompt, as one batch (seed 7) at the model's own guidance:
/// prompt `i`'s motions are `[i * TRIES, (i + 1) * TRIES)`.
fn sample_each(ck: &Checkpoint, list: &[(String, Expectation)]) -> Vec<ndarray::Array3<f32>> {
    let frames = (SECONDS * ck.skeleton.fps as f64).round() as usize;
    let texts: Vec<&str> = list
        .iter()
        .flat_map(|(p, _)| std::iter::repeat_n(p.as_str(), TRIES))
        .collect();
    ck.sample_joints(&texts, &vec![frames; texts.len()], 7, 50, ck.guidance(None))
        .unwrap()
}

/// The held-out lists, each a test's: `synth --hold-out` keeps their prompts out of the corpus.
const HELD_OUT_LISTS: [&str; 3] = [
    "heldout_sides.tsv",
    "heldout_sides_blind.tsv",
    "paraphrases.tsv",
];

/// The lower-cased captions (final period dropped) of the corpus the default model was trained
/// on, `synth --count 3000 --seed 1` (scripts/train-default-model.sh), regenerated with every
/// mirrored twin (`--mirror`, the corpus of models/pretraining) and every paraphrase
/// `--paraphrases 1 --hold-out` adds (of every split: a superset of the train split's).
fn training_captions() -> std::collections::HashSet<String> {
    use reindiffuse::synth::corpus::{caption_key, paraphrase_lines};
    use reindiffuse::synth::{generate_twin, Family};
    let hold_out: Vec<String> = HELD_OUT_LISTS
        .iter()
        .flat_map(|l| prompt_list(l).into_iter().map(|(p, _)| caption_key(&p)))
        .collect();
    (0..3000u64)
        .flat_map(|i| {
            [false, true].map(|m| {
                let mut c = generate_twin(1, i, &Family::ALL, m).captions;
                let item = i + if m { 3000 } else { 0 };
                c.extend(paraphrase_lines(1, item, &c.clone(), 1, &hold_out));
                c
            })
        })
        .flatten()
        .map(|c| c.text.to_lowercase().trim_end_matches('.').to_string())
        .collect()
}

/// No prompt of the held-out lists is a training caption.
#[test]
fn held_out_lists_are_not_training_captions() {
    let captions = training_captions();
    assert!(
        captions.len() > 10_000,
        "only {} training captions regenerated",
        captions.len()
    );
    for name in HELD_OUT_LISTS {
        for (prompt, _) in prompt_list(name) {
            assert!(
                !captions.contains(&prompt.to_lowercase()),
                "{name}: held-out prompt {prompt:?} is a training caption"
            );
        }
    }
}

/// The (prompt, seed) pairs of a held-out side list (`tests/data/NAME`) the shipped model gets
/// right, family and side, 3 seeds each (one batch of different noise), with a report.
fn side_pairs_right(name: &str) -> (usize, usize, String) {
    let list = prompt_list(name);
    assert!(
        list.len() >= 16 && list.iter().all(|(_, e)| e.check.is_some()),
        "{name}: 16+ rows, each with a check"
    );
    let ck = default_model();
    let joints = sample_each(&ck, &list);
    let (mut right, mut report) = (0, Vec::new());
    for (i, (prompt, want)) in list.iter().enumerate() {
        let mut got = Vec::new();
        for j in &joints[i * TRIES..(i + 1) * TRIES] {
            let k = kinematic_features(j.view(), ck.skeleton).unwrap();
            let c = classify(&k);
            let ok = want.is_met(c, &k);
            right += ok as usize;
            got.push(format!(
                "{}{c} turn {:.0} deg fwd {:.2} left {:.2}",
                if ok { "ok " } else { "NO " },
                k.heading_change_rad.to_degrees(),
                k.forward_m,
                k.leftward_m
            ));
        }
        report.push(format!("{prompt:?} want {want:?}: {got:?}"));
    }
    let n = list.len() * TRIES;
    let report = format!("{name}: {right} of {n} right\n{}", report.join("\n"));
    eprintln!("{report}");
    (right, n, report)
}

/// Held-out prompts of every side-bearing family, both sides: the family and the side must
/// both be right.
#[test]
fn held_out_prompts_follow_the_side_they_name() {
    let (right, n, report) = side_pairs_right("heldout_sides.tsv");
    assert!(
        right as f64 >= MIN_SIDE_PAIRS_RIGHT * n as f64,
        "{right} of {n} (prompt, seed) pairs right:\n{report}"
    );
}

/// The same over `heldout_sides_blind.tsv`, written by someone who saw neither the corpus, its
/// caption grammar nor the model (its header says so): the vocabulary test no grammar was
/// tuned to.
#[test]
fn blind_prompts_follow_the_side_they_name() {
    let (right, n, report) = side_pairs_right("heldout_sides_blind.tsv");
    assert!(
        right as f64 >= MIN_BLIND_PAIRS_RIGHT * n as f64,
        "{right} of {n} (prompt, seed) pairs right:\n{report}"
    );
}

#[test]
fn held_out_paraphrases_give_the_right_kind_of_motion() {
    let ck = default_model();
    let list = prompt_list("paraphrases.tsv");
    assert!(list.len() >= 3, "paraphrase list too short");
    let joints = sample_each(&ck, &list);
    let mut report = Vec::new();
    let mut right_prompts = 0;
    for (k, (prompt, want)) in list.iter().enumerate() {
        let feats: Vec<_> = joints[k * TRIES..(k + 1) * TRIES]
            .iter()
            .map(|j| kinematic_features(j.view(), ck.skeleton).unwrap())
            .collect();
        let got: Vec<_> = feats.iter().map(classify).collect();
        let right = got.iter().filter(|g| g.family() == want.family).count();
        let names: Vec<String> = got.iter().map(|g| g.to_string()).collect();
        report.push(format!("{prompt:?}: want {}, got {names:?}", want.family));
        if 2 * right > TRIES {
            right_prompts += 1;
        } else {
            report.push(format!("    features: {feats:?}"));
        }
    }
    eprintln!("{}", report.join("\n"));
    assert!(
        right_prompts == list.len(),
        "only {right_prompts} of {} paraphrases gave the right kind of motion:\n{}",
        list.len(),
        report.join("\n")
    );
}

#[test]
fn default_model_motions_are_physically_sane() {
    let ck = default_model();
    let texts = ["a person walks forward", "someone jumps in place"];
    let lengths = [80, 80];
    let joints = ck
        .sample_joints(&texts, &lengths, 1, 50, ck.guidance(None))
        .unwrap();
    for (t, j) in texts.iter().zip(&joints) {
        assert!(j.iter().all(|v| v.is_finite()), "{t}: non-finite joints");
        let m = physical_metrics(j.view(), ck.skeleton);
        // Loose bounds: a broken model (wrong Mean/Std, untrained weights) is metres off.
        assert!(m.penetrate_m < 2.0 && m.float_m < 10.0, "{t}: {m:?}");
        let height = j
            .slice(ndarray::s![.., 15, 1])
            .iter()
            .copied()
            .fold(f32::MIN, f32::max);
        assert!((1.2..2.2).contains(&height), "{t}: head at {height} m");
    }
}

fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::{Digest, Sha256};
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// The shipped files are the ones its fingerprint names (`models/default/reproduce.sha256`, the
/// digests of the run `scripts/train-default-model.sh` installed them from; a rerun is checked
/// against it with `AGAINST=... scripts/check-reproducible.sh`): a model copied in by hand, or a
/// fingerprint left from another run, fails here instead of in a 4-hour rerun.
#[test]
fn shipped_files_are_the_ones_their_fingerprint_names() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let fingerprint = std::fs::read_to_string(root.join("models/default/reproduce.sha256"))
        .expect("models/default/reproduce.sha256");
    let digest_of = |run_path: &str| -> String {
        fingerprint
            .lines()
            .filter_map(|l| l.split_once("  "))
            .find(|(_, p)| *p == run_path)
            .map(|(d, _)| d.to_string())
            .unwrap_or_else(|| panic!("reproduce.sha256 names no {run_path}"))
    };
    for (run_dir, shipped_dir) in [
        ("finetuned", "models/default"),
        ("pretrained", "models/default/pretrained"),
    ] {
        for file in ["model.safetensors", "Mean.npy", "Std.npy"] {
            let shipped = root.join(shipped_dir).join(file);
            let bytes =
                std::fs::read(&shipped).unwrap_or_else(|e| panic!("{}: {e}", shipped.display()));
            assert_eq!(
                sha256_hex(&bytes),
                digest_of(&format!("{run_dir}/{file}")),
                "{} is not the {run_dir}/{file} of the run reproduce.sha256 fingerprints",
                shipped.display()
            );
        }
    }
    // The steps it names are the shipped checkpoints' own.
    let steps = fingerprint
        .lines()
        .find_map(|l| l.strip_prefix("# steps: "))
        .expect("a `# steps:` line");
    let step_of = |file: &str| -> String {
        let state: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(root.join(file)).unwrap()).unwrap();
        state["step"].to_string()
    };
    for (key, file) in [
        ("PARA_STEPS", "models/default/pretrained/train_state.json"),
        ("FT_STEPS", "models/default/finetune_state.json"),
    ] {
        assert!(
            steps
                .split(' ')
                .any(|kv| kv == format!("{key}={}", step_of(file))),
            "`# steps: {steps}` does not name {file}'s step"
        );
    }
}
