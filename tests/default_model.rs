//! The shipped default model (`models/default`): it loads, and paraphrases it never saw in
//! training (`tests/data/paraphrases.tsv`) give motions of the right kind, judged by the
//! model-free kinematic classifier (`eval::kinematic`), sampled as users sample it: with the
//! model's own guidance scale (`guidance_param` in config.json). `tests/data/heldout_sides.tsv`
//! adds the side: wave / kick / punch with either hand or leg, turns, side steps and circles both
//! ways, walking backwards. `tests/data/heldout_added.tsv` is for the default retrained on the
//! families robot users asked for (issue 35): skipped until models/default knows them.
use reindiffuse::eval::kinematic::{classify, kinematic_features, read_prompt_list, Expectation};
use reindiffuse::eval::physical::physical_metrics;
use reindiffuse::model::Checkpoint;
use reindiffuse::synth::corpus::{HoldOut, HoldOutMatch};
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

/// The held-out list of the families robot users asked for (issue 35), for the retrained
/// default (scripts/train-default-model.sh with `FAMILIES=extended` holds it out too): the
/// shipped default has not seen those families, so [`added_families_follow_their_prompts`]
/// skips it until models/default/captions.json names them.
const ADDED_LIST: &str = "heldout_added.tsv";

/// People's own wording for every family and side of the extended corpus, written blind: the
/// final test list of a default retrained on it (held out of its corpus like [`ADDED_LIST`]).
const PEOPLE_LIST: &str = "heldout_people.tsv";

/// The prompts of every held-out list.
fn held_out_prompts() -> Vec<(&'static str, String)> {
    lists_prompts(&HELD_OUT_LISTS)
}

/// The prompts of the lists `lists`, each with its list.
fn lists_prompts(lists: &[&'static str]) -> Vec<(&'static str, String)> {
    lists
        .iter()
        .flat_map(|l| prompt_list(l).into_iter().map(move |(p, _)| (*l, p)))
        .collect()
}

/// The captions of the corpus the default model is trained on, `synth --count 3000 --seed 1`
/// (scripts/train-default-model.sh), regenerated with every mirrored twin (`--mirror`, the
/// corpus of models/pretraining): the generator's own, and every paraphrase `--paraphrases 1
/// --hold-out` adds under `matching` (of every split: a superset of the train split's).
fn training_captions(matching: HoldOutMatch) -> (Vec<String>, Vec<String>) {
    use reindiffuse::synth::Family;
    corpus_captions(&Family::ALL, &held_out_prompts(), matching)
}

/// [`training_captions`] of the corpus drawn from `families` with the prompts `held_out` held
/// out.
fn corpus_captions(
    families: &[reindiffuse::synth::Family],
    held_out: &[(&str, String)],
    matching: HoldOutMatch,
) -> (Vec<String>, Vec<String>) {
    use reindiffuse::synth::corpus::paraphrase_lines;
    use reindiffuse::synth::generate_twin;
    let prompts: Vec<String> = held_out.iter().map(|(_, p)| p.clone()).collect();
    let hold_out = HoldOut::new(&prompts, matching);
    let (mut own, mut para) = (
        std::collections::BTreeSet::new(),
        std::collections::BTreeSet::new(),
    );
    for i in 0..3000u64 {
        for m in [false, true] {
            let c = generate_twin(1, i, families, m).captions;
            let item = i + if m { 3000 } else { 0 };
            para.extend(
                paraphrase_lines(1, item, &c, 1, &hold_out)
                    .into_iter()
                    .map(|c| c.text),
            );
            own.extend(c.into_iter().map(|c| c.text));
        }
    }
    (own.into_iter().collect(), para.into_iter().collect())
}

/// The (list, prompt, caption) triples where a caption of `captions` repeats a held-out prompt:
/// contains it as whole words once both are normalised by `normalise`.
fn repeats(captions: &[String], normalise: fn(&str) -> String) -> Vec<String> {
    repeats_of(&held_out_prompts(), captions, normalise)
}

/// [`repeats`] of the prompts `held_out`.
fn repeats_of(
    held_out: &[(&str, String)],
    captions: &[String],
    normalise: fn(&str) -> String,
) -> Vec<String> {
    let mut out = Vec::new();
    for (list, p) in held_out {
        let key = format!(" {} ", normalise(p));
        out.extend(
            captions
                .iter()
                .filter(|c| format!(" {} ", normalise(c)).contains(&key))
                .map(|c| format!("{list}: {p:?} repeated by {c:?}")),
        );
    }
    out
}

/// No training caption repeats a held-out prompt up to case, punctuation, subject and
/// possessives ("A guy kicks out with his left foot twice." repeats "a man kicks out with his
/// left foot"), and no paraphrase repeats one in any of the grammar's synonyms either (what
/// `synth --hold-out` drops). The generator's own captions are the grammar's starting phrases,
/// which its synonyms map the held-out prompts onto by design ("kicks out" is "kicks forward"),
/// so they are held to the first rule only. The paraphrases of the shipped default's corpus
/// (`--hold-out-match exact`) that repeat a held-out prompt are counted in the report.
#[test]
fn held_out_lists_are_not_training_captions() {
    use reindiffuse::synth::paraphrase::{normalised_caption, surface_caption};
    let (own, para) = training_captions(HoldOutMatch::Normalised);
    assert!(
        own.len() + para.len() > 10_000,
        "only {} training captions regenerated",
        own.len() + para.len()
    );
    let mut found = repeats(&own, surface_caption);
    found.extend(repeats(&para, surface_caption));
    found.extend(repeats(&para, normalised_caption));
    assert!(found.is_empty(), "{}", found.join("\n"));
    let (_, shipped) = training_captions(HoldOutMatch::Exact);
    let (surface, synonyms) = (
        repeats(&shipped, surface_caption),
        repeats(&shipped, normalised_caption),
    );
    eprintln!(
        "the shipped default's corpus (exact hold-out): {} paraphrases repeat a held-out prompt \
         up to case, punctuation, subject and possessives, {} through the synonyms too:\n{}",
        surface.len(),
        synonyms.len(),
        surface.join("\n")
    );
}

/// The retrained default's corpus (`synth --families extended`, every motion's twin, one
/// paraphrase per caption held out by every list, [`ADDED_LIST`] and [`PEOPLE_LIST`] included,
/// under the `normalised` rule the train script uses with `FAMILIES=extended`): no caption
/// repeats a held-out prompt up to case, punctuation, subject and possessives, no paraphrase
/// through the synonyms either, and every added family is in it.
#[test]
fn added_held_out_prompts_are_not_extended_training_captions() {
    use reindiffuse::synth::paraphrase::{normalised_caption, surface_caption};
    use reindiffuse::synth::Family;
    let mut lists = HELD_OUT_LISTS.to_vec();
    lists.extend([ADDED_LIST, PEOPLE_LIST]);
    let held_out = lists_prompts(&lists);
    let added: Vec<_> = held_out.iter().filter(|(l, _)| *l == ADDED_LIST).collect();
    assert!(added.len() >= 26, "{ADDED_LIST}: {} prompts", added.len());
    let (own, para) = corpus_captions(&Family::EXTENDED, &held_out, HoldOutMatch::Normalised);
    let mut found = repeats_of(&held_out, &own, surface_caption);
    found.extend(repeats_of(&held_out, &para, surface_caption));
    found.extend(repeats_of(&held_out, &para, normalised_caption));
    assert!(found.is_empty(), "{}", found.join("\n"));
    // Every added family and each of its classifier classes has prompts in the list.
    let classes: std::collections::BTreeSet<String> = prompt_list(ADDED_LIST)
        .into_iter()
        .map(|(_, e)| e.family)
        .collect();
    for fam in Family::ADDED {
        for c in fam.kinematic_classes() {
            assert!(classes.contains(*c), "{ADDED_LIST} has no {c} prompt");
        }
    }
}

/// Whether the shipped default was trained on the added families: its caption index
/// (models/default/captions.json, made from its training corpus) names the corpus families it
/// holds.
fn default_knows_added_families() -> bool {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/default/captions.json");
    let text = std::fs::read_to_string(&dir).expect("models/default/captions.json");
    let index: serde_json::Value = serde_json::from_str(&text).expect("captions.json parses");
    reindiffuse::synth::Family::ADDED
        .iter()
        .all(|f| index["kinematic"].get(f.name()).is_some())
}

/// Issue 35's bar for the retrained default: the held-out prompts of every added family and
/// side ([`ADDED_LIST`]) at least 90 % right, family and side, 3 seeds each. Skipped (with a
/// message) while the shipped default has not been trained on the added families.
#[test]
fn added_families_follow_their_prompts() {
    if !default_knows_added_families() {
        eprintln!(
            "skipped: models/default was not trained on the added families (its captions.json \
             names none of them); retrain with FAMILIES=extended scripts/train-default-model.sh"
        );
        return;
    }
    let (right, n, report) = side_pairs_right(ADDED_LIST);
    assert!(
        right as f64 >= 0.9 * n as f64,
        "{right} of {n} (prompt, seed) pairs right:\n{report}"
    );
}

/// The (prompt, seed) pairs of a held-out side list (`tests/data/NAME`) the shipped model gets
/// right, family and side, 3 seeds each (one batch of different noise), with a report.
fn side_pairs_right(name: &str) -> (usize, usize, String) {
    let list = prompt_list(name);
    // The added families' list has unsided families too (a bow, a clap): `-` rows.
    assert!(
        list.len() >= 16 && (name == ADDED_LIST || list.iter().all(|(_, e)| e.check.is_some())),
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

/// Prompts of the physical bounds, 4 s each, seed 1.
const PHYSICAL_PROMPTS: [&str; 4] = [
    "a person walks forward",
    "someone jumps in place",
    "a person runs forward",
    "a man walks backwards",
];
/// Penetration below the ground of every motion of [`PHYSICAL_PROMPTS`] (metres summed over
/// frames, `eval::physical`). Measured (`cargo test --test default_model -- physical
/// --nocapture`): the default's at most 0.0026 m (mean 0.0007), the pretrained model's at least
/// 0.149 m (mean 0.189; its test-split mean 0.213, models/README.md).
const MAX_PENETRATE_M: f64 = 0.02;
/// Skate ratio, mean over [`PHYSICAL_PROMPTS`]: the default's 0.089, the pretrained model's
/// 0.304.
const MAX_MEAN_SKATE_RATIO: f64 = 0.2;
/// Floating per motion, mean over [`PHYSICAL_PROMPTS`] (the jump in place floats most): a sanity
/// bound only, 1.5 x the default's 1.30 m; the pretrained model's 1.59 m passes it too, since on
/// these prompts the two float alike (on the test split 0.56 against 0.71 m).
const MAX_MEAN_FLOAT_M: f64 = 2.0;

/// What of the physical bounds the checkpoint `dir` breaks (empty: none): finite joints, the
/// head at a standing height, every motion's penetration, the mean skate ratio and float of
/// [`PHYSICAL_PROMPTS`].
fn physical_bound_failures(dir: &str) -> Vec<String> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join(dir);
    tch::set_num_threads(1);
    let ck = Checkpoint::load(&dir, Device::Cpu).expect("checkpoint loads");
    let frames = (SECONDS * ck.skeleton.fps as f64).round() as usize;
    let joints = ck
        .sample_joints(&PHYSICAL_PROMPTS, &[frames; 4], 1, 50, ck.guidance(None))
        .unwrap();
    let mut failures = Vec::new();
    let (mut pen, mut float, mut skate) = (0.0, 0.0, 0.0);
    for (t, j) in PHYSICAL_PROMPTS.iter().zip(&joints) {
        assert!(j.iter().all(|v| v.is_finite()), "{t}: non-finite joints");
        let m = physical_metrics(j.view(), ck.skeleton);
        eprintln!("{}: {t}: {m:?}", dir.display());
        pen += m.penetrate_m / joints.len() as f64;
        float += m.float_m / joints.len() as f64;
        skate += m.skate_ratio / joints.len() as f64;
        if m.penetrate_m >= MAX_PENETRATE_M {
            failures.push(format!(
                "{t}: penetration {:.4} m >= {MAX_PENETRATE_M}",
                m.penetrate_m
            ));
        }
        let height = j
            .slice(ndarray::s![.., 15, 1])
            .iter()
            .copied()
            .fold(f32::MIN, f32::max);
        if !(1.2..2.2).contains(&height) {
            failures.push(format!("{t}: head at {height} m"));
        }
    }
    eprintln!(
        "{}: mean penetrate {pen:.4} m, float {float:.4} m, skate {skate:.3}",
        dir.display()
    );
    if skate >= MAX_MEAN_SKATE_RATIO {
        failures.push(format!(
            "mean skate ratio {skate:.3} >= {MAX_MEAN_SKATE_RATIO}"
        ));
    }
    if float >= MAX_MEAN_FLOAT_M {
        failures.push(format!("mean float {float:.4} m >= {MAX_MEAN_FLOAT_M}"));
    }
    failures
}

#[test]
fn default_model_motions_are_physically_sane() {
    let f = physical_bound_failures("models/default");
    assert!(f.is_empty(), "{f:?}");
}

/// The bounds guard something: the pretrained model, before the physical fine-tuning, breaks
/// them.
#[test]
fn the_pretrained_model_breaks_the_physical_bounds() {
    let f = physical_bound_failures("models/default/pretrained");
    eprintln!("the pretrained model breaks: {f:#?}");
    assert!(
        !f.is_empty(),
        "the pretrained model passes the bounds: they guard nothing"
    );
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

/// Issue 35's bar for the prompt coverage score (`eval::coverage`, the caption index shipped in
/// models/default): out-of-family prompts (`tests/data/out_of_family.txt`) at least 90 %
/// flagged, the in-family held-out lists at most 5 %, each prompt judged on its text and on
/// [`TRIES`] samples as `sample_each` draws them
/// (`cargo run --release --example coverage_calibration -- models/default 3` prints the same).
#[test]
fn prompt_coverage_flags_out_of_family_prompts_and_keeps_the_held_out_ones() {
    use reindiffuse::eval::coverage::{read_prompt_lines, CaptionIndex};
    let ck = default_model();
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/default");
    let index = CaptionIndex::load_beside(&dir)
        .unwrap()
        .expect("models/default/captions.json");
    let outside = read_prompt_lines(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/out_of_family.txt"),
    )
    .unwrap();
    assert!(
        outside.len() >= 30,
        "{} out-of-family prompts",
        outside.len()
    );
    // The added families' held-out prompts are in-family once the default knows them.
    let mut lists = HELD_OUT_LISTS.to_vec();
    if default_knows_added_families() {
        lists.push(ADDED_LIST);
    }
    let mut list: Vec<(String, Expectation)> = lists.iter().flat_map(|l| prompt_list(l)).collect();
    let inside = list.len();
    let none = Expectation::parse("other", "-").unwrap();
    list.extend(outside.into_iter().map(|p| (p, none.clone())));
    let joints = sample_each(&ck, &list);
    let (mut flagged_in, mut flagged_out, mut report) = (0, 0, Vec::new());
    for (i, (prompt, _)) in list.iter().enumerate() {
        let classes: Vec<_> = joints[i * TRIES..(i + 1) * TRIES]
            .iter()
            .map(|j| classify(&kinematic_features(j.view(), ck.skeleton).unwrap()))
            .collect();
        let c = index
            .prompt_coverage(&ck.text, prompt)
            .unwrap()
            .with_motions(&classes);
        if !c.covered {
            if i < inside {
                flagged_in += 1;
            } else {
                flagged_out += 1;
            }
        }
        report.push(format!(
            "{} {prompt:?}: {:.3} {}",
            c.covered, c.nearest_cosine, c.reason
        ));
    }
    let n_out = list.len() - inside;
    let report = format!(
        "in-family {flagged_in} of {inside} flagged, out-of-family {flagged_out} of {n_out}\n{}",
        report.join("\n")
    );
    eprintln!("{report}");
    assert!(
        flagged_in as f64 <= 0.05 * inside as f64 && flagged_out as f64 >= 0.9 * n_out as f64,
        "{report}"
    );
}
