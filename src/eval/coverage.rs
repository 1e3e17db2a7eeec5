//! Prompt coverage: does a prompt ask for something the model was trained on?
//!
//! A model trained on the procedural corpus returns a motion for any prompt ("a person does a
//! cartwheel" included), so the answer needs a sign of how far the prompt is from the training
//! data. Two checks, both model-free:
//! - **text**: the training captions nearest to the prompt in the frozen text encoder's space
//!   (a [`CaptionIndex`] shipped beside the checkpoint, `captions.json` + `captions.npy`, built
//!   by `reindiffuse caption-index`). A prompt whose nearest caption is below
//!   [`MIN_NEAREST_COSINE`] is unlike every caption the model learned;
//! - **motion**: after sampling, whether the kinematic classifier ([`super::kinematic`]) finds
//!   the family the nearest captions name (a prompt that reads like a jump must give a jump).
//!
//! [`Coverage`] holds both and the verdict with its reason; `generate` writes it into its JSON
//! sidecar and the ROS node into `MotionResult` (and may reject uncovered goals).
use super::kinematic::MotionClass;
use crate::motion::io::{write_atomic, write_atomic_with};
use crate::text::TextEncoder;
use anyhow::Context;
use ndarray::{Array2, ArrayView2};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// A prompt whose nearest training caption is at a cosine below this is out of reach.
/// Calibrated on the in-family held-out lists of `tests/data` (`paraphrases.tsv`,
/// `heldout_sides.tsv`, `heldout_sides_blind.tsv`) against `tests/data/out_of_family.txt`
/// (`cargo run --release --example coverage_calibration`; docs/text.md "Prompt coverage").
pub const MIN_NEAREST_COSINE: f32 = 0.70;
/// The nearest captions kept in a [`Coverage`], and voting for the family the prompt names.
pub const NEAREST_SHOWN: usize = 5;
/// After sampling, the named family must be found in at least this fraction of the samples.
pub const MIN_FAMILY_FOUND_FRACTION: f32 = 0.5;
/// Largest quantised component of an index row (int8 rows, one scale each).
const QUANT_MAX: f32 = 127.0;

/// File names of a caption index inside a checkpoint folder.
pub const INDEX_JSON: &str = "captions.json";
/// See [`INDEX_JSON`]: the int8 embeddings, `[N, D]`.
pub const INDEX_NPY: &str = "captions.npy";

/// The description of an index (`captions.json`).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct IndexMeta {
    /// The text encoder spec the embeddings come from (the checkpoint's `text_encoder`).
    pub encoder: String,
    /// Embedding width after [`sentence_embedding`].
    pub dim: usize,
    /// Where the captions came from (corpus folder and split, as given to the builder).
    pub source: String,
    /// Corpus family -> the kinematic families ([`MotionClass::family`]) a motion of it may
    /// be classified as; a family without an entry (a sequence of actions) gets no motion check.
    pub kinematic: BTreeMap<String, Vec<String>>,
    /// Each row's caption, its corpus family and the scale of its int8 row.
    pub captions: Vec<IndexedCaption>,
}

/// One caption of the index.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct IndexedCaption {
    /// The caption as the corpus has it.
    pub text: String,
    /// Its corpus family (`synth::Family::name`).
    pub family: String,
    /// The row's dequantisation factor: embedding = int8 row x scale.
    pub scale: f32,
}

/// The training captions' embeddings, int8 with one scale per row (a few MB for ~10 k captions),
/// searched by a dot product with the L2-normalised query.
#[derive(Debug, Clone)]
pub struct CaptionIndex {
    /// What the index was built from, and its captions.
    pub meta: IndexMeta,
    rows: Array2<i8>,
}

/// One nearest caption.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NearCaption {
    /// The training caption.
    pub text: String,
    /// Its corpus family (`synth::Family::name`).
    pub family: String,
    /// Cosine similarity to the prompt in the text encoder's space.
    pub cosine: f32,
}

/// How well the training data covers a prompt, and (after sampling) whether the motion shows
/// the family the prompt reads as.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Coverage {
    /// Cosine of the nearest training caption (L2-normalised sentence embeddings).
    pub nearest_cosine: f32,
    /// The [`NEAREST_SHOWN`] nearest training captions, nearest first.
    pub nearest: Vec<NearCaption>,
    /// The corpus family the prompt reads as: the nearest captions' families weighted by cosine.
    pub family: String,
    /// The kinematic families a motion of [`Coverage::family`] is classified as (empty: none
    /// checked, e.g. a sequence of actions).
    pub expected_classes: Vec<String>,
    /// The kinematic class of each sampled motion ([`MotionClass`] as text), empty before
    /// sampling.
    pub classified: Vec<String>,
    /// Fraction of the samples whose class is one of `expected_classes` (None: not checked).
    pub family_found: Option<f32>,
    /// Whether the prompt is covered: near enough a training caption and, when checked, its
    /// family found.
    pub covered: bool,
    /// Why not (empty when covered).
    pub reason: String,
}

/// One sentence vector per row of a text encoder's output `[B, D]`, L2-normalised: a token
/// encoder's (`minilm-tokens`, `[B, 32 * 384]` of L2-normalised token states, empty slots zero)
/// is mean-pooled over its non-empty slots, as MiniLM's own sentence embedding pools its tokens
/// (sentence-transformers' mean pooling); a sentence encoder's is only normalised.
pub fn sentence_embedding(encoder: &str, emb: ArrayView2<f32>) -> anyhow::Result<Array2<f32>> {
    let (b, d) = emb.dim();
    let kind = encoder.split(':').next().unwrap_or(encoder);
    let token_dim = match kind {
        "minilm-tokens" => 384,
        _ => d,
    };
    anyhow::ensure!(
        token_dim > 0 && d % token_dim == 0,
        "{encoder}: embedding width {d} is not a multiple of {token_dim}"
    );
    let slots = d / token_dim;
    let mut out = Array2::<f32>::zeros((b, token_dim));
    for (i, row) in emb.outer_iter().enumerate() {
        let mut used = 0usize;
        for s in 0..slots {
            let tok = row.slice(ndarray::s![s * token_dim..(s + 1) * token_dim]);
            if tok.iter().any(|&v| v != 0.0) {
                used += 1;
                out.row_mut(i).zip_mut_with(&tok, |o, &v| *o += v);
            }
        }
        anyhow::ensure!(used > 0, "{encoder}: text {i} has an empty embedding");
        let n = out.row(i).dot(&out.row(i)).sqrt().max(1e-12);
        out.row_mut(i).mapv_inplace(|v| v / n);
    }
    Ok(out)
}

impl CaptionIndex {
    /// An index of `captions` (text, corpus family) with their sentence embeddings `[N, D]`
    /// ([`sentence_embedding`]); `kinematic` maps corpus families to kinematic ones.
    pub fn build(
        encoder: &str,
        source: &str,
        captions: Vec<(String, String)>,
        embeddings: ArrayView2<f32>,
        kinematic: BTreeMap<String, Vec<String>>,
    ) -> anyhow::Result<Self> {
        let (n, dim) = embeddings.dim();
        anyhow::ensure!(
            n == captions.len(),
            "{n} embeddings for {} captions",
            captions.len()
        );
        anyhow::ensure!(n > 0, "no captions to index");
        let mut rows = Array2::<i8>::zeros((n, dim));
        let mut indexed = Vec::with_capacity(n);
        for (i, (text, family)) in captions.into_iter().enumerate() {
            let e = embeddings.row(i);
            let m = e.iter().fold(0.0f32, |a, &v| a.max(v.abs())).max(1e-12);
            let scale = m / QUANT_MAX;
            rows.row_mut(i)
                .zip_mut_with(&e, |q, &v| *q = (v / scale).round() as i8);
            indexed.push(IndexedCaption {
                text,
                family,
                scale,
            });
        }
        Ok(CaptionIndex {
            meta: IndexMeta {
                encoder: encoder.to_string(),
                dim,
                source: source.to_string(),
                kinematic,
                captions: indexed,
            },
            rows,
        })
    }

    /// Number of captions.
    pub fn len(&self) -> usize {
        self.meta.captions.len()
    }

    /// Whether the index is empty (never, once built or loaded).
    pub fn is_empty(&self) -> bool {
        self.meta.captions.is_empty()
    }

    /// The index files of a checkpoint folder.
    pub fn paths(dir: &Path) -> (PathBuf, PathBuf) {
        (dir.join(INDEX_JSON), dir.join(INDEX_NPY))
    }

    /// Writes `dir/captions.json` and `dir/captions.npy` (each atomically).
    pub fn save(&self, dir: &Path) -> anyhow::Result<()> {
        let (json, npy) = Self::paths(dir);
        write_atomic_with(&npy, |w| {
            use ndarray_npy::WriteNpyExt;
            self.rows
                .write_npy(w)
                .with_context(|| format!("{}: cannot write npy data", npy.display()))
        })?;
        write_atomic(&json, serde_json::to_string(&self.meta)?.as_bytes())
            .with_context(|| format!("writing {}", json.display()))
    }

    /// Loads the index of checkpoint folder `dir`, `None` when it has none.
    pub fn load_beside(dir: &Path) -> anyhow::Result<Option<Self>> {
        let (json, npy) = Self::paths(dir);
        if !json.exists() {
            return Ok(None);
        }
        let meta: IndexMeta = serde_json::from_str(
            &std::fs::read_to_string(&json)
                .with_context(|| format!("reading {}", json.display()))?,
        )
        .with_context(|| format!("parsing {}", json.display()))?;
        let bytes = std::fs::read(&npy).with_context(|| format!("reading {}", npy.display()))?;
        let rows = {
            use ndarray_npy::ReadNpyExt;
            Array2::<i8>::read_npy(&bytes[..]).map_err(|e| {
                anyhow::anyhow!("{}: expected an int8 [N, D] .npy: {e}", npy.display())
            })?
        };
        anyhow::ensure!(
            rows.dim() == (meta.captions.len(), meta.dim),
            "{}: {:?} rows for {} captions of width {} in {}",
            npy.display(),
            rows.dim(),
            meta.captions.len(),
            meta.dim,
            json.display()
        );
        Ok(Some(CaptionIndex { meta, rows }))
    }

    /// The coverage of `text` before sampling, embedded by `encoder` (the checkpoint's own text
    /// encoder, the one the index was built with: cached embeddings are reused).
    pub fn prompt_coverage(
        &self,
        encoder: &dyn TextEncoder,
        text: &str,
    ) -> anyhow::Result<Coverage> {
        let kind = |s: &str| s.split(':').next().unwrap_or(s).to_string();
        anyhow::ensure!(
            kind(encoder.name()) == kind(&self.meta.encoder),
            "the caption index was built with the {} text encoder, not {}",
            self.meta.encoder,
            encoder.name()
        );
        let e = encoder.encode(&[text])?;
        let e = e
            .to_device(tch::Device::Cpu)
            .to_kind(tch::Kind::Float)
            .contiguous()
            .view([1, -1]);
        let v: Vec<f32> = Vec::try_from(e.flatten(0, -1))?;
        let n = v.len();
        let row = Array2::from_shape_vec((1, n), v)?;
        let s = sentence_embedding(&self.meta.encoder, row.view())?;
        self.text_coverage(&s.row(0).to_vec())
    }

    /// The coverage of a prompt from its sentence embedding (`[D]`, L2-normalised), before
    /// sampling: the nearest captions, the family they name and the text verdict.
    pub fn text_coverage(&self, query: &[f32]) -> anyhow::Result<Coverage> {
        anyhow::ensure!(
            query.len() == self.meta.dim,
            "query of width {}, index of {}",
            query.len(),
            self.meta.dim
        );
        let mut scored: Vec<(f32, usize)> = self
            .rows
            .outer_iter()
            .zip(&self.meta.captions)
            .enumerate()
            .map(|(i, (r, c))| {
                let dot: f32 = r.iter().zip(query).map(|(&q, &x)| q as f32 * x).sum();
                (dot * c.scale, i)
            })
            .collect();
        let k = NEAREST_SHOWN.min(scored.len());
        scored.select_nth_unstable_by(k - 1, |a, b| b.0.total_cmp(&a.0));
        scored.truncate(k);
        scored.sort_by(|a, b| b.0.total_cmp(&a.0));
        let nearest: Vec<NearCaption> = scored
            .iter()
            .map(|&(c, i)| NearCaption {
                text: self.meta.captions[i].text.clone(),
                family: self.meta.captions[i].family.clone(),
                cosine: c,
            })
            .collect();
        let mut votes: BTreeMap<&str, f32> = BTreeMap::new();
        for n in &nearest {
            *votes.entry(n.family.as_str()).or_default() += n.cosine.max(0.0);
        }
        let family = votes
            .iter()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .map(|(f, _)| f.to_string())
            .unwrap_or_default();
        let nearest_cosine = nearest[0].cosine;
        let mut c = Coverage {
            nearest_cosine,
            expected_classes: self
                .meta
                .kinematic
                .get(&family)
                .cloned()
                .unwrap_or_default(),
            family,
            nearest,
            classified: Vec::new(),
            family_found: None,
            covered: true,
            reason: String::new(),
        };
        c.decide();
        Ok(c)
    }
}

impl Coverage {
    /// Adds the kinematic classes of the sampled motions and decides again.
    pub fn with_motions(mut self, classes: &[MotionClass]) -> Self {
        self.classified = classes.iter().map(|c| c.to_string()).collect();
        if !self.expected_classes.is_empty() && !classes.is_empty() {
            let found = classes
                .iter()
                .filter(|c| self.expected_classes.iter().any(|e| e == c.family()))
                .count();
            self.family_found = Some(found as f32 / classes.len() as f32);
        }
        self.decide();
        self
    }

    /// Whether the text alone is near enough the training captions.
    pub fn text_covered(&self) -> bool {
        self.nearest_cosine >= MIN_NEAREST_COSINE
    }

    fn decide(&mut self) {
        let near = &self.nearest[0];
        self.reason = if !self.text_covered() {
            format!(
                "out of reach: the nearest training caption {:?} ({}) is at cosine {:.2}, under \
                 {MIN_NEAREST_COSINE:.2}; the model has seen nothing like this prompt",
                near.text, near.family, self.nearest_cosine
            )
        } else if let Some(f) = self.family_found.filter(|&f| f < MIN_FAMILY_FOUND_FRACTION) {
            format!(
                "not shown: the prompt reads as {} (nearest {:?}, cosine {:.2}) but the motion \
                 classifier found {} in {:.0} % of the samples ({})",
                self.family,
                near.text,
                self.nearest_cosine,
                self.expected_classes.join(" or "),
                100.0 * f,
                self.classified.join(", ")
            )
        } else {
            String::new()
        };
        self.covered = self.reason.is_empty();
    }
}

/// Reads a list of prompts, one per line (`#` comments and blank lines skipped):
/// `tests/data/out_of_family.txt`.
pub fn read_prompt_lines(path: impl AsRef<Path>) -> anyhow::Result<Vec<String>> {
    let path = path.as_ref();
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    Ok(text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .map(str::to_string)
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::array;

    fn index() -> CaptionIndex {
        let e = array![[1.0f32, 0.0, 0.0], [0.0, 1.0, 0.0], [0.6, 0.8, 0.0]];
        let kin = BTreeMap::from([
            ("walk".to_string(), vec!["walk".to_string()]),
            ("jump_in_place".to_string(), vec!["jump".to_string()]),
        ]);
        CaptionIndex::build(
            "minilm",
            "test",
            vec![
                ("a person walks".into(), "walk".into()),
                ("a person jumps".into(), "jump_in_place".into()),
                ("someone hops".into(), "jump_in_place".into()),
            ],
            e.view(),
            kin,
        )
        .unwrap()
    }

    #[test]
    fn the_nearest_caption_names_the_family_and_a_far_prompt_is_out_of_reach() {
        let ix = index();
        let c = ix.text_coverage(&[0.0, 1.0, 0.0]).unwrap();
        assert_eq!(c.nearest[0].text, "a person jumps");
        assert!((c.nearest_cosine - 1.0).abs() < 0.01, "{c:?}");
        assert_eq!(c.family, "jump_in_place");
        assert_eq!(c.expected_classes, ["jump"]);
        assert!(c.covered && c.reason.is_empty());
        // Orthogonal to every caption: out of reach, and the reason says so.
        let far = ix.text_coverage(&[0.0, 0.0, 1.0]).unwrap();
        assert!(
            !far.covered && far.reason.starts_with("out of reach"),
            "{far:?}"
        );
    }

    #[test]
    fn a_motion_of_another_family_makes_a_near_prompt_uncovered() {
        let c = index().text_coverage(&[0.0, 1.0, 0.0]).unwrap();
        let shown = c
            .clone()
            .with_motions(&[MotionClass::Jump, MotionClass::Walk]);
        assert_eq!(shown.family_found, Some(0.5));
        assert!(shown.covered);
        let missed = c.with_motions(&[MotionClass::Walk, MotionClass::Walk, MotionClass::Jump]);
        assert!(
            !missed.covered && missed.reason.starts_with("not shown"),
            "{missed:?}"
        );
    }

    #[test]
    fn token_features_pool_to_a_unit_sentence_vector() {
        // Two 384-d slots used, the rest empty: the mean of the used ones, normalised.
        let mut e = Array2::<f32>::zeros((1, 384 * 3));
        e[[0, 0]] = 1.0;
        e[[0, 384 + 1]] = 1.0;
        let s = sentence_embedding("minilm-tokens", e.view()).unwrap();
        assert_eq!(s.dim(), (1, 384));
        assert!((s[[0, 0]] - std::f32::consts::FRAC_1_SQRT_2).abs() < 1e-6);
        assert!((s[[0, 1]] - std::f32::consts::FRAC_1_SQRT_2).abs() < 1e-6);
    }

    #[test]
    fn an_index_survives_save_and_load() {
        let dir = tempfile::tempdir().unwrap();
        let ix = index();
        ix.save(dir.path()).unwrap();
        let back = CaptionIndex::load_beside(dir.path()).unwrap().unwrap();
        assert_eq!(back.len(), 3);
        let (a, b) = (
            ix.text_coverage(&[0.6, 0.8, 0.0]).unwrap(),
            back.text_coverage(&[0.6, 0.8, 0.0]).unwrap(),
        );
        assert_eq!(a, b);
        assert!(CaptionIndex::load_beside(&dir.path().join("none"))
            .unwrap()
            .is_none());
    }
}
