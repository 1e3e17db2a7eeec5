//! Training of the MDM from scratch (MDM `train/training_loop.py` + `GaussianDiffusion.training_losses`):
//! uniform timesteps, `x_t = q_sample(x0)`, x0 prediction, L_simple = masked MSE, optional
//! geometric losses (joint positions, velocities, foot contact) through the differentiable
//! features -> joints, AdamW, conditioning dropped with `cond_mask_prob` for classifier-free guidance.
use super::{Config, Mdm};
use crate::diffusion::{masked_l2, GaussianDiffusion, NoiseRng};
use crate::motion::batch::{sample_batch, Batch};
use crate::motion::{
    dataset::Dataset, normalize::Normalizer, recover::recover_from_ric, skeleton::Skeleton,
};
use crate::optim::AdamW;
use crate::text::{CachedEncoder, TextEncoder};
use tch::{Device, Kind, Tensor};

/// The random draws of one training batch (MDM `training_losses`): uniform timesteps `[B]`, the
/// noise of `q_sample` `[B, T, F]` and the per-motion text keep factors `[B]`.
#[derive(Debug)]
pub struct Draws {
    /// Diffusion steps.
    pub t: Tensor,
    /// `q_sample` noise.
    pub noise: Tensor,
    /// 1 keeps the caption, 0 drops it (classifier-free training).
    pub keep: Tensor,
}

impl Draws {
    /// The draws of the motions `idx` (an int64 index tensor).
    pub fn select(&self, idx: &Tensor) -> Draws {
        Draws {
            t: self.t.index_select(0, idx),
            noise: self.noise.index_select(0, idx),
            keep: self.keep.index_select(0, idx),
        }
    }
}

/// Per-step losses (batch means).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LossTerms {
    /// Weighted total.
    pub loss: f64,
    /// Masked MSE on x0 (normalised features).
    pub simple: f64,
    /// Joint-position MSE (m^2), 0 when its lambda is 0.
    pub xyz: f64,
    /// Joint-velocity MSE.
    pub vel: f64,
    /// Foot-contact velocity MSE.
    pub fc: f64,
}

/// Options of a training run.
#[derive(Debug, Clone)]
pub struct TrainOptions {
    /// Motions per step.
    pub batch: usize,
    /// AdamW learning rate.
    pub lr: f64,
    /// AdamW weight decay (MDM: 0).
    pub weight_decay: f64,
    /// Longer motions are randomly cropped to this many frames (HumanML3D: 196).
    pub max_frames: usize,
    /// Seed of batch sampling, timesteps and noise.
    pub seed: u64,
    /// Motions per forward/backward pass: a step sorts its batch by length and runs it in
    /// micro-batches of this size, each padded only to its own longest motion, accumulating the
    /// gradients (0: the whole batch in one pass). The gradient is the same (per-motion losses,
    /// weighted by micro-batch size); only models with `mask_frames` are split, since padded
    /// frames take part in attention otherwise. On the synthetic corpus this cuts the frames a
    /// batch-64 step computes by ~35% and the attention work by ~50%.
    pub micro_batch: usize,
    /// Threads that run the micro-batches side by side (data parallel, each with libtorch's
    /// one intra-op thread; gradients summed in a fixed order, dropout masks from per-micro-batch
    /// seeds, so a step is reproducible). 1: one after the other on the calling thread. The
    /// small model's ops are too small for libtorch's own threads: two workers on two cores
    /// run ~1.9x one, two intra-op threads 1.5x (docs/benchmarks-mdm.md).
    pub workers: usize,
}

impl Default for TrainOptions {
    fn default() -> Self {
        TrainOptions {
            batch: 64,
            lr: 1e-4,
            weight_decay: 0.0,
            max_frames: crate::motion::padding::MAX_FRAMES,
            seed: 0,
            micro_batch: 16,
            workers: 1,
        }
    }
}

/// MDM foot joints (ankles 7, 8 and toes 10, 11 of the t2m skeleton) for the contact loss.
pub fn foot_joints(skel: &Skeleton) -> [usize; 4] {
    skel.feet()
}

/// One micro-batch of a parallel step, cut and drawn on the calling thread.
struct MicroBatch {
    x0: Tensor,
    mask: Tensor,
    emb: Tensor,
    t: Tensor,
    keep: Tensor,
    noise_seed: u64,
    dropout_seed: u64,
    /// Share of the batch (its loss is its own mean).
    weight: f64,
}

/// Motions `idx` (int64 indices into the batch) of one micro-batch, padded to `len` frames, and
/// their share of the batch (`weight`: each pass's loss is its own mean).
struct Chunk {
    idx: Tensor,
    len: i64,
    weight: f64,
}

/// The batch sorted by length and cut into micro-batches of `size` (see
/// [`TrainOptions::micro_batch`]).
fn length_sorted_chunks(lengths: &[usize], size: usize, device: Device) -> Vec<Chunk> {
    let b = lengths.len();
    let mut order: Vec<usize> = (0..b).collect();
    order.sort_by_key(|&i| (lengths[i], i));
    order
        .chunks(size)
        .map(|idx| Chunk {
            idx: Tensor::from_slice(&idx.iter().map(|&i| i as i64).collect::<Vec<_>>())
                .to_device(device),
            len: idx.iter().map(|&i| lengths[i]).max().unwrap_or(1).max(1) as i64,
            weight: idx.len() as f64 / b as f64,
        })
        .collect()
}

/// `acc + g` per parameter (`acc` empty: `g`), in this order so that sums are reproducible.
fn add_grads(acc: Vec<Tensor>, g: Vec<Tensor>) -> Vec<Tensor> {
    if acc.is_empty() {
        return g;
    }
    acc.iter().zip(&g).map(|(a, b)| a + b).collect()
}

/// A shared reference handed to scoped worker threads. tch's `Tensor` is `Send` but not `Sync`;
/// the workers only read the shared tensors (parameters, inputs) and build their own graphs,
/// which libtorch supports from several threads (its autograd engine is thread-safe, and
/// `run_backward` returns gradients instead of accumulating into the shared parameters).
struct Shared<'a, T>(&'a T);
// SAFETY: see the type's doc: shared tensors are only read while the scope runs.
unsafe impl<T> Sync for Shared<'_, T> {}

impl LossTerms {
    fn add_weighted(&mut self, t: &LossTerms, w: f64) {
        self.loss += w * t.loss;
        self.simple += w * t.simple;
        self.xyz += w * t.xyz;
        self.vel += w * t.vel;
        self.fc += w * t.fc;
    }
}

/// Model + optimizer + data plumbing for pre-training.
pub struct Trainer {
    /// The model being trained.
    pub model: Mdm,
    /// Its optimizer.
    pub opt: AdamW,
    /// The training diffusion (`config.diffusion_steps`, cosine).
    pub diffusion: GaussianDiffusion,
    /// Cached frozen text encoder.
    pub text: CachedEncoder,
    /// Dataset statistics.
    pub normalizer: Normalizer,
    /// Skeleton of the features.
    pub skeleton: &'static Skeleton,
    /// Options.
    pub opts: TrainOptions,
    rng: NoiseRng,
}

impl Trainer {
    /// A trainer over a fresh (or already loaded) model.
    pub fn new(
        model: Mdm,
        text: Box<dyn TextEncoder>,
        normalizer: Normalizer,
        skeleton: &'static Skeleton,
        opts: TrainOptions,
    ) -> anyhow::Result<Self> {
        let cfg: Config = model.config().clone();
        anyhow::ensure!(
            text.dim() == cfg.text_dim,
            "text encoder gives {}-d, model expects {}",
            text.dim(),
            cfg.text_dim
        );
        anyhow::ensure!(
            normalizer.dim() as i64 == cfg.input_feats(),
            "data has {} features, model {}",
            normalizer.dim(),
            cfg.input_feats()
        );
        anyhow::ensure!(
            opts.batch > 0 && opts.max_frames > 0,
            "batch and max_frames must be positive"
        );
        let opt = AdamW::new(&model.vs, opts.lr, opts.weight_decay);
        let diffusion = GaussianDiffusion::cosine(cfg.diffusion_steps);
        let rng = NoiseRng::new(opts.seed);
        Ok(Trainer {
            model,
            opt,
            diffusion,
            text: CachedEncoder::new(text),
            normalizer,
            skeleton,
            opts,
            rng,
        })
    }

    /// Embeds every caption of `data` once, up front (64 per encoder call), so that training
    /// steps only look embeddings up. `on_chunk(done, total)` reports progress. Returns the number
    /// of captions embedded.
    pub fn warm_text(
        &self,
        data: &Dataset,
        on_chunk: impl FnMut(usize, usize),
    ) -> anyhow::Result<usize> {
        let texts: Vec<&str> = data
            .samples
            .iter()
            .flat_map(|s| s.captions.iter().map(|c| c.text.as_str()))
            .collect();
        self.text.warm(&texts, 64, on_chunk)
    }

    /// Re-seeds the batch/noise stream for `step`, and libtorch's global generator (condition
    /// dropping, dropout-mask seeds) from the same value, so that a step depends only on the seed
    /// and the step: a resumed run continues exactly, and two processes with the same seed give
    /// bit-identical weights (the global generator used to carry its unseeded state across steps).
    pub fn reseed_for_step(&mut self, step: u64) {
        let seed = self.opts.seed ^ step.wrapping_mul(0x9E37_79B9_7F4A_7C15);
        self.rng = NoiseRng::new(seed);
        tch::manual_seed((seed >> 1) as i64);
    }

    /// A random batch (`crate::motion::batch::sample_batch` driven by this trainer's seeded
    /// stream): normalised features `[B, L, F]`, mask `[B, L]`, lengths, captions.
    pub fn batch(&mut self, data: &Dataset) -> anyhow::Result<Batch> {
        let device = self.model.device();
        let rng = &mut self.rng;
        sample_batch(
            data,
            &self.normalizer,
            self.opts.batch,
            self.opts.max_frames,
            || rng.uniform(),
            device,
        )
    }

    /// The losses of one batch (with gradients), MDM `training_losses`: draws the timesteps, the
    /// noise and the condition dropping, then [`Trainer::losses_given`].
    pub fn losses(
        &mut self,
        x0: &Tensor,
        mask: &Tensor,
        texts: &[String],
    ) -> anyhow::Result<(Tensor, LossTerms)> {
        let refs: Vec<&str> = texts.iter().map(String::as_str).collect();
        let emb = self.text.encode(&refs)?.to_device(self.model.device());
        let draws = self.draw(x0);
        self.losses_given(x0, mask, &emb, &draws)
    }

    /// The random draws of a training batch like `x0` `[B, T, F]`: timesteps, noise, text keep.
    pub fn draw(&mut self, x0: &Tensor) -> Draws {
        let device = self.model.device();
        let b = x0.size()[0];
        let t = self
            .rng
            .randint(self.diffusion.num_steps() as i64, b as usize, device);
        let noise = self.rng.randn(&x0.size(), device);
        let keep = self.model.net.random_cond_keep(b, device);
        Draws { t, noise, keep }
    }

    /// The losses of `x0` `[B, T, F]` (valid frames `mask` `[B, T]`, text embeddings `emb`
    /// `[B, D]`) for given draws (`noise` may be longer than `T`: its first `T` frames are used).
    // `total = total + ..`, not `+=`: tch's `+=` adds in place, into `simple` it starts from.
    #[allow(clippy::assign_op_pattern)]
    pub fn losses_given(
        &self,
        x0: &Tensor,
        mask: &Tensor,
        emb: &Tensor,
        draws: &Draws,
    ) -> anyhow::Result<(Tensor, LossTerms)> {
        let device = self.model.device();
        let Draws { t, noise, keep } = draws;
        let noise = noise.narrow(1, 0, x0.size()[1]);
        let x_t = self.diffusion.q_sample(x0, t, &noise);
        let pred = self.model.forward_btf(
            &x_t,
            &self.diffusion.model_timesteps(t),
            emb,
            Some(keep),
            Some(mask),
            true,
        );
        let simple = masked_l2(x0, &pred, mask).mean(Kind::Float);
        let cfg = self.model.config().clone();
        let mut total = simple.shallow_clone();
        let mut terms = LossTerms {
            simple: simple.double_value(&[]),
            ..Default::default()
        };
        if cfg.lambda_rcxyz > 0.0 || cfg.lambda_vel > 0.0 || cfg.lambda_fc > 0.0 {
            let (bb, tt, _) = x0.size3()?;
            let j = self.skeleton.num_joints() as i64;
            let gt = recover_from_ric(&self.normalizer.denormalize(x0), self.skeleton); // [B, T, J, 3]
            let pr = recover_from_ric(&self.normalizer.denormalize(&pred), self.skeleton);
            if cfg.lambda_rcxyz > 0.0 {
                let l = masked_l2(
                    &gt.reshape([bb, tt, j * 3]),
                    &pr.reshape([bb, tt, j * 3]),
                    mask,
                )
                .mean(Kind::Float);
                terms.xyz = l.double_value(&[]);
                total = total + l * cfg.lambda_rcxyz;
            }
            if tt > 1 {
                let m1 = mask.narrow(1, 1, tt - 1);
                let vel = |x: &Tensor| x.narrow(1, 1, tt - 1) - x.narrow(1, 0, tt - 1);
                let (gv, pv) = (vel(&gt), vel(&pr)); // [B, T-1, J, 3]
                if cfg.lambda_vel > 0.0 {
                    let l = masked_l2(
                        &gv.reshape([bb, tt - 1, j * 3]),
                        &pv.reshape([bb, tt - 1, j * 3]),
                        &m1,
                    )
                    .mean(Kind::Float);
                    terms.vel = l.double_value(&[]);
                    total = total + l * cfg.lambda_vel;
                }
                if cfg.lambda_fc > 0.0 {
                    // Feet that the ground truth keeps still (speed <= 1 cm/frame) must not move.
                    let feet = Tensor::from_slice(&foot_joints(self.skeleton).map(|i| i as i64))
                        .to_device(device);
                    let gf = gv.index_select(2, &feet);
                    let pf = pv.index_select(2, &feet);
                    let contact = gf
                        .norm_scalaropt_dim(2.0, [3], true)
                        .le(0.01)
                        .to_kind(Kind::Float);
                    let pf = (pf * contact).reshape([bb, tt - 1, 12]);
                    let l = masked_l2(&pf, &pf.zeros_like(), &m1).mean(Kind::Float);
                    terms.fc = l.double_value(&[]);
                    total = total + l * cfg.lambda_fc;
                }
            }
        }
        terms.loss = total.double_value(&[]);
        Ok((total, terms))
    }

    /// One optimisation step on a random batch (in length-sorted micro-batches, see
    /// [`TrainOptions::micro_batch`]; the draws are made for the whole batch first, so the split
    /// changes nothing but rounding). Returns the batch-mean losses.
    pub fn train_step(&mut self, data: &Dataset) -> anyhow::Result<LossTerms> {
        let Batch {
            x0,
            mask,
            lengths,
            texts,
        } = self.batch(data)?;
        let refs: Vec<&str> = texts.iter().map(String::as_str).collect();
        let emb = self.text.encode(&refs)?.to_device(self.model.device());
        let b = lengths.len();
        let split = self.opts.micro_batch > 0
            && self.opts.micro_batch < b
            && self.model.config().mask_frames;
        if split && self.opts.workers > 1 {
            return self.step_in_parallel(&x0, &mask, &lengths, &emb);
        }
        let draws = self.draw(&x0);
        self.opt.zero_grad();
        if !split {
            let (loss, terms) = self.losses_given(&x0, &mask, &emb, &draws)?;
            anyhow::ensure!(
                terms.loss.is_finite(),
                "loss became {} at step {}",
                terms.loss,
                self.opt.step
            );
            loss.backward();
            self.opt.step();
            return Ok(terms);
        }
        let mut total = LossTerms::default();
        for Chunk {
            idx: it,
            len,
            weight: w,
        } in length_sorted_chunks(lengths.as_slice(), self.opts.micro_batch, x0.device())
        {
            let xc = x0.index_select(0, &it).narrow(1, 0, len);
            let mc = mask.index_select(0, &it).narrow(1, 0, len);
            let (loss, terms) =
                self.losses_given(&xc, &mc, &emb.index_select(0, &it), &draws.select(&it))?;
            anyhow::ensure!(
                terms.loss.is_finite(),
                "loss became {} at step {}",
                terms.loss,
                self.opt.step
            );
            (loss * w).backward();
            total.add_weighted(&terms, w);
        }
        self.opt.step();
        Ok(total)
    }

    /// [`TrainOptions::workers`] threads take the micro-batches round-robin; each returns the
    /// gradient of its weighted losses (`run_backward`, nothing accumulated into the shared
    /// parameters), and the update sums them in worker order.
    /// The draws differ from the serial path's: timesteps and text keep come from the step's
    /// stream as there, the noise from one seed per micro-batch (drawn by its worker, for its own
    /// frames only), the dropout masks from one seed per micro-batch.
    fn step_in_parallel(
        &mut self,
        x0: &Tensor,
        mask: &Tensor,
        lengths: &[usize],
        emb: &Tensor,
    ) -> anyhow::Result<LossTerms> {
        let device = self.model.device();
        let b = lengths.len();
        let t = self
            .rng
            .randint(self.diffusion.num_steps() as i64, b, device);
        let keep = self.model.net.random_cond_keep(b as i64, device);
        let parts: Vec<MicroBatch> = length_sorted_chunks(lengths, self.opts.micro_batch, device)
            .into_iter()
            .map(
                |Chunk {
                     idx: it,
                     len,
                     weight,
                 }| MicroBatch {
                    x0: x0.index_select(0, &it).narrow(1, 0, len),
                    mask: mask.index_select(0, &it).narrow(1, 0, len),
                    emb: emb.index_select(0, &it),
                    t: t.index_select(0, &it),
                    keep: keep.index_select(0, &it),
                    noise_seed: self.rng.seed(),
                    dropout_seed: crate::model::layers::draw_seed(),
                    weight,
                },
            )
            .collect();
        let params = self.opt.parameters();
        let workers = self.opts.workers.min(parts.len()).max(1);
        let step = self.opt.step;
        let (me, parts_ref, params_ref) = (Shared(&*self), Shared(&parts), Shared(&params));
        let results: Vec<anyhow::Result<(Vec<Tensor>, LossTerms)>> = std::thread::scope(|s| {
            let handles: Vec<_> = (0..workers)
                .map(|k| {
                    let (me, parts, params) = (&me, &parts_ref, &params_ref);
                    s.spawn(move || -> anyhow::Result<(Vec<Tensor>, LossTerms)> {
                        // OpenMP's thread count is per thread: a new thread would get one per core.
                        tch::set_num_threads(1);
                        let mut grads = Vec::new();
                        let mut terms = LossTerms::default();
                        for part in parts.0.iter().skip(k).step_by(workers) {
                            let noise = NoiseRng::new(part.noise_seed)
                                .randn(&part.x0.size(), part.x0.device());
                            let draws = Draws {
                                t: part.t.shallow_clone(),
                                noise,
                                keep: part.keep.shallow_clone(),
                            };
                            let (loss, t) =
                                crate::model::layers::with_dropout_seed(part.dropout_seed, || {
                                    me.0.losses_given(&part.x0, &part.mask, &part.emb, &draws)
                                })?;
                            anyhow::ensure!(
                                t.loss.is_finite(),
                                "loss became {} at step {step}",
                                t.loss
                            );
                            let g =
                                Tensor::run_backward(&[loss * part.weight], params.0, false, false);
                            grads = add_grads(grads, g);
                            terms.add_weighted(&t, part.weight);
                        }
                        Ok((grads, terms))
                    })
                })
                .collect();
            handles
                .into_iter()
                .map(|h| h.join().expect("a training worker panicked"))
                .collect()
        });
        let mut total = LossTerms::default();
        let mut grads: Vec<Tensor> = Vec::new();
        for r in results {
            let (g, t) = r?;
            total.add_weighted(&t, 1.0);
            grads = add_grads(grads, g);
        }
        self.opt.step_with(&grads);
        Ok(total)
    }

    /// Steps taken so far.
    pub fn step(&self) -> u64 {
        self.opt.step as u64
    }

    /// Device of the model.
    pub fn device(&self) -> Device {
        self.model.device()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::dataset::{Caption, Sample, Split};
    use crate::motion::skeleton::T2M;
    use std::sync::Arc;

    /// A deterministic stand-in for MiniLM: the embedding depends on the text's bytes.
    struct HashText;
    impl TextEncoder for HashText {
        fn encode(&self, texts: &[&str]) -> anyhow::Result<Tensor> {
            let rows: Vec<Tensor> = texts
                .iter()
                .map(|t| {
                    let h = t.bytes().fold(7f64, |a, c| a * 1.3 + c as f64) % 10.0;
                    (Tensor::arange(8, (Kind::Float, Device::Cpu)) * h * 0.1).sin()
                })
                .collect();
            Ok(Tensor::stack(&rows, 0))
        }
        fn dim(&self) -> i64 {
            8
        }
        fn name(&self) -> &str {
            "hash"
        }
    }

    fn dataset() -> Dataset {
        let f = T2M.feature_dim();
        let samples = (0..6)
            .map(|k| {
                let t = 20 + 13 * k;
                let m = ndarray::Array2::from_shape_fn((t, f), |(i, j)| {
                    ((i as f32) * 0.05 + j as f32 * 0.3 + k as f32).sin() * 0.2
                });
                let cap = Caption {
                    text: format!("motion {k}"),
                    tokens: vec![],
                    start_s: 0.0,
                    end_s: 0.0,
                };
                Sample {
                    name: format!("m{k}"),
                    motion: Arc::new(m),
                    frames: 0..t,
                    captions: vec![cap],
                }
            })
            .collect();
        Dataset {
            root: "mem".into(),
            skeleton: &T2M,
            split: Split::Train,
            samples,
            normalizer: Normalizer::new(&vec![0.0; f], &vec![0.5; f]).unwrap(),
            skipped: 0,
        }
    }

    fn trainer(model: Mdm, micro_batch: usize) -> Trainer {
        trainer_with(model, micro_batch, 1)
    }

    fn trainer_with(model: Mdm, micro_batch: usize, workers: usize) -> Trainer {
        let data = dataset();
        let opts = TrainOptions {
            batch: 8,
            micro_batch,
            seed: 3,
            workers,
            ..Default::default()
        };
        Trainer::new(
            model,
            Box::new(HashText),
            data.normalizer.clone(),
            &T2M,
            opts,
        )
        .unwrap()
    }

    /// A tiny `small`-like model without random draws from libtorch's global generator (no
    /// dropout, no dropped captions): the tests running beside these use it too.
    fn tiny_config() -> Config {
        Config {
            latent_dim: 16,
            ff_size: 32,
            num_layers: 2,
            text_dim: 8,
            dropout: 0.0,
            attention_dropout: 0.0,
            cond_mask_prob: 0.0,
            diffusion_steps: 10,
            ..Config::small()
        }
    }

    #[test]
    fn parallel_workers_are_reproducible_and_sum_every_micro_batch() {
        // The per-thread dropout mask seeds are tested in model::layers.
        let cfg = tiny_config();
        tch::manual_seed(0);
        let init = Mdm::new(&cfg, Device::Cpu).unwrap();
        let data = dataset();
        // Same chunks (micro-batches of 2: four of them) and draws; 2 or 4 threads take them.
        let run = |workers: usize| {
            let mut m = Mdm::new(&cfg, Device::Cpu).unwrap();
            m.vs.copy(&init.vs).unwrap();
            let mut tr = trainer_with(m, 2, workers);
            for step in 0..2 {
                tch::manual_seed(100 + step);
                tr.train_step(&data).unwrap();
            }
            let mut w = tr.model.vs.variables().into_iter().collect::<Vec<_>>();
            w.sort_by(|a, b| a.0.cmp(&b.0));
            w
        };
        let (a, b, c) = (run(2), run(2), run(4));
        let mut moved = 0;
        for (((name, wa), (_, wb)), (_, wc)) in a.iter().zip(&b).zip(&c) {
            assert_eq!(wa, wb, "{name}: two runs with the same seeds differ");
            // Only the summation order differs; AdamW turns rounding of near-zero gradients into
            // updates of up to ~lr (1e-4), so the bound is a fifth of one step's move (a dropped
            // or doubled micro-batch moves weights by ~lr).
            let diff = (wa - wc).abs().max().double_value(&[]);
            assert!(diff <= 2e-5, "{name}: 2 and 4 workers differ by {diff}");
            let init_w = &init.vs.variables()[name];
            moved += ((wa - init_w).abs().max().double_value(&[]) > 0.0) as usize;
        }
        assert!(moved > 10, "only {moved} parameters moved");
    }

    #[test]
    fn micro_batches_give_the_whole_batch_gradient() {
        let cfg = Config {
            lambda_rcxyz: 1.0,
            lambda_vel: 1.0,
            lambda_fc: 1.0,
            ..tiny_config()
        };
        tch::manual_seed(0);
        let a = Mdm::new(&cfg, Device::Cpu).unwrap();
        let mut b = Mdm::new(&cfg, Device::Cpu).unwrap();
        b.vs.copy(&a.vs).unwrap();
        let data = dataset();
        let (mut whole, mut split) = (trainer(a, 0), trainer(b, 3));
        let (lw, ls) = (
            whole.train_step(&data).unwrap(),
            split.train_step(&data).unwrap(),
        );
        assert!(
            lw.xyz > 0.0 && lw.vel > 0.0,
            "geometric losses take part: {lw:?}"
        );
        for (x, y) in [
            (lw.loss, ls.loss),
            (lw.simple, ls.simple),
            (lw.xyz, ls.xyz),
            (lw.vel, ls.vel),
            (lw.fc, ls.fc),
        ] {
            assert!(
                (x - y).abs() <= 1e-5 * x.abs().max(1e-3),
                "losses differ: {lw:?} vs {ls:?}"
            );
        }
        let (va, vb) = (whole.model.vs.variables(), split.model.vs.variables());
        let mut checked = 0;
        for (name, p) in &va {
            let (ga, gb) = (p.grad(), vb[name].grad());
            if !ga.defined() {
                continue;
            }
            let scale = ga.abs().max().double_value(&[]).max(1e-6);
            let diff = (&ga - &gb).abs().max().double_value(&[]);
            assert!(
                diff <= 1e-4 * scale,
                "{name}: gradients differ by {diff} (scale {scale})"
            );
            checked += 1;
        }
        assert!(checked > 10, "only {checked} gradients compared");
    }
}
