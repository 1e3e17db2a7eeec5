//! Where a model's foot skating comes from: samples the first caption of N test-split motions of a
//! synthetic corpus (their own lengths, seed 7, 50 steps, guidance `$G` or the model's), finds
//! the skating transitions exactly as `eval::physical` counts them, and breaks them down by
//! corpus family (`manifest.json`), by the foot (stance: the lower toe of the frame; swing: the
//! other), by the toe's height and by its speed. Tells a reward which sliding to target.
//! `$STEPS` sets the denoising steps (50), `$FAMILIES` (comma-separated) keeps only those families.
//! `cargo run --release --example skate_breakdown -- CKPT CORPUS [N]`
use reindiffuse::eval::physical::{
    uniform_filter1d_constant, CONTACT_HEIGHT_M, SKATE_SPEED_M_S, SKATE_WINDOW_FRAMES,
};
use reindiffuse::model::Checkpoint;
use reindiffuse::motion::dataset::{Dataset, Split};
use std::collections::BTreeMap;

/// Toe-height bins (upper edges, metres) of a skating transition (the higher of its two frames).
const HEIGHT_BINS_M: [f64; 5] = [0.01, 0.02, 0.03, 0.04, CONTACT_HEIGHT_M];
/// Speed bins (upper edges, m/s).
const SPEED_BINS_M_S: [f64; 4] = [0.75, 1.0, 1.5, f64::INFINITY];

fn bin(x: f64, edges: &[f64]) -> usize {
    edges.iter().position(|&e| x < e).unwrap_or(edges.len() - 1)
}

fn main() -> anyhow::Result<()> {
    let a: Vec<String> = std::env::args().collect();
    anyhow::ensure!(a.len() >= 3, "usage: skate_breakdown CKPT CORPUS [N]");
    tch::set_num_threads(1);
    let ck = Checkpoint::load(&a[1], tch::Device::Cpu)?;
    let n: usize = a.get(3).map(|s| s.parse()).transpose()?.unwrap_or(150);
    let skel = ck.skeleton;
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
    let texts: Vec<&str> = samples
        .iter()
        .map(|s| s.captions[0].text.as_str())
        .collect();
    let lengths: Vec<usize> = samples.iter().map(|s| s.len()).collect();
    let guidance = ck.guidance(std::env::var("G").ok().map(|g| g.parse()).transpose()?);
    let joints = ck.sample_joints(&texts, &lengths, 7, steps, guidance)?;

    let feet = [skel.left_foot[1], skel.right_foot[1]];
    // family -> (transitions, skating transitions)
    let mut by_family: BTreeMap<String, (usize, usize)> = BTreeMap::new();
    let mut height = [[0usize; HEIGHT_BINS_M.len()]; 2]; // [stance, swing][bin]
    let mut speed = [[0usize; SPEED_BINS_M_S.len()]; 2];
    let (mut total, mut skating) = (0usize, 0usize);
    for (s, j) in samples.iter().zip(&joints) {
        let t = j.shape()[0];
        let p = |i: usize, f: usize, c: usize| j[[i, f, c]] as f64;
        let mut skate = vec![false; t.saturating_sub(1)];
        for (k, &f) in feet.iter().enumerate() {
            let other = feet[1 - k];
            let v: Vec<f64> = (1..t)
                .map(|i| {
                    (p(i, f, 0) - p(i - 1, f, 0)).hypot(p(i, f, 2) - p(i - 1, f, 2))
                        * skel.fps as f64
                })
                .collect();
            let avg = uniform_filter1d_constant(&v, SKATE_WINDOW_FRAMES);
            for i in 0..t.saturating_sub(1) {
                let h = p(i, f, 1).max(p(i + 1, f, 1));
                if h < CONTACT_HEIGHT_M && v[i] > SKATE_SPEED_M_S && avg[i] > SKATE_SPEED_M_S {
                    skate[i] = true;
                    let swing = usize::from(p(i, f, 1) > p(i, other, 1));
                    height[swing][bin(h, &HEIGHT_BINS_M)] += 1;
                    speed[swing][bin(v[i], &SPEED_BINS_M_S)] += 1;
                }
            }
        }
        let e = by_family.entry(family(&s.name)).or_default();
        e.0 += skate.len();
        e.1 += skate.iter().filter(|&&x| x).count();
        total += skate.len();
        skating += skate.iter().filter(|&&x| x).count();
    }
    println!(
        "{} motions, guidance {guidance}, {steps} steps: skate ratio {:.3} ({skating} of {total} transitions)",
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
    Ok(())
}
