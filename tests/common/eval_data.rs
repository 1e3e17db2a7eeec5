//! A tiny HumanML3D-layout dataset for the evaluation tests: 6 captioned classes (walk / jump /
//! spin x slowly / quickly), each a distinct pattern in the 263-d features plus noise.
use ndarray::{Array1, Array2};
use rand::{rngs::StdRng, Rng, SeedableRng};
use reindiffuse::motion::io::write_npy;
use std::path::Path;

pub const FAMILIES: [(&str, &str, &str); 3] = [
    ("walks", "walk", "walking"),
    ("jumps", "jump", "jumping"),
    ("spins", "spin", "spinning"),
];
pub const SPEEDS: [(&str, f32); 2] = [("slowly", 0.04), ("quickly", 0.16)];

/// Writes the dataset: `per_split` motions per class in train/val/test.
pub fn build(root: &Path, train: usize, val: usize, test: usize, seed: u64) {
    let mut rng = StdRng::seed_from_u64(seed);
    for d in ["new_joint_vecs", "texts"] {
        std::fs::create_dir_all(root.join(d)).unwrap();
    }
    let f = 263;
    write_npy(root.join("Mean.npy"), &Array1::<f32>::zeros(f).into_dyn()).unwrap();
    write_npy(root.join("Std.npy"), &Array1::<f32>::ones(f).into_dyn()).unwrap();
    let mut lists = [String::new(), String::new(), String::new()];
    let mut n = 0;
    for (fi, (verb3, lemma, ing)) in FAMILIES.iter().enumerate() {
        for (si, (speed, freq)) in SPEEDS.iter().enumerate() {
            for (split, count) in [train, val, test].into_iter().enumerate() {
                for _ in 0..count {
                    let name = format!("{n:06}");
                    n += 1;
                    let t = rng.random_range(44..100);
                    // 6.28, not TAU: the fixture (and the thresholds tested on it) is this draw.
                    #[allow(clippy::approx_constant)]
                    let phase: f32 = rng.random_range(0.0..6.28);
                    let m = Array2::from_shape_fn((t, f), |(i, c)| {
                        let noise = rng.random_range(-0.3f32..0.3);
                        let block = c / 40;
                        let signal = if block == fi {
                            (std::f32::consts::TAU * freq * i as f32 + phase + c as f32 * 0.1).sin()
                        } else if block == 3 + si {
                            0.5
                        } else {
                            0.0
                        };
                        signal + noise
                    });
                    write_npy(
                        root.join("new_joint_vecs").join(format!("{name}.npy")),
                        &m.into_dyn(),
                    )
                    .unwrap();
                    let caps = format!(
                        "a person {verb3} {speed}#a/DET person/NOUN {lemma}/VERB {speed}/ADV#0.0#0.0\n\
                         someone is {ing} {speed}#someone/PRON be/AUX {lemma}/VERB {speed}/ADV#0.0#0.0\n"
                    );
                    std::fs::write(root.join("texts").join(format!("{name}.txt")), caps).unwrap();
                    lists[split].push_str(&name);
                    lists[split].push('\n');
                }
            }
        }
    }
    for (file, list) in ["train.txt", "val.txt", "test.txt"].iter().zip(&lists) {
        std::fs::write(root.join(file), list).unwrap();
    }
}
