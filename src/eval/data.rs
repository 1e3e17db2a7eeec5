//! Evaluation pairs drawn from a dataset split, batched for the evaluator (MDM's evaluation
//! loader: one random caption per motion, the motion cropped to a multiple of `unit_length`,
//! normalised with the evaluator's statistics, zero-padded).
use super::evaluator::{words::tokens_from_caption, Evaluator};
use crate::motion::dataset::Dataset;
use anyhow::{ensure, Result};
use ndarray::Array2;
use rand::{rngs::StdRng, Rng};
use std::sync::Arc;
use tch::{Kind, Tensor};

/// One (caption, motion) pair.
#[derive(Debug, Clone)]
pub struct Pair {
    /// Sample name in the dataset.
    pub name: String,
    /// The caption text (what a generator is prompted with).
    pub caption: String,
    /// `word/POS` tokens (what the evaluator's text encoder reads); from the caption when the
    /// dataset has none.
    pub tokens: Vec<String>,
    /// The sample's un-normalised features `[T, F]`, shared.
    pub motion: Arc<Array2<f32>>,
    /// Frames used: `start..start + len`, `len` a multiple of `unit_length`.
    pub start: usize,
    /// Number of frames used.
    pub len: usize,
}

/// One pair per sample of `ds`: a random caption and a random `unit_length`-aligned crop (the
/// reference's `coin2 == 'single'` path; `random_crop = false` keeps the start of the motion).
pub fn pairs(ds: &Dataset, unit: usize, rng: &mut StdRng, random_crop: bool) -> Result<Vec<Pair>> {
    ensure!(
        !ds.samples.is_empty(),
        "{}: the {:?} split has no usable motions",
        ds.root.display(),
        ds.split
    );
    let mut out = Vec::with_capacity(ds.samples.len());
    for s in &ds.samples {
        let c = &s.captions[rng.random_range(0..s.captions.len())];
        let len = (s.len() / unit) * unit;
        ensure!(
            len >= unit,
            "{}: motion {} has {} frames, fewer than one {unit}-frame unit",
            ds.root.display(),
            s.name,
            s.len()
        );
        let slack = s.len() - len;
        let off = if random_crop && slack > 0 {
            rng.random_range(0..=slack)
        } else {
            0
        };
        let tokens = if c.tokens.is_empty() {
            tokens_from_caption(&c.text)
        } else {
            c.tokens.clone()
        };
        out.push(Pair {
            name: s.name.clone(),
            caption: c.text.clone(),
            tokens,
            motion: s.motion.clone(),
            start: s.frames.start + off,
            len,
        });
    }
    Ok(out)
}

/// The raw (un-normalised) crops of `pairs` stacked into `[B, L, F]` (`L` the longest; rows past
/// a length are zero until [`normalize_padded`] re-zeroes them in normalised space), and the lengths.
pub fn raw_batch(pairs: &[&Pair]) -> (Tensor, Vec<usize>) {
    let f = pairs[0].motion.ncols();
    let l = pairs.iter().map(|p| p.len).max().unwrap_or(0);
    let mut data = vec![0f32; pairs.len() * l * f];
    for (b, p) in pairs.iter().enumerate() {
        let crop = p.motion.slice(ndarray::s![p.start..p.start + p.len, ..]);
        for (t, row) in crop.rows().into_iter().enumerate() {
            let o = (b * l + t) * f;
            data[o..o + f]
                .iter_mut()
                .zip(row)
                .for_each(|(d, &x)| *d = x);
        }
    }
    let lens = pairs.iter().map(|p| p.len).collect();
    (
        Tensor::from_slice(&data).view([pairs.len() as i64, l as i64, f as i64]),
        lens,
    )
}

/// Normalises raw features `[B, L, F]` with the evaluator's statistics and zeroes the frames past
/// each length (the reference pads normalised motions with zeros).
pub fn normalize_padded(ev: &Evaluator, raw: &Tensor, lens: &[usize]) -> Tensor {
    let d = ev.device();
    let l = raw.size()[1];
    let mask = crate::motion::padding::length_mask(lens, l as usize, d)
        .unsqueeze(-1)
        .to_kind(Kind::Float);
    ev.normalize(raw) * mask
}

/// Evaluator-normalised, padded motions of a batch of pairs.
pub fn motion_batch(ev: &Evaluator, pairs: &[&Pair]) -> (Tensor, Vec<usize>) {
    let (raw, lens) = raw_batch(pairs);
    (normalize_padded(ev, &raw, &lens), lens)
}

/// Text and motion embeddings `[N, coemb]` of all pairs, in order, `batch` at a time.
pub fn embed_pairs(
    ev: &Evaluator,
    pairs: &[Pair],
    batch: usize,
) -> Result<(Array2<f32>, Array2<f32>)> {
    let mut texts = Vec::new();
    let mut motions = Vec::new();
    for chunk in pairs.chunks(batch.max(1)) {
        let refs: Vec<&Pair> = chunk.iter().collect();
        let toks: Vec<Vec<String>> = chunk.iter().map(|p| p.tokens.clone()).collect();
        texts.push(ev.text_embeddings(&toks));
        let (m, lens) = motion_batch(ev, &refs);
        motions.push(ev.motion_embeddings(&m, &lens));
    }
    Ok((
        super::evaluator::to_matrix(&Tensor::cat(&texts, 0))?,
        super::evaluator::to_matrix(&Tensor::cat(&motions, 0))?,
    ))
}
