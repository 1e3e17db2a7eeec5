//! Locomotion speed of generated motions against the real test-split motions of the same
//! captions, per classifier-free guidance scale: CFG's extrapolation `u + s (c - u)` acts on the
//! root-velocity channels directly, so a scale above 1 can overshoot the commanded speed.
//! `cargo run --release --example guidance_speed -- CKPT CORPUS 1.0,1.5,2.0,2.5`
use reindiffuse::eval::kinematic::kinematic_features;
use reindiffuse::model::Checkpoint;
use reindiffuse::motion::dataset::read_captions;
use reindiffuse::motion::io::read_motion;
use std::path::Path;

/// Caption patterns of each locomotion group (single-segment captions only).
const GROUPS: &[(&str, &[&str])] = &[
    (
        "walk",
        &[
            "walks forward",
            "walks straight ahead",
            "is walking forward",
        ],
    ),
    ("jog", &["jogs forward", "jogs straight", "is jogging"]),
    (
        "run",
        &[
            "runs forward",
            "runs straight",
            "is running forward",
            "sprints",
        ],
    ),
];

fn main() -> anyhow::Result<()> {
    let a: Vec<String> = std::env::args().collect();
    tch::set_num_threads(1);
    let ck = Checkpoint::load(&a[1], tch::Device::Cpu)?;
    let corpus = Path::new(&a[2]);
    let scales: Vec<f64> = a[3].split(',').map(|s| s.parse().unwrap()).collect();
    let names = std::fs::read_to_string(corpus.join("test.txt"))?;
    println!(
        "| group | n | real speed (m/s) | {} |",
        scales
            .iter()
            .map(|s| format!("g = {s}"))
            .collect::<Vec<_>>()
            .join(" | ")
    );
    println!("|---|---|---|{}", "---|".repeat(scales.len()));
    for (group, pats) in GROUPS {
        let (mut texts, mut lengths, mut real) = (Vec::new(), Vec::new(), Vec::new());
        for name in names.lines().filter(|l| !l.is_empty()) {
            let caps = read_captions(&corpus.join(format!("texts/{name}.txt")))?;
            let c = &caps[0];
            let t = c.text.to_lowercase();
            if c.end_s != 0.0
                || t.contains(" and ")
                || t.contains("then")
                || !pats.iter().any(|p| t.contains(p))
            {
                continue;
            }
            let j =
                read_motion(corpus.join(format!("new_joints/{name}.npy")))?.into_joints(None)?;
            real.push(kinematic_features(j.view(), ck.skeleton)?.mean_speed_m_s as f64);
            lengths.push(j.dim().0.min(196));
            texts.push(c.text.clone());
        }
        let refs: Vec<&str> = texts.iter().map(|s| s.as_str()).collect();
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
        let mut cells = Vec::new();
        for &g in &scales {
            let gen = ck.sample_joints(&refs, &lengths, 3, 50, g)?;
            let s: Vec<f64> = gen
                .iter()
                .map(|j| {
                    kinematic_features(j.view(), ck.skeleton)
                        .unwrap()
                        .mean_speed_m_s as f64
                })
                .collect();
            cells.push(format!("{:.2}", mean(&s)));
        }
        println!(
            "| {group} | {} | {:.2} | {} |",
            texts.len(),
            mean(&real),
            cells.join(" | ")
        );
    }
    Ok(())
}
