//! The shipped default model (`models/default`): it loads, and paraphrases it never saw in
//! training (`tests/data/paraphrases.tsv`) give motions of the right kind, judged by the
//! model-free kinematic classifier (`eval::kinematic`), sampled as users sample it: with the
//! model's own guidance scale (`guidance_param` in config.json). The family is checked, not the
//! side: the small model does not follow "left" / "right" (models/README.md, known limits).
use reindiffuse::eval::kinematic::{classify, kinematic_features};
use reindiffuse::eval::physical::physical_metrics;
use reindiffuse::model::Checkpoint;
use std::path::Path;
use tch::Device;

const SECONDS: f64 = 4.0;
/// Motions per prompt (different seeds); a prompt is right when most of them are.
const TRIES: usize = 3;

fn default_model() -> Checkpoint {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/default");
    tch::set_num_threads(1);
    Checkpoint::load(&dir, Device::Cpu).expect("models/default loads")
}

fn paraphrases() -> Vec<(String, String)> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/paraphrases.tsv");
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| {
            let (p, c) = l.split_once('\t').expect("prompt<TAB>class");
            (p.to_string(), c.to_string())
        })
        .collect()
}

#[test]
fn held_out_paraphrases_give_the_right_kind_of_motion() {
    let ck = default_model();
    let list = paraphrases();
    assert!(list.len() >= 3, "paraphrase list too short");
    let frames = (SECONDS * ck.skeleton.fps as f64).round() as usize;
    let texts: Vec<&str> = list.iter().flat_map(|(p, _)| std::iter::repeat_n(p.as_str(), TRIES)).collect();
    let lengths = vec![frames; texts.len()];
    let joints = ck.sample_joints(&texts, &lengths, 7, 50, ck.guidance(None)).unwrap();
    let mut report = Vec::new();
    let mut right_prompts = 0;
    for (k, (prompt, want)) in list.iter().enumerate() {
        let feats: Vec<_> = joints[k * TRIES..(k + 1) * TRIES]
            .iter()
            .map(|j| kinematic_features(j.view(), ck.skeleton).unwrap())
            .collect();
        let got: Vec<_> = feats.iter().map(classify).collect();
        let right = got.iter().filter(|g| g.family() == want.as_str()).count();
        let names: Vec<String> = got.iter().map(|g| g.to_string()).collect();
        report.push(format!("{prompt:?}: want {want}, got {names:?}"));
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
    let joints = ck.sample_joints(&texts, &lengths, 1, 50, ck.guidance(None)).unwrap();
    for (t, j) in texts.iter().zip(&joints) {
        assert!(j.iter().all(|v| v.is_finite()), "{t}: non-finite joints");
        let m = physical_metrics(j.view(), ck.skeleton);
        // Loose bounds: a broken model (wrong Mean/Std, untrained weights) is metres off.
        assert!(m.penetrate_m < 2.0 && m.float_m < 10.0, "{t}: {m:?}");
        let height = j.slice(ndarray::s![.., 15, 1]).iter().copied().fold(f32::MIN, f32::max);
        assert!((1.2..2.2).contains(&height), "{t}: head at {height} m");
    }
}
