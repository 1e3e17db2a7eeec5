//! The evaluation protocol of MDM's `eval_humanml.py` (T2M's `evaluation`): per repetition, one
//! caption and crop per test motion, generated motions for those captions and lengths, evaluator
//! embeddings, then FID (against the real test set's statistics), R-precision top-1/2/3 and
//! matching score (batches of 32), diversity (300 pairs), and the paper's four physical metrics on
//! the recovered joints; each summarised as mean and 95% interval over the repetitions.
use super::data::{normalize_padded, pairs, raw_batch, Pair};
use super::evaluator::{to_matrix, Evaluator};
use super::physical::{physical_metrics, PhysicalMetrics};
use super::stats::{self, MeanCi, DIVERSITY_TIMES, MULTIMODALITY_TIMES};
use crate::motion::{dataset::Dataset, recover::recover_from_ric};
use anyhow::{ensure, Context, Result};
use ndarray::{Array2, Array3};
use rand::{rngs::StdRng, Rng, SeedableRng};
use serde::{Deserialize, Serialize};
use std::time::Instant;
use tch::{Device, Kind, Tensor};

/// Anything that turns captions and lengths into motions: the seam for the MDM sampler.
pub trait MotionGenerator {
    /// Row label in the table.
    fn name(&self) -> String;
    /// Un-normalised features `[B, T >= max(lengths), F]` (dataset space, as `new_joint_vecs`).
    fn generate(&mut self, texts: &[String], lengths: &[usize]) -> Result<Tensor>;
}

/// Protocol settings.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ProtocolOptions {
    /// Repetitions (the reference protocol: 20).
    pub reps: usize,
    /// Motions generated and embedded per call.
    pub batch: usize,
    /// Seed of the first repetition.
    pub seed: u64,
    /// Random pairs of the diversity metric (MDM's 300).
    pub diversity_times: usize,
    /// Multimodality: captions drawn per repetition (MDM's `mm_num_samples` = 100; capped at the
    /// test set), each generated `mm_generations` times; 0 generations skips it.
    pub mm_texts: usize,
    /// Motions generated per multimodality caption (see `mm_texts`).
    pub mm_generations: usize,
    /// Random pairs per caption (`mm_num_times` = 10; at most `mm_generations`).
    pub mm_times: usize,
}

impl Default for ProtocolOptions {
    fn default() -> Self {
        ProtocolOptions {
            reps: 20,
            batch: 32,
            seed: 0,
            diversity_times: DIVERSITY_TIMES,
            mm_texts: 100,
            mm_generations: 10,
            mm_times: MULTIMODALITY_TIMES,
        }
    }
}

/// Seconds spent per phase (summed over repetitions).
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize)]
pub struct Timing {
    /// Generating the motions, seconds.
    pub sampling_s: f64,
    /// Embedding motions and texts, seconds.
    pub embedding_s: f64,
    /// The metrics themselves, seconds.
    pub metrics_s: f64,
}

/// One table row: each metric as mean and 95% interval over repetitions.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Row {
    /// The row's label (the model, or "real").
    pub name: String,
    /// FID against the real test motions' embeddings.
    pub fid: MeanCi,
    /// R-precision top-1, top-2, top-3 (batches of 32).
    pub r_precision: [MeanCi; 3],
    /// Mean text-motion embedding distance.
    pub matching_score: MeanCi,
    /// `None` when the test set has no more than `diversity_times` motions.
    pub diversity: Option<MeanCi>,
    /// Generator rows with `mm_generations > 0` only.
    pub multimodality: Option<MeanCi>,
    /// Foot skate ratio.
    pub skate_ratio: MeanCi,
    /// Floating, metres (summed over frames).
    pub float_m: MeanCi,
    /// Ground penetration, metres (summed over frames).
    pub penetrate_m: MeanCi,
    /// Ground clipping, metres (summed over frames).
    pub clip_m: MeanCi,
    /// Repetitions the means are over.
    pub reps: usize,
    /// Where the time went.
    pub timing: Timing,
}

/// Mean and covariance of the real test motions' embeddings (fixed crop, seed 0): what every
/// row's FID is measured against.
pub struct RealStats {
    /// Mean embedding.
    pub mu: nalgebra::DVector<f64>,
    /// Covariance of the embeddings.
    pub cov: nalgebra::DMatrix<f64>,
}

/// Real-motion statistics of the test set.
pub fn real_stats(ev: &Evaluator, ds: &Dataset, opts: &ProtocolOptions) -> Result<RealStats> {
    let p = pairs(
        ds,
        ev.config.unit_length as usize,
        &mut StdRng::seed_from_u64(opts.seed),
        false,
    )?;
    let (_, m) = super::data::embed_pairs(ev, &p, opts.batch)?;
    let (mu, cov) = stats::activation_statistics(m.view())?;
    Ok(RealStats { mu, cov })
}

fn joints_of(features: &Tensor, lens: &[usize], ds: &Dataset) -> Result<Vec<PhysicalMetrics>> {
    let joints = tch::no_grad(|| {
        recover_from_ric(
            &features.to_device(Device::Cpu).to_kind(Kind::Float),
            ds.skeleton,
        )
    });
    let mut out = Vec::with_capacity(lens.len());
    for (b, &l) in lens.iter().enumerate() {
        let j = joints.get(b as i64).narrow(0, 0, l as i64).contiguous();
        let size: Vec<usize> = j.size().iter().map(|&s| s as usize).collect();
        let v = Vec::<f32>::try_from(j.view([-1]))?;
        let a = Array3::from_shape_vec((size[0], size[1], size[2]), v)?;
        out.push(physical_metrics(a.view(), ds.skeleton));
    }
    Ok(out)
}

/// Checks a generator's output `[B, T >= max(lens), F]` and crops it to the longest length.
fn checked_output(name: &str, out: Tensor, lens: &[usize], f: i64) -> Result<Tensor> {
    let s = out.size();
    ensure!(
        s.len() == 3 && s[0] == lens.len() as i64 && s[2] == f,
        "{name} returned motions of shape {s:?}; the dataset and evaluator need [{}, T, {f}]",
        lens.len()
    );
    let lmax = *lens.iter().max().unwrap() as i64;
    ensure!(
        s[1] >= lmax,
        "{name} returned {} frames, the longest requested is {lmax}",
        s[1]
    );
    Ok(out.narrow(1, 0, lmax).to_kind(Kind::Float))
}

/// One repetition's multimodality (MDM `get_mm_loader` + T2M `calculate_multimodality`):
/// `mm_texts` random pairs of this repetition, each caption generated `mm_generations` times at
/// its length; the mean distance between `mm_times` random pairs of a caption's generations.
fn multimodality_rep(
    ev: &Evaluator,
    g: &mut dyn MotionGenerator,
    ps: &[Pair],
    opts: &ProtocolOptions,
    rng: &mut StdRng,
    timing: &mut Timing,
) -> Result<f64> {
    let gens = opts.mm_generations;
    ensure!(
        gens >= 2 && opts.mm_times >= 1 && opts.mm_times <= gens,
        "multimodality needs at least 2 generations per caption and 1..=generations pairs \
         (got {gens} generations, {} pairs)",
        opts.mm_times
    );
    let n = opts.mm_texts.min(ps.len()).max(1);
    let chosen = rand::seq::index::sample(rng, ps.len(), n);
    // Every caption repeated `gens` times, generated and embedded `batch` at a time.
    let jobs: Vec<&Pair> = chosen
        .iter()
        .flat_map(|i| std::iter::repeat_n(&ps[i], gens))
        .collect();
    let f = ev.config.dim_pose;
    let mut embs = Vec::new();
    for chunk in jobs.chunks(opts.batch.max(1)) {
        let caps: Vec<String> = chunk.iter().map(|p| p.caption.clone()).collect();
        let lens: Vec<usize> = chunk.iter().map(|p| p.len).collect();
        let t0 = Instant::now();
        let raw = checked_output(&g.name(), g.generate(&caps, &lens)?, &lens, f)?;
        timing.sampling_s += t0.elapsed().as_secs_f64();
        let t1 = Instant::now();
        embs.push(ev.motion_embeddings(&normalize_padded(ev, &raw, &lens), &lens));
        timing.embedding_s += t1.elapsed().as_secs_f64();
    }
    let t2 = Instant::now();
    let e = to_matrix(&Tensor::cat(&embs, 0))?;
    let d = e.ncols();
    let e = e.into_shape_with_order((n, gens, d))?;
    let v = stats::multimodality(e.view(), opts.mm_times, rng.random())?;
    timing.metrics_s += t2.elapsed().as_secs_f64();
    Ok(v)
}

/// Evaluates one row. `generator = None` is the Real row (the dataset's own motions).
pub fn evaluate_row(
    ev: &Evaluator,
    ds: &Dataset,
    real: &RealStats,
    mut generator: Option<&mut dyn MotionGenerator>,
    opts: &ProtocolOptions,
    progress: &indicatif::ProgressBar,
) -> Result<Row> {
    let f = ds.normalizer.dim() as i64;
    ev.check_features(&format!("dataset {}", ds.root.display()), f)?;
    let unit = ev.config.unit_length as usize;
    let name = generator
        .as_ref()
        .map(|g| g.name())
        .unwrap_or_else(|| "Real".into());
    let mut timing = Timing::default();
    let (mut fid, mut r, mut ms, mut div) = (vec![], [vec![], vec![], vec![]], vec![], vec![]);
    let (mut sk, mut fl, mut pe, mut cl) = (vec![], vec![], vec![], vec![]);
    let mut mm = vec![];
    for rep in 0..opts.reps {
        let mut rng = StdRng::seed_from_u64(opts.seed.wrapping_add(1 + rep as u64));
        let ps = pairs(ds, unit, &mut rng, true)?;
        let (mut texts, mut motions, mut phys) = (vec![], vec![], vec![]);
        for chunk in ps.chunks(opts.batch.max(1)) {
            let refs: Vec<&Pair> = chunk.iter().collect();
            let lens: Vec<usize> = chunk.iter().map(|p| p.len).collect();
            let t0 = Instant::now();
            let raw = match generator.as_mut() {
                None => raw_batch(&refs).0,
                Some(g) => {
                    let caps: Vec<String> = chunk.iter().map(|p| p.caption.clone()).collect();
                    let out = g
                        .generate(&caps, &lens)
                        .with_context(|| format!("generating with {name}"))?;
                    checked_output(&name, out, &lens, f)?
                }
            };
            timing.sampling_s += t0.elapsed().as_secs_f64();
            let t1 = Instant::now();
            let toks: Vec<Vec<String>> = chunk.iter().map(|p| p.tokens.clone()).collect();
            texts.push(ev.text_embeddings(&toks));
            let m = normalize_padded(ev, &raw, &lens);
            motions.push(ev.motion_embeddings(&m, &lens));
            timing.embedding_s += t1.elapsed().as_secs_f64();
            let t2 = Instant::now();
            phys.extend(joints_of(&raw, &lens, ds)?);
            timing.metrics_s += t2.elapsed().as_secs_f64();
        }
        let t2 = Instant::now();
        let te: Array2<f32> = to_matrix(&Tensor::cat(&texts, 0))?;
        let me: Array2<f32> = to_matrix(&Tensor::cat(&motions, 0))?;
        let (mu, cov) = stats::activation_statistics(me.view())?;
        fid.push(stats::frechet_distance(&mu, &cov, &real.mu, &real.cov)?);
        let ret = stats::retrieval(te.view(), me.view())?;
        for (rk, &p) in r.iter_mut().zip(&ret.r_precision) {
            rk.push(p);
        }
        ms.push(ret.matching_score);
        if me.nrows() > opts.diversity_times {
            div.push(stats::diversity(
                me.view(),
                opts.diversity_times,
                opts.seed.wrapping_add(rep as u64),
            )?);
        }
        let pm = PhysicalMetrics::mean(&phys);
        sk.push(pm.skate_ratio);
        fl.push(pm.float_m);
        pe.push(pm.penetrate_m);
        cl.push(pm.clip_m);
        timing.metrics_s += t2.elapsed().as_secs_f64();
        if let Some(g) = generator.as_mut() {
            if opts.mm_generations > 0 {
                let mut rng = StdRng::seed_from_u64(opts.seed ^ 0x6d6d ^ rep as u64);
                let v = multimodality_rep(ev, *g, &ps, opts, &mut rng, &mut timing)
                    .with_context(|| format!("multimodality of {name}"))?;
                mm.push(v);
            }
        }
        progress.inc(1);
    }
    Ok(Row {
        name,
        fid: MeanCi::of(&fid),
        r_precision: [MeanCi::of(&r[0]), MeanCi::of(&r[1]), MeanCi::of(&r[2])],
        matching_score: MeanCi::of(&ms),
        diversity: if div.is_empty() {
            None
        } else {
            Some(MeanCi::of(&div))
        },
        multimodality: if mm.is_empty() {
            None
        } else {
            Some(MeanCi::of(&mm))
        },
        skate_ratio: MeanCi::of(&sk),
        float_m: MeanCi::of(&fl),
        penetrate_m: MeanCi::of(&pe),
        clip_m: MeanCi::of(&cl),
        reps: opts.reps,
        timing,
    })
}

fn cell(m: &MeanCi, digits: usize) -> String {
    format!("{:.*} ± {:.*}", digits, m.mean, digits, m.ci95)
}

/// The paper's Table 1 layout: rows Real and each model; FID, R-Precision top-3 and the four
/// physical metrics (mean ± 95% interval).
pub fn markdown_table(rows: &[Row]) -> String {
    let mut s = String::from(
        "| Method | FID ↓ | R-Precision (top-3) ↑ | Skate ratio ↓ | Float ↓ | Penetrate ↓ | Clip ↓ |\n\
         |---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {} |\n",
            r.name,
            cell(&r.fid, 3),
            cell(&r.r_precision[2], 3),
            cell(&r.skate_ratio, 3),
            cell(&r.float_m, 3),
            cell(&r.penetrate_m, 3),
            cell(&r.clip_m, 3)
        ));
    }
    s
}
