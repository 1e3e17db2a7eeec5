//! Calibrates the prompt coverage score (`eval::coverage`): the in-family held-out prompts of
//! `tests/data` (paraphrases.tsv, heldout_sides.tsv, heldout_sides_blind.tsv, and
//! heldout_added.tsv for a model trained on the added families) against the
//! out-of-family ones (out_of_family.txt), TRIES samples each (one batch, seed 7, 4 s, the
//! model's guidance, as tests/default_model.rs samples). Prints each prompt's nearest caption,
//! the family it reads as and what the classifier found, the fraction flagged on each side, and
//! the fractions a range of cosine thresholds would flag (text alone).
//! `cargo run --release --example coverage_calibration -- models/default 3`
use reindiffuse::eval::coverage::{CaptionIndex, Coverage, MIN_NEAREST_COSINE};
use reindiffuse::eval::kinematic::{classify, kinematic_features, read_prompt_list};
use reindiffuse::model::Checkpoint;
use std::path::Path;

const IN_FAMILY: [&str; 3] = [
    "tests/data/paraphrases.tsv",
    "tests/data/heldout_sides.tsv",
    "tests/data/heldout_sides_blind.tsv",
];
/// The held-out prompts of the families robot users asked for (`synth --families extended`).
const ADDED: &str = "tests/data/heldout_added.tsv";
const OUT_OF_FAMILY: &str = "tests/data/out_of_family.txt";

fn main() -> anyhow::Result<()> {
    let a: Vec<String> = std::env::args().collect();
    anyhow::ensure!(a.len() == 3, "usage: coverage_calibration CKPT TRIES");
    tch::set_num_threads(1);
    let dir = Path::new(&a[1]);
    let ck = Checkpoint::load(dir, tch::Device::Cpu)?;
    let index = CaptionIndex::load_beside(dir)?
        .ok_or_else(|| anyhow::anyhow!("{} has no caption index", dir.display()))?;
    let tries: usize = a[2].parse()?;
    let mut prompts: Vec<(String, bool)> = Vec::new();
    // The added families' held-out prompts are in-family for a model trained on them.
    let mut in_family = IN_FAMILY.to_vec();
    if reindiffuse::synth::Family::ADDED
        .iter()
        .all(|f| index.meta.kinematic.contains_key(f.name()))
    {
        in_family.push(ADDED);
    }
    for l in in_family {
        prompts.extend(read_prompt_list(l)?.into_iter().map(|(p, _)| (p, true)));
    }
    prompts.extend(
        reindiffuse::eval::coverage::read_prompt_lines(OUT_OF_FAMILY)?
            .into_iter()
            .map(|p| (p, false)),
    );
    let texts: Vec<&str> = prompts
        .iter()
        .flat_map(|(p, _)| std::iter::repeat_n(p.as_str(), tries))
        .collect();
    let frames = (4.0 * ck.skeleton.fps).round() as usize;
    let joints = ck.sample_joints(&texts, &vec![frames; texts.len()], 7, 50, ck.guidance(None))?;
    let mut rows: Vec<(Coverage, bool)> = Vec::new();
    for (k, (p, inside)) in prompts.iter().enumerate() {
        let classes = joints[k * tries..(k + 1) * tries]
            .iter()
            .map(|j| Ok(classify(&kinematic_features(j.view(), ck.skeleton)?)))
            .collect::<anyhow::Result<Vec<_>>>()?;
        let c = index.prompt_coverage(&ck.text, p)?.with_motions(&classes);
        println!(
            "{} {} {:.3} {:<14} {:?} -> {:?} [{}] {}",
            if *inside { "IN " } else { "OUT" },
            if c.covered { "covered" } else { "FLAGGED" },
            c.nearest_cosine,
            c.family,
            p,
            c.nearest[0].text,
            c.classified.join(", "),
            c.reason
        );
        rows.push((c, *inside));
    }
    let rate = |inside: bool, flagged: &dyn Fn(&Coverage) -> bool| {
        let side: Vec<_> = rows.iter().filter(|(_, i)| *i == inside).collect();
        let n = side.iter().filter(|(c, _)| flagged(c)).count();
        (n, side.len())
    };
    println!("threshold (text alone): in-family flagged, out-of-family flagged");
    for t in (50..=90).step_by(2).map(|t| t as f32 / 100.0) {
        let (i, ni) = rate(true, &|c| c.nearest_cosine < t);
        let (o, no) = rate(false, &|c| c.nearest_cosine < t);
        println!("  {t:.2}: {i} of {ni}, {o} of {no}");
    }
    let (i, ni) = rate(true, &|c| !c.covered);
    let (o, no) = rate(false, &|c| !c.covered);
    println!(
        "flagged at {MIN_NEAREST_COSINE:.2} with the motion check: in-family {i} of {ni} ({:.0} %), \
         out-of-family {o} of {no} ({:.0} %)",
        100.0 * i as f64 / ni as f64,
        100.0 * o as f64 / no as f64
    );
    Ok(())
}
