//! Where a model's foot skating and floating come from: samples the first caption of N test-split
//! motions of a synthetic corpus (their own lengths, seed 7, 50 steps, guidance `$G` or the
//! model's), finds the skating transitions exactly as `eval::physical` counts them and breaks them
//! down by corpus family (`manifest.json`), by the foot (stance: the lower toe of the frame;
//! swing: the other), by the toe's height and by its speed; then the float metric by family, by
//! the height of the floating frame's lowest joint and by the length of the airborne stretch it
//! is part of. Tells a reward which sliding and floating to target. CKPT `data` reads the corpus
//! motions themselves (the reference). `$STEPS` sets the denoising steps (50), `$FAMILIES`
//! (comma-separated) keeps only those families, `$SECONDS` samples every caption at that length
//! (4: the node's default goal) instead of its motion's, `$REPS` samples each caption that many
//! times (seeds 7, 8, ...). Per family it also prints the share of frames airborne (lowest joint
//! above [`AIRBORNE_M`]) and the float per frame, which compare motions of different lengths.
//! `cargo run --release --example skate_breakdown -- CKPT CORPUS [N]`
use reindiffuse::eval::physical::{skating_transitions, CONTACT_HEIGHT_M, FLOAT_HEIGHT_M};
use reindiffuse::model::Checkpoint;
use reindiffuse::motion::dataset::{Dataset, Split};
use reindiffuse::motion::recover::recover_from_ric_array;
use reindiffuse::motion::skeleton::T2M;
use std::collections::BTreeMap;

/// Toe-height bins (upper edges, metres) of a skating transition (the higher of its two frames).
const HEIGHT_BINS_M: [f64; 5] = [0.01, 0.02, 0.03, 0.04, CONTACT_HEIGHT_M];
/// Speed bins (upper edges, m/s).
const SPEED_BINS_M_S: [f64; 4] = [0.75, 1.0, 1.5, f64::INFINITY];
/// Bins (upper edges, metres) of a floating frame's lowest-joint height.
const FLOAT_BINS_M: [f64; 5] = [0.075, 0.10, 0.15, 0.25, f64::INFINITY];
/// Bins (upper edges, frames) of the airborne stretch a floating frame belongs to.
const STRETCH_BINS: [f64; 5] = [2.0, 4.0, 7.0, 12.0, f64::INFINITY];
/// A frame is airborne when its lowest joint is above this: the 1 cm snap tolerance of a joint
/// resting on the ground (docs/results.md "Runs float").
const AIRBORNE_M: f64 = 0.01;

/// The float metric of one corpus family's motions.
#[derive(Default)]
struct FamilyFloat {
    motions: usize,
    float_m: f64,
    /// Sum over motions of each motion's highest lowest-joint height.
    peak_sum_m: f64,
    /// Longest airborne stretch (frames above the float height).
    longest_frames: usize,
    /// Frames, and frames whose lowest joint is above [`AIRBORNE_M`].
    frames: usize,
    airborne_frames: usize,
}

fn bin(x: f64, edges: &[f64]) -> usize {
    edges.iter().position(|&e| x < e).unwrap_or(edges.len() - 1)
}

// Over 120 lines: an analysis script, one table after another over the same motions.
fn main() -> anyhow::Result<()> {
    let a: Vec<String> = std::env::args().collect();
    anyhow::ensure!(a.len() >= 3, "usage: skate_breakdown CKPT CORPUS [N]");
    tch::set_num_threads(1);
    let ck = match a[1].as_str() {
        "data" => None,
        dir => Some(Checkpoint::load(dir, tch::Device::Cpu)?),
    };
    let n: usize = a.get(3).map(|s| s.parse()).transpose()?.unwrap_or(150);
    let skel = ck.as_ref().map_or(&T2M, |c| c.skeleton);
    let data = Dataset::open(&a[2], Split::Test, skel)?;
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(format!("{}/manifest.json", a[2]))?)?;
    let family = |name: &str| {
        let stem = name.split('#').next().unwrap_or(name);
        manifest["families"][stem]
            .as_str()
            .unwrap_or("?")
            .to_string()
    };
    let families: Option<Vec<String>> = std::env::var("FAMILIES")
        .ok()
        .map(|f| f.split(',').map(str::to_string).collect());
    let samples: Vec<_> = data
        .samples
        .iter()
        .filter(|s| {
            families
                .as_ref()
                .is_none_or(|f| f.contains(&family(&s.name)))
        })
        .take(n)
        .collect();
    let steps: usize = std::env::var("STEPS")
        .ok()
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(50);
    let env_parse = |k: &str| std::env::var(k).ok().map(|v| v.parse::<f64>()).transpose();
    let seconds = env_parse("SECONDS")?;
    let reps = env_parse("REPS")?.map_or(1, |r| r.max(1.0) as usize);
    let (joints, source) = match &ck {
        Some(ck) => {
            let texts: Vec<&str> = samples
                .iter()
                .map(|s| s.captions[0].text.as_str())
                .collect();
            let lengths: Vec<usize> = samples
                .iter()
                .map(|s| seconds.map_or(s.len(), |x| (x * skel.fps as f64).round() as usize))
                .collect();
            let guidance = ck.guidance(std::env::var("G").ok().map(|g| g.parse()).transpose()?);
            let mut j = Vec::new();
            for r in 0..reps {
                j.extend(ck.sample_joints(&texts, &lengths, 7 + r as u64, steps, guidance)?);
            }
            let len = seconds.map_or("their motions' lengths".into(), |x| format!("{x} s"));
            (
                j,
                format!("guidance {guidance}, {steps} steps, {len}, {reps} seed(s) each"),
            )
        }
        None => {
            let j = samples
                .iter()
                .map(|s| recover_from_ric_array(s.features(), skel))
                .collect();
            (j, "corpus motions".to_string())
        }
    };

    // family -> (transitions, skating transitions)
    let mut by_family: BTreeMap<String, (usize, usize)> = BTreeMap::new();
    let mut height = [[0usize; HEIGHT_BINS_M.len()]; 2]; // [stance, swing][bin]
    let mut speed = [[0usize; SPEED_BINS_M_S.len()]; 2];
    let (mut total, mut skating) = (0usize, 0usize);
    // Float metres by family, by height bin and by stretch length.
    let mut float_family: BTreeMap<String, FamilyFloat> = BTreeMap::new();
    let (mut float_height, mut float_stretch) = ([0f64; 5], [0f64; 5]);
    let feet = skel.toes();
    let samples: Vec<_> = (0..joints.len() / samples.len().max(1))
        .flat_map(|_| samples.iter().copied())
        .collect();
    for (s, j) in samples.iter().zip(&joints) {
        let t = j.shape()[0];
        let p = |i: usize, f: usize, c: usize| j[[i, f, c]] as f64;
        let per_foot = skating_transitions(j.view(), skel);
        for (k, &f) in feet.iter().enumerate() {
            let other = feet[1 - k];
            for (i, _) in per_foot[k].iter().enumerate().filter(|(_, &x)| x) {
                let h = p(i, f, 1).max(p(i + 1, f, 1));
                let v = (p(i + 1, f, 0) - p(i, f, 0)).hypot(p(i + 1, f, 2) - p(i, f, 2))
                    * skel.fps as f64;
                let swing = usize::from(p(i, f, 1) > p(i, other, 1));
                height[swing][bin(h, &HEIGHT_BINS_M)] += 1;
                speed[swing][bin(v, &SPEED_BINS_M_S)] += 1;
            }
        }
        let skate = per_foot[0]
            .iter()
            .zip(&per_foot[1])
            .filter(|(l, r)| **l || **r);
        let e = by_family.entry(family(&s.name)).or_default();
        let count = skate.count();
        e.0 += t.saturating_sub(1);
        e.1 += count;
        total += t.saturating_sub(1);
        skating += count;

        let lowest: Vec<f64> = (0..t)
            .map(|i| {
                (0..j.shape()[1])
                    .map(|k| p(i, k, 1))
                    .fold(f64::INFINITY, f64::min)
            })
            .collect();
        let e = float_family.entry(family(&s.name)).or_default();
        e.motions += 1;
        e.frames += t;
        e.airborne_frames += lowest.iter().filter(|&&h| h > AIRBORNE_M).count();
        e.peak_sum_m += lowest.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let mut i = 0;
        while i < t {
            if lowest[i] <= FLOAT_HEIGHT_M {
                i += 1;
                continue;
            }
            let start = i;
            while i < t && lowest[i] > FLOAT_HEIGHT_M {
                i += 1;
            }
            e.longest_frames = e.longest_frames.max(i - start);
            let len = (i - start) as f64;
            for &h in &lowest[start..i] {
                e.float_m += h;
                float_height[bin(h, &FLOAT_BINS_M)] += h;
                float_stretch[bin(len, &STRETCH_BINS)] += h;
            }
        }
    }
    println!(
        "{} motions, {source}: skate ratio {:.3} ({skating} of {total} transitions)",
        samples.len(),
        skating as f64 / total.max(1) as f64
    );
    println!("\nby family (share of all skating transitions, family's own ratio):");
    let mut fam: Vec<_> = by_family.into_iter().collect();
    fam.sort_by_key(|(_, (_, s))| std::cmp::Reverse(*s));
    for (f, (n, s)) in fam {
        println!(
            "  {f:<16} {:5.1} %  ratio {:.3}",
            100.0 * s as f64 / skating.max(1) as f64,
            s as f64 / n.max(1) as f64
        );
    }
    let foot_rows = |name: &str, rows: &[Vec<usize>; 2], edges: &[f64]| {
        println!("\nfoot-skating transitions by {name} (upper edges {edges:?}):");
        for (k, label) in ["stance", "swing"].iter().enumerate() {
            println!(
                "  {label:<7} {:?} (sum {})",
                rows[k],
                rows[k].iter().sum::<usize>()
            );
        }
    };
    foot_rows("toe height, m", &height.map(|r| r.to_vec()), &HEIGHT_BINS_M);
    foot_rows("speed, m/s", &speed.map(|r| r.to_vec()), &SPEED_BINS_M_S);

    let motions = samples.len().max(1) as f64;
    let float_total: f64 = float_family.values().map(|e| e.float_m).sum();
    let frames: usize = float_family.values().map(|e| e.frames).sum();
    let airborne: usize = float_family.values().map(|e| e.airborne_frames).sum();
    println!(
        "\nfloat {:.3} m per motion, {:.4} m per frame, {:.1} % of frames airborne; by family \
         (share of all float, family's own m per motion, m per frame, mean peak of the lowest \
         joint m, longest stretch over the float height frames, frames airborne):",
        float_total / motions,
        float_total / frames.max(1) as f64,
        100.0 * airborne as f64 / frames.max(1) as f64
    );
    let mut fam: Vec<_> = float_family.into_iter().collect();
    fam.sort_by(|a, b| b.1.float_m.total_cmp(&a.1.float_m));
    for (f, e) in fam {
        let n = e.motions.max(1) as f64;
        println!(
            "  {f:<16} {:5.1} %  {:.3}  {:.4}/frame  peak {:.3}  longest {}  airborne {:.1} %",
            100.0 * e.float_m / float_total.max(1e-12),
            e.float_m / n,
            e.float_m / e.frames.max(1) as f64,
            e.peak_sum_m / n,
            e.longest_frames,
            100.0 * e.airborne_frames as f64 / e.frames.max(1) as f64
        );
    }
    for (name, rows, edges) in [
        ("lowest-joint height, m", float_height, FLOAT_BINS_M),
        ("airborne stretch, frames", float_stretch, STRETCH_BINS),
    ] {
        let per: Vec<String> = rows.iter().map(|m| format!("{:.3}", m / motions)).collect();
        println!(
            "float m per motion by {name} (upper edges {edges:?}): [{}]",
            per.join(", ")
        );
    }
    Ok(())
}
