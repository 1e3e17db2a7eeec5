//! Writing a generated corpus in exactly the HumanML3D on-disk layout:
//! `new_joints/NAME.npy` `[T, 22, 3]`, `new_joint_vecs/NAME.npy` `[T, 263]`,
//! `texts/NAME.txt`, `train.txt` / `val.txt` / `test.txt` / `train_val.txt` / `all.txt`, `Mean.npy` / `Std.npy`
//! over the train split (HumanML3D `cal_mean_variance.ipynb` group weighting) and
//! `manifest.json`. Everything goes to a temporary sibling directory that is renamed into place
//! at the end, so a failed run leaves nothing behind.
use super::caption::CaptionLine;
use super::{generate_twin, Family, GENERATOR_VERSION};
use crate::eval::physical::{physical_metrics, PhysicalMetrics};
use crate::motion::features::FeatureLayout;
use crate::motion::io::write_npy;
use crate::motion::process::joints_to_features;
use crate::motion::skeleton::{Skeleton, T2M};
use anyhow::{bail, ensure, Context, Result};
use ndarray::{s, Array1, Array3};
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// Fractions of the corpus in train / val (the rest is test), close to HumanML3D's
/// 23384 / 1460 / 4384 motions.
pub const SPLIT_TRAIN: f64 = 0.80;
/// See [`SPLIT_TRAIN`].
pub const SPLIT_VAL: f64 = 0.05;

/// What to write.
#[derive(Debug, Clone)]
pub struct CorpusOptions {
    /// Output directory (created; must be absent or empty unless `force`).
    pub out: PathBuf,
    /// Number of motions.
    pub count: usize,
    /// Corpus seed.
    pub seed: u64,
    /// Families to draw from (uniformly).
    pub families: Vec<Family>,
    /// Replace an existing non-empty directory.
    pub force: bool,
    /// Show a progress bar.
    pub progress: bool,
    /// Also write each motion's mirrored twin as `M<name>` (HumanML3D's mirror augmentation:
    /// the other side, captions saying so) in the same split.
    pub mirror: bool,
    /// Paraphrases added per whole-motion caption of the train and val splits
    /// (`synth::paraphrase`; 0: none). Drawn from their own stream, so the motions and the
    /// generator's own captions are the same with any value; the test split keeps only the
    /// generator's captions, so an evaluator trained on it still reads them.
    pub paraphrases: usize,
    /// The held-out prompts a model trained on the corpus is tested with: no paraphrase may
    /// repeat one ([`HoldOut`]).
    pub hold_out: HoldOut,
}

/// Quality summary written to the manifest.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct QualitySummary {
    /// Mean of the physical metrics over all motions.
    pub physical_mean: PhysicalMetrics,
    /// Largest skate ratio of any motion.
    pub skate_ratio_max: f64,
    /// Total penetration over the corpus, metres.
    pub penetrate_total_m: f64,
    /// Total clip over the corpus, metres.
    pub clip_total_m: f64,
    /// Largest bone-length standard deviation over time, metres.
    pub bone_std_max_m: f64,
    /// Fastest joint, m/s.
    pub max_joint_speed_m_s: f64,
}

/// `manifest.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Manifest {
    /// Generator version.
    pub generator: String,
    /// Corpus seed.
    pub seed: u64,
    /// Number of motions.
    pub count: usize,
    /// Skeleton name (`t2m`).
    pub skeleton: String,
    /// Frames per second.
    pub fps: f32,
    /// Motions per family.
    pub family_counts: BTreeMap<String, usize>,
    /// Family of each motion, by name.
    pub families: BTreeMap<String, String>,
    /// Split sizes.
    pub splits: BTreeMap<String, usize>,
    /// Total feature frames.
    pub total_frames: usize,
    /// Quality of the corpus.
    pub quality: QualitySummary,
    /// Paraphrases per caption of the train and val splits ([`CorpusOptions::paraphrases`]).
    #[serde(default)]
    pub paraphrases: usize,
}

/// HumanML3D's Std weighting (`cal_mean_variance.ipynb`): each feature group's std replaced by
/// the group's mean std, divided by `feat_bias` for the root groups and foot contacts
/// (HumanML3D's shipped `Std.npy` uses 1; the T2M evaluator's `t2m_std.npy` 25).
pub fn group_std(std: &Array1<f32>, skel: &Skeleton, feat_bias: f32) -> Array1<f32> {
    let l = FeatureLayout::of(skel);
    let mut out = std.clone();
    for (r, bias) in [
        (l.root_rot_vel, feat_bias),
        (l.root_lin_vel, feat_bias),
        (l.root_y, feat_bias),
        (l.ric, 1.0),
        (l.rot6d, 1.0),
        (l.local_vel, 1.0),
        (l.foot_contact, feat_bias),
    ] {
        let m = std.slice(s![r.clone()]).mean().unwrap_or(0.0);
        out.slice_mut(s![r]).fill(m / bias);
    }
    out
}

/// Name of motion `i` (HumanML3D style: six digits).
pub fn motion_name(i: usize) -> String {
    format!("{i:06}")
}

/// Name of the mirrored twin of motion `i` (HumanML3D's `M` prefix).
pub fn mirrored_name(i: usize) -> String {
    format!("M{i:06}")
}

/// Removes a directory on drop unless disarmed.
struct TempDir(Option<PathBuf>);
impl Drop for TempDir {
    fn drop(&mut self) {
        if let Some(p) = self.0.take() {
            let _ = fs::remove_dir_all(p);
        }
    }
}

fn check_out(opts: &CorpusOptions) -> Result<()> {
    ensure!(opts.count > 0, "--count must be at least 1");
    ensure!(!opts.families.is_empty(), "no families selected");
    let out = &opts.out;
    if out.exists() {
        ensure!(
            out.is_dir(),
            "{} exists and is not a directory",
            out.display()
        );
        let non_empty = fs::read_dir(out)
            .with_context(|| format!("cannot read {}", out.display()))?
            .next()
            .is_some();
        if non_empty && !opts.force {
            bail!(
                "{} exists and is not empty (use --force to replace it)",
                out.display()
            );
        }
    }
    Ok(())
}

/// Creates the temporary folder a corpus is written into before it is renamed to `out`: a
/// hidden sibling of `out` (same file system) with the dataset's three sub-folders.
fn temp_dir_beside(out: &Path) -> Result<PathBuf> {
    let parent = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    fs::create_dir_all(&parent)
        .with_context(|| format!("cannot create the parent directory {}", parent.display()))?;
    let base = out
        .file_name()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or("corpus".into());
    let tmp_path = parent.join(format!(".{base}.tmp-{}", std::process::id()));
    if tmp_path.exists() {
        fs::remove_dir_all(&tmp_path).ok();
    }
    fs::create_dir(&tmp_path).with_context(|| {
        format!(
            "cannot write to {} (creating {})",
            parent.display(),
            tmp_path.display()
        )
    })?;
    for d in ["new_joints", "new_joint_vecs", "texts"] {
        if let Err(e) = fs::create_dir(tmp_path.join(d)) {
            fs::remove_dir_all(&tmp_path).ok();
            return Err(e).with_context(|| format!("cannot create {d} in {}", tmp_path.display()));
        }
    }
    Ok(tmp_path)
}

/// The split of each of `n` motions (0 train, 1 val, 2 test): a permutation seeded by `seed`,
/// cut at [`SPLIT_TRAIN`] and [`SPLIT_VAL`].
fn assign_splits(n: usize, seed: u64) -> Vec<u8> {
    let mut order: Vec<usize> = (0..n).collect();
    order.shuffle(&mut rand::rngs::StdRng::seed_from_u64(seed ^ 0x5EED_5EED));
    let n_train = ((n as f64 * SPLIT_TRAIN).round() as usize).clamp(1, n);
    let n_val = ((n as f64 * SPLIT_VAL).round() as usize).min(n - n_train);
    let mut split = vec![2u8; n];
    for (k, &i) in order.iter().enumerate() {
        split[i] = if k < n_train {
            0
        } else if k < n_train + n_val {
            1
        } else {
            2
        };
    }
    split
}

/// The corpus's progress bar over `items` motions, hidden unless `show`.
fn progress_bar(items: usize, show: bool) -> indicatif::ProgressBar {
    if !show {
        return indicatif::ProgressBar::hidden();
    }
    let b = indicatif::ProgressBar::new(items as u64);
    b.set_style(
        indicatif::ProgressStyle::with_template(
            "{spinner} synth [{bar:40}] {pos}/{len} {per_sec} eta {eta}",
        )
        .expect("a valid progress template")
        .progress_chars("=> "),
    );
    b
}

/// Writes HumanML3D's split lists (`train.txt`, `val.txt`, `test.txt`, `train_val.txt`,
/// `all.txt`) into `dir`: item `k` belongs to the split of motion `k % n` (a mirrored twin
/// shares its motion's split). Returns each list's length.
fn write_split_lists(
    dir: &Path,
    items: usize,
    split: &[u8],
    item_name: impl Fn(usize) -> String,
) -> Result<BTreeMap<String, usize>> {
    let n = split.len();
    let names = |which: Option<u8>| -> String {
        (0..items)
            .filter(|&k| match which {
                None => true,
                Some(3) => split[k % n] <= 1,
                Some(w) => split[k % n] == w,
            })
            .map(|k| item_name(k) + "\n")
            .collect()
    };
    let mut splits = BTreeMap::new();
    for (file, which) in [
        ("train", Some(0)),
        ("val", Some(1)),
        ("test", Some(2)),
        ("train_val", Some(3)),
        ("all", None),
    ] {
        let body = names(which);
        splits.insert(file.to_string(), body.lines().count());
        let p = dir.join(format!("{file}.txt"));
        fs::write(&p, body).with_context(|| format!("cannot write {}", p.display()))?;
    }
    Ok(splits)
}

/// Per-feature sums and sums of squares over frames, for the training split's Mean / Std.
struct FeatureMoments {
    sum: Vec<f64>,
    sq: Vec<f64>,
    frames: usize,
}

impl FeatureMoments {
    fn new(dim: usize) -> Self {
        FeatureMoments {
            sum: vec![0.0; dim],
            sq: vec![0.0; dim],
            frames: 0,
        }
    }

    /// The moments of one motion's features `[T, F]`.
    fn of(feats: &ndarray::Array2<f32>) -> Self {
        let mut m = FeatureMoments::new(feats.ncols());
        for row in feats.rows() {
            for (k, &x) in row.iter().enumerate() {
                m.sum[k] += x as f64;
                m.sq[k] += (x as f64) * (x as f64);
            }
        }
        m.frames = feats.nrows();
        m
    }

    fn add(&mut self, other: &FeatureMoments) {
        for k in 0..self.sum.len() {
            self.sum[k] += other.sum[k];
            self.sq[k] += other.sq[k];
        }
        self.frames += other.frames;
    }

    /// Mean and (population) standard deviation per feature, as HumanML3D's
    /// `cal_mean_variance` before its group averaging.
    fn mean_std(&self) -> (Array1<f32>, Array1<f32>) {
        let nf = self.frames.max(1) as f64;
        let mean = self.sum.iter().map(|s| (s / nf) as f32).collect();
        let std = self
            .sum
            .iter()
            .zip(&self.sq)
            .map(|(s, q)| ((q / nf - (s / nf).powi(2)).max(0.0)).sqrt() as f32)
            .collect();
        (mean, std)
    }
}

/// Generate and write a corpus; returns its manifest.
pub fn write_corpus(opts: &CorpusOptions) -> Result<Manifest> {
    check_out(opts)?;
    let out = opts.out.clone();
    let tmp_path = temp_dir_beside(&out)?;
    let mut guard = TempDir(Some(tmp_path.clone()));
    let n = opts.count;
    let split = assign_splits(n, opts.seed);

    // Item k < n is motion k; item n + k its mirrored twin (same split).
    let items = if opts.mirror { 2 * n } else { n };
    let item_name = |k: usize| {
        if k < n {
            motion_name(k)
        } else {
            mirrored_name(k - n)
        }
    };
    let bar = progress_bar(items, opts.progress);
    // libtorch threads would fight rayon's.
    tch::set_num_threads(1);
    let acc = Mutex::new(FeatureMoments::new(T2M.feature_dim()));
    let done = AtomicUsize::new(0);
    let results: Vec<Result<(Family, usize, PhysicalMetrics, super::quality::Kinematics)>> = (0
        ..items)
        .into_par_iter()
        .map(|k| -> Result<_> {
            let i = k % n;
            let m = generate_twin(opts.seed, i as u64, &opts.families, k >= n);
            let name = item_name(k);
            let feats = joints_to_features(&m.joints, &T2M)
                .with_context(|| format!("features of motion {name}"))?;
            let t = feats.nrows();
            let joints: Array3<f32> = m.joints.slice(s![..t, .., ..]).to_owned();
            let phys = physical_metrics(m.joints.view(), &T2M);
            let kin = super::quality::kinematics(m.joints.view(), &T2M);
            write_npy(
                tmp_path.join("new_joints").join(format!("{name}.npy")),
                &joints.into_dyn(),
            )?;
            write_npy(
                tmp_path.join("new_joint_vecs").join(format!("{name}.npy")),
                &feats.clone().into_dyn(),
            )?;
            let mut captions = m.captions.clone();
            if split[i] <= 1 {
                captions.extend(paraphrase_lines(
                    opts.seed,
                    k as u64,
                    &m.captions,
                    opts.paraphrases,
                    &opts.hold_out,
                ));
            }
            let text: String = captions.iter().map(|c| c.to_line() + "\n").collect();
            let tp = tmp_path.join("texts").join(format!("{name}.txt"));
            fs::write(&tp, text).with_context(|| format!("cannot write {}", tp.display()))?;
            if split[i] == 0 {
                let m = FeatureMoments::of(&feats);
                acc.lock().unwrap().add(&m);
            }
            done.fetch_add(1, Ordering::Relaxed);
            bar.inc(1);
            Ok((m.family, t, phys, kin))
        })
        .collect();
    bar.finish_and_clear();

    let mut family_counts = BTreeMap::new();
    let mut families = BTreeMap::new();
    let mut phys_all = Vec::with_capacity(items);
    let mut q = QualitySummary::default();
    let mut total_frames = 0;
    for (i, r) in results.into_iter().enumerate() {
        let (fam, t, phys, kin) = r?;
        *family_counts.entry(fam.name().to_string()).or_insert(0) += 1;
        families.insert(item_name(i), fam.name().to_string());
        q.skate_ratio_max = q.skate_ratio_max.max(phys.skate_ratio);
        q.penetrate_total_m += phys.penetrate_m;
        q.clip_total_m += phys.clip_m;
        q.bone_std_max_m = q.bone_std_max_m.max(kin.bone_std_max_m);
        q.max_joint_speed_m_s = q.max_joint_speed_m_s.max(kin.max_speed_m_s);
        phys_all.push(phys);
        total_frames += t;
    }
    q.physical_mean = PhysicalMetrics::mean(&phys_all);

    // Mean / Std over train (HumanML3D cal_mean_variance).
    let (mean, std) = acc.into_inner().unwrap().mean_std();
    let std = group_std(&std, &T2M, 1.0);
    write_npy(tmp_path.join("Mean.npy"), &mean.into_dyn())?;
    write_npy(tmp_path.join("Std.npy"), &std.into_dyn())?;

    let splits = write_split_lists(&tmp_path, items, &split, item_name)?;
    let manifest = Manifest {
        generator: GENERATOR_VERSION.into(),
        seed: opts.seed,
        count: items,
        skeleton: T2M.name.into(),
        fps: T2M.fps,
        family_counts,
        families,
        splits,
        total_frames,
        quality: q,
        paraphrases: opts.paraphrases,
    };
    let mp = tmp_path.join("manifest.json");
    let mut f = fs::File::create(&mp).with_context(|| format!("cannot write {}", mp.display()))?;
    f.write_all(serde_json::to_string_pretty(&manifest)?.as_bytes())?;
    drop(f);

    // Into place.
    if out.exists() {
        fs::remove_dir_all(&out).with_context(|| format!("cannot replace {}", out.display()))?;
    }
    fs::rename(&tmp_path, &out)
        .with_context(|| format!("cannot move {} to {}", tmp_path.display(), out.display()))?;
    guard.0 = None;
    Ok(manifest)
}

/// A sentence as exact held-out prompts are compared: lower-cased, without its final period.
pub fn caption_key(text: &str) -> String {
    text.trim().trim_end_matches('.').to_lowercase()
}

/// How a paraphrase is told to repeat a held-out prompt.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum HoldOutMatch {
    /// Through `synth::paraphrase::normalised_caption` (case, punctuation, subject,
    /// possessives, the grammar's synonyms), a paraphrase *containing* the prompt included:
    /// "A guy kicks out with his left foot twice." repeats "a man kicks out with his left foot".
    #[default]
    Normalised,
    /// The same sentence up to case and the final period ([`caption_key`]): how the shipped
    /// default's corpus was made (models/README.md "Data"), kept to regenerate it bit for bit.
    Exact,
}

/// The held-out prompts no paraphrase may repeat, with the rule that decides it.
#[derive(Debug, Clone, Default)]
pub struct HoldOut {
    /// How a repeat is told.
    pub matching: HoldOutMatch,
    /// The prompts' keys: [`caption_key`]s or normalised captions, after `matching`.
    keys: Vec<String>,
}

impl HoldOut {
    /// The prompts `prompts`, compared by `matching`.
    pub fn new<S: AsRef<str>>(prompts: &[S], matching: HoldOutMatch) -> Self {
        let keys = prompts
            .iter()
            .map(|p| match matching {
                HoldOutMatch::Exact => caption_key(p.as_ref()),
                HoldOutMatch::Normalised => super::paraphrase::normalised_caption(p.as_ref()),
            })
            .collect();
        HoldOut { matching, keys }
    }

    /// Whether `caption` repeats a held-out prompt.
    pub fn excludes(&self, caption: &str) -> bool {
        match self.matching {
            HoldOutMatch::Exact => self.keys.contains(&caption_key(caption)),
            HoldOutMatch::Normalised => {
                let c = format!(" {} ", super::paraphrase::normalised_caption(caption));
                self.keys
                    .iter()
                    .any(|k| !k.is_empty() && c.contains(&format!(" {k} ")))
            }
        }
    }
}

/// Up to `per_caption` paraphrases (`synth::paraphrase`) of each whole-motion caption of item
/// `item` of a corpus with `seed`, from a stream of their own (not the motion's), leaving out
/// any that repeats a prompt of `hold_out`.
pub fn paraphrase_lines(
    seed: u64,
    item: u64,
    captions: &[CaptionLine],
    per_caption: usize,
    hold_out: &HoldOut,
) -> Vec<CaptionLine> {
    if per_caption == 0 {
        return Vec::new();
    }
    let mut rng =
        rand::rngs::StdRng::seed_from_u64(super::motion_seed(seed ^ 0x9A4A_F4A5_E5ED_0001, item));
    let mut out: Vec<CaptionLine> = Vec::new();
    for c in captions
        .iter()
        .filter(|c| c.start_s == 0.0 && c.end_s == 0.0)
    {
        for text in super::paraphrase::paraphrases(&c.text, per_caption, &mut rng) {
            let fresh = !captions.iter().chain(&out).any(|o| o.text == text);
            if fresh && !hold_out.excludes(&text) {
                out.push(CaptionLine {
                    text,
                    start_s: 0.0,
                    end_s: 0.0,
                });
            }
        }
    }
    out
}

/// The family-list name of [`Family::ALL`], the default corpus's families.
pub const FAMILIES_DEFAULT: &str = "default";
/// The family-list name of [`Family::EXTENDED`]: every family, the retrained default's corpus.
pub const FAMILIES_EXTENDED: &str = "extended";

/// Parse a comma-separated family list (`None` or empty: [`Family::ALL`], the default
/// corpus's). Besides family names it takes [`FAMILIES_DEFAULT`] ([`Family::ALL`]) and
/// [`FAMILIES_EXTENDED`] ([`Family::EXTENDED`]); each family counts once, in order of mention.
pub fn parse_families(list: Option<&str>) -> Result<Vec<Family>> {
    let Some(list) = list.filter(|s| !s.trim().is_empty()) else {
        return Ok(Family::ALL.to_vec());
    };
    let mut out = Vec::new();
    for name in list.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let named: Vec<Family> = match name {
            FAMILIES_DEFAULT => Family::ALL.to_vec(),
            FAMILIES_EXTENDED => Family::EXTENDED.to_vec(),
            _ => match Family::from_name(name) {
                Some(f) => vec![f],
                None => bail!(
                    "unknown family '{name}' (known: {FAMILIES_DEFAULT}, {FAMILIES_EXTENDED}, {})",
                    Family::EXTENDED
                        .iter()
                        .map(|f| f.name())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            },
        };
        for f in named {
            if !out.contains(&f) {
                out.push(f)
            }
        }
    }
    ensure!(!out.is_empty(), "no families given");
    Ok(out)
}

/// Check whether `dir` looks like a finished corpus (has `manifest.json`).
pub fn is_corpus(dir: &Path) -> bool {
    dir.join("manifest.json").is_file()
}
