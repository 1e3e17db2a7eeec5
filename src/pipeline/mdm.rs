//! The real motion source of `motion_node`: an MDM checkpoint (`crate::model::checkpoint`),
//! loaded once at start-up on the configured device and sampled on the node's worker thread.
//!
//! A goal's candidates are sampled as one batch (the seed is the goal's, every candidate its own
//! noise). Per candidate: classifier-free guided sampling of `duration_s * 20` frames
//! ([`crate::model::checkpoint::Sampler::sample`], normalised features), de-normalisation with
//! the checkpoint's Mean/Std, and HumanML3D `recover_from_ric` on the CPU
//! ([`crate::motion::recover::recover_from_ric_array`]) to joint positions `[T, 22, 3]`.
use super::{Candidate, Control, Goal, MotionSource, Progress, Stage, StageTimes, FPS};
use crate::device::{describe, DeviceSpec};
use crate::eval::coverage::{CaptionIndex, Coverage};
use crate::model::checkpoint::Checkpoint;
use crate::motion::recover::recover_from_ric_array;
use crate::text::TextEncoder;
use anyhow::{bail, ensure, Context, Result};
use std::path::{Path, PathBuf};
use tch::{Device, Kind};

/// Distinct goal texts whose embeddings stay cached; the cache is emptied beyond this, so a
/// node fed ever-new texts does not grow without bound (an embedding is ~1.5 KB).
pub const TEXT_CACHE_MAX: usize = 256;

/// Multiplier spreading the seeds of regenerated candidates (a goal's seed `s` gives candidates
/// `s`, `s + K`, `s + 2K`, ...; distinct from the neighbouring goal seeds `s + 1`, ...).
const ATTEMPT_SEED_STRIDE: u64 = 0x9E37_79B9;

/// An MDM checkpoint as a [`MotionSource`].
pub struct MdmSource {
    checkpoint: Checkpoint,
    dir: PathBuf,
    device: Device,
    steps: usize,
    method: crate::diffusion::Sampler,
    /// The training captions' index shipped beside the checkpoint (`captions.json`,
    /// `captions.npy`); `None`: prompt coverage unknown.
    index: Option<CaptionIndex>,
    /// The stages of the last batch.
    last_times: Option<StageTimes>,
}

impl MdmSource {
    /// Loads the checkpoint folder `dir` (model.safetensors, config.json, Mean.npy, Std.npy) on
    /// `device`, to sample with `steps` denoising steps (at most the model's `diffusion_steps`;
    /// `None`: its `sample_steps`) and `method` (`None`: its `sampler`).
    pub fn load(
        dir: &Path,
        device: DeviceSpec,
        steps: Option<usize>,
        method: Option<crate::diffusion::Sampler>,
    ) -> Result<MdmSource> {
        let device = device.resolve().context("parameter device")?;
        let checkpoint = Checkpoint::load(dir, device).with_context(|| {
            format!(
                "cannot load the model checkpoint {} (parameter model_path)",
                dir.display()
            )
        })?;
        let trained = checkpoint.model.config().diffusion_steps;
        let steps = checkpoint.sampling_steps(steps);
        let method = checkpoint.sampling_method(method);
        ensure!(
            steps >= 1 && steps <= trained,
            "parameter steps = {steps}: the checkpoint {} was trained with {trained} diffusion steps; use 1..={trained}",
            dir.display()
        );
        let index = CaptionIndex::load_beside(dir).with_context(|| {
            format!(
                "cannot load the caption index beside the checkpoint {} (parameter model_path)",
                dir.display()
            )
        })?;
        Ok(MdmSource {
            checkpoint,
            dir: dir.to_path_buf(),
            device,
            steps,
            method,
            index,
            last_times: None,
        })
    }

    /// The loaded checkpoint.
    pub fn checkpoint(&self) -> &Checkpoint {
        &self.checkpoint
    }
}

impl MotionSource for MdmSource {
    fn name(&self) -> String {
        let cfg = self.checkpoint.model.config();
        format!(
            "MDM {} ({} layers, latent {}, text {}, {} sampler, {} steps)",
            self.dir.display(),
            cfg.num_layers,
            cfg.latent_dim,
            cfg.text_encoder,
            self.method,
            self.steps
        )
    }

    fn device(&self) -> String {
        describe(self.device)
    }

    fn last_stage_times(&self) -> Option<StageTimes> {
        self.last_times
    }

    fn prompt_coverage(&mut self, text: &str) -> Result<Option<Coverage>> {
        let Some(index) = &self.index else {
            return Ok(None);
        };
        if self.checkpoint.text.len() >= TEXT_CACHE_MAX {
            self.checkpoint.text.clear();
        }
        // The model's own encoder: the embedding it caches is the one sampling then reuses.
        index
            .prompt_coverage(&self.checkpoint.text, text)
            .map(Some)
            .with_context(|| format!("prompt coverage of {text:?}"))
    }

    fn generate(&mut self, goal: &Goal, attempt: u32) -> Result<Candidate> {
        let seed = goal.seed.wrapping_add(attempt as u64 * ATTEMPT_SEED_STRIDE);
        self.sample(goal, 1, seed, &mut Control::none())?
            .pop()
            .context("no candidate sampled")?
    }

    fn generate_batch(
        &mut self,
        goal: &Goal,
        count: u32,
        control: &mut Control<'_>,
    ) -> Vec<Result<Candidate>> {
        match self.sample(goal, count.max(1), goal.seed, control) {
            Ok(c) => c,
            Err(e) => vec![Err(e)],
        }
    }
}

impl MdmSource {
    /// `count` candidates of `goal` as one batch with noise seed `seed`, each denoising step
    /// reported to `control`; a candidate whose joints are not finite is an error of its own.
    /// Cancelled (`control`), sampling stops after the step in progress and no candidate comes
    /// back.
    fn sample(
        &mut self,
        goal: &Goal,
        count: u32,
        seed: u64,
        control: &mut Control<'_>,
    ) -> Result<Vec<Result<Candidate>>> {
        self.last_times = None;
        let frames = ((goal.duration_s * FPS).round() as usize).max(1);
        if self.checkpoint.text.len() >= TEXT_CACHE_MAX {
            self.checkpoint.text.clear();
        }
        let ck = &self.checkpoint;
        // The embedding first, on its own clock: sampling then finds it in the cache.
        let t_text = std::time::Instant::now();
        let _cached = ck.text.encode(&[goal.text.as_str()])?;
        let text_s = t_text.elapsed().as_secs_f64();
        let t_sampling = std::time::Instant::now();
        // 0 (neither the goal nor the node's `guidance` parameter set one): the model's own scale.
        let guidance = ck.guidance((goal.guidance > 0.0).then_some(goal.guidance as f64));
        let n = count as usize;
        let steps = self.steps;
        let x = ck.sampler_with(self.method).sample_until(
            &vec![goal.text.as_str(); n],
            &vec![frames; n],
            seed,
            steps,
            guidance,
            |done| {
                control.report(Progress {
                    stage: Stage::Sampling,
                    candidate: 0,
                    num_candidates: count,
                    step: done as u32,
                    total_steps: steps as u32,
                })
            },
        )?;
        let Some(x) = x else { return Ok(vec![]) };
        let sampling_s = t_sampling.elapsed().as_secs_f64();
        let t_recover = std::time::Instant::now();
        // [N, T, F] normalised -> N x [T, F] features on the CPU.
        let feats = ck
            .normalizer
            .denormalize(&x)
            .to_device(Device::Cpu)
            .to_kind(Kind::Float)
            .contiguous();
        let feats: ndarray::ArrayD<f32> = (&feats).try_into().context("features to ndarray")?;
        let feats = feats
            .into_dimensionality::<ndarray::Ix3>()
            .context("features are not [N, T, F]")?;
        let out = feats
            .outer_iter()
            .enumerate()
            .map(|(k, f)| {
                let joints = recover_from_ric_array(f, ck.skeleton);
                if joints.iter().any(|v| !v.is_finite()) {
                    bail!("the model produced non-finite joints for {:?} (seed {seed}, candidate {k})", goal.text);
                }
                Ok(Candidate { joints_m: joints, skeleton: ck.skeleton, fps: FPS })
            })
            .collect();
        self.last_times = Some(StageTimes {
            text_s,
            sampling_s,
            recover_s: t_recover.elapsed().as_secs_f64(),
            ..Default::default()
        });
        Ok(out)
    }
}
