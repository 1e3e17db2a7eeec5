//! A procedural, text-annotated motion corpus in HumanML3D layout.
//!
//! A small kinematic animation system on the t2m skeleton ([`rig`]: forward kinematics with
//! exact bone lengths, two-bone IK for legs and arms), stepping locomotion with planted
//! footholds and ballistic flight ([`locomotion`]), in-place actions ([`actions`]) and the
//! gestures robot users asked for ([`gestures`]), 32 motion families with parameters and caption
//! predicates ([`families`]; 19 in the default corpus, [`Family::EXTENDED`] with all), HumanML3D-format captions
//! with POS tags ([`caption`]), quality checks ([`quality`]) and the on-disk writer
//! ([`corpus`]). Everything is deterministic for a seed.
pub mod actions;
pub mod caption;
pub mod corpus;
pub mod families;
mod gesture_families;
pub mod gestures;
pub mod locomotion;
pub mod paraphrase;
pub mod quality;
pub mod rig;

use caption::CaptionLine;
pub use families::Family;
use locomotion::Start;
use ndarray::Array3;
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rig::V3;

/// Version of the generator written to `manifest.json` (bump when output changes).
pub const GENERATOR_VERSION: &str = "reindiffuse-synth 1.0";

/// One generated motion.
#[derive(Debug, Clone)]
pub struct SynthMotion {
    /// Family it was drawn from.
    pub family: Family,
    /// Joint positions `[T, 22, 3]`, metres, y up, in HumanML3D's canonical frame (floor at
    /// y = 0, root at the x/z origin in frame 0, facing +Z in frame 0).
    pub joints: Array3<f32>,
    /// Captions (whole-motion paraphrases, plus part captions with spans for sequences).
    pub captions: Vec<CaptionLine>,
}

/// Subjects and their possessives.
const SUBJECTS: &[(&str, &str)] = &[
    ("a person", "their"),
    ("a man", "his"),
    ("someone", "their"),
    ("the figure", "their"),
    ("a woman", "her"),
    ("the person", "their"),
    ("a human", "their"),
    ("the man", "his"),
];

fn sentence(rng: &mut impl Rng, pred: &str) -> String {
    let (subj, pos) = SUBJECTS[rng.random_range(0..SUBJECTS.len())];
    let body = pred.replace("{pos}", pos);
    let s = format!("{subj} {body}.");
    let mut c = s.chars();
    match c.next() {
        Some(f) => f.to_uppercase().collect::<String>() + c.as_str(),
        None => s,
    }
}

/// The seed of motion `index` of a corpus with `seed` (SplitMix64 of both).
pub fn motion_seed(seed: u64, index: u64) -> u64 {
    let mut z = seed
        ^ index
            .wrapping_mul(0x9E37_79B9_7F4A_7C15)
            .wrapping_add(0x632B_E59B_D9B4_E019);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Generate motion `index` of a corpus: the family is drawn from `families` (uniformly), then
/// its parameters; the same `(seed, index, families)` always gives the same motion.
pub fn generate(seed: u64, index: u64, families: &[Family]) -> SynthMotion {
    generate_twin(seed, index, families, false)
}

/// [`generate`], or with `mirror` its mirrored twin: the same draws with every left/right
/// choice swapped (the wave of the other hand, the turn the other way; captions say so).
/// Generated rather than reflected: reflecting the joints would put the left leg's pose on the
/// right leg's bones (t2m's legs differ by 1 cm), lifting or sinking the planted feet.
pub fn generate_twin(seed: u64, index: u64, families: &[Family], mirror: bool) -> SynthMotion {
    let mut rng = rand::rngs::StdRng::seed_from_u64(motion_seed(seed, index));
    let family = families[rng.random_range(0..families.len())];
    generate_family_mirrored(family, &mut rng, mirror)
}

/// Generate one motion of `family` with `rng`.
pub fn generate_family(family: Family, rng: &mut impl Rng) -> SynthMotion {
    generate_family_mirrored(family, rng, false)
}

/// [`generate_family`] with every left/right choice swapped when `mirror`.
pub fn generate_family_mirrored(family: Family, rng: &mut impl Rng, mirror: bool) -> SynthMotion {
    let start = Start::neutral(
        V3::zeros(),
        rng.random_range(-std::f64::consts::PI..std::f64::consts::PI),
        rng.random_range(0.085..0.115),
        rng.random_range(0.08..0.25),
    );
    let seg = families::build(family, &start, families::MAX_FRAMES, rng, false, mirror);
    let joints = canonical_joints(&seg.poses);
    let mut preds = seg.preds.clone();
    preds.shuffle(rng);
    let k = rng.random_range(3..=4).min(preds.len());
    let mut captions: Vec<CaptionLine> = preds[..k]
        .iter()
        .map(|p| CaptionLine {
            text: sentence(rng, p),
            start_s: 0.0,
            end_s: 0.0,
        })
        .collect();
    for (from, to, p) in &seg.parts {
        // HumanML3D only uses spans of at least 2 s (40 frames).
        if to - from >= 40 {
            captions.push(CaptionLine {
                text: sentence(rng, p),
                start_s: *from as f64 / families::FPS,
                end_s: *to as f64 / families::FPS,
            });
        }
    }
    SynthMotion {
        family,
        joints,
        captions,
    }
}

/// One motion of `family`, `frames` long (at most [`families::MAX_FRAMES`]), from a neutral
/// stance, in HumanML3D's canonical frame (facing +Z): the corpus's motion without captions, as
/// the node's stand-in source serves it. A family whose motion ends earlier holds its last pose.
pub fn family_motion(family: Family, frames: usize, rng: &mut impl Rng) -> Array3<f32> {
    let start = Start::neutral(V3::zeros(), 0.0, 0.1, 0.15);
    let seg = families::build(family, &start, frames, rng, false, false);
    let joints = canonical_joints(&seg.poses);
    let have = joints.shape()[0];
    Array3::from_shape_fn((frames, joints.shape()[1], 3), |(t, j, a)| {
        joints[[t.min(have - 1), j, a]]
    })
}

/// Solve every pose and move the result into HumanML3D's canonical frame (what
/// `process_file` does after `uniform_skeleton`: floor to y = 0, frame-0 root to the x/z
/// origin, frame-0 facing from hips and shoulders to +Z). Being canonical already, the joints
/// survive joints -> features -> joints unchanged.
pub fn canonical_joints(poses: &[rig::Pose]) -> Array3<f32> {
    let sk = &crate::motion::skeleton::T2M;
    let solved: Vec<[V3; 22]> = poses.iter().map(|p| p.solve()).collect();
    let floor = solved
        .iter()
        .flat_map(|f| f.iter().map(|p| p.y))
        .fold(f64::INFINITY, f64::min);
    let f0 = &solved[0];
    let [r_hip, l_hip, r_sh, l_sh] = sk.face_joints;
    let across = (f0[r_hip] - f0[l_hip]) + (f0[r_sh] - f0[l_sh]);
    let forward = V3::y().cross(&across);
    let heading = forward.x.atan2(forward.z);
    let rot = rig::ry(-heading);
    let origin = V3::new(f0[0].x, floor, f0[0].z);
    let mut out = Array3::<f32>::zeros((solved.len(), 22, 3));
    for (t, frame) in solved.iter().enumerate() {
        for (jn, p) in frame.iter().enumerate() {
            let q = rot * (p - origin);
            let y = if q.y.abs() < 1e-7 { 0.0 } else { q.y };
            out[[t, jn, 0]] = q.x as f32;
            out[[t, jn, 1]] = y as f32;
            out[[t, jn, 2]] = q.z as f32;
        }
    }
    out
}
