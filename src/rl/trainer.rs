//! One ReinDiffuse update (paper, Fig. 2 and Sec. 4.2-4.4).
//!
//! For a data batch: sample `t`, `x_t = q_sample(x0, t)`; the behaviour policy (the frozen
//! pretrained MDM) predicts the mean and samples actions `a = mu + sigma v`; frame rewards are
//! computed on the joints of `a`; then the RL policy is updated for `inner_epochs` on those
//! samples with `L = L_PPO(r_i = pi_RL(a_i) / pi_PT(a_i)) + lambda L_simple`.
//!
//! Both policies run without dropout, so the ratio is exactly 1 while their weights agree.
use super::config::{Behaviour, FinetuneConfig, LogProbDims, Method, States};
use super::policy::GaussianPolicy;
use super::ppo::{normalise_rewards, ppo_clip_loss, PpoStats};
use super::rewards::{frame_rewards, RewardParts};
use crate::diffusion::{masked_l2, GaussianDiffusion, NoiseRng};
use crate::eval::physical::{physical_metrics, PhysicalMetrics};
use crate::model::checkpoint::{save_normalizer, Checkpoint};
use crate::model::Mdm;
use crate::motion::io::write_atomic;
use crate::motion::{
    batch::sample_batch, dataset::Dataset, padding::MAX_FRAMES, recover::recover_from_ric,
};
use crate::optim::{clip_grad_norm, AdamW};
use crate::text::TextEncoder;
use anyhow::{ensure, Context};
use serde::{Deserialize, Serialize};
use std::path::Path;
use tch::{Kind, Tensor};

/// What one outer step measured (means over valid frames; losses of the last inner epoch).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct StepStats {
    /// The outer step (1-based).
    pub step: u64,
    /// The RL policy's mean sliding reward before the update.
    pub reward_sliding: f64,
    /// Its mean floating reward.
    pub reward_floating: f64,
    /// Its mean penetration reward.
    pub reward_penetration: f64,
    /// Its mean clipping reward.
    pub reward_clipping: f64,
    /// Its mean total reward.
    pub reward_total: f64,
    /// `L_RL + lambda L_simple`.
    pub loss: f64,
    /// The RL loss (PPO surrogate, or reward-grad cost + anchor).
    pub l_ppo: f64,
    /// MDM's L_simple on the data's noised motions.
    pub l_simple: f64,
    /// The importance ratios' statistics.
    #[serde(flatten)]
    pub ppo: PpoStats,
    /// Wall-clock seconds of the run when the step ended (over resumes; set by the caller).
    pub secs: f64,
    /// `reward-grad`: the L2 between the RL and the frozen policy means (0 for PPO).
    pub l_anchor: f64,
    /// `reward-grad`: the physical cost of the RL policy's x0, metres per frame (0 for PPO).
    pub cost_m: f64,
    /// Gradient norm of the RL term (PPO surrogate, or reward-grad cost + anchor) and of
    /// `lambda * L_simple`, before clipping: their ratio is what lambda trades.
    pub grad_norm_rl: f64,
    /// See `grad_norm_rl`.
    pub grad_norm_simple: f64,
}

/// What a PPO step samples before it learns ([`ReinDiffuse::rollout`]): the batch, its noised
/// states and conditioning, each repeated `group_size` times, the behaviour policy's actions
/// with their log-likelihoods, and the actions' advantages.
struct Rollout {
    /// The batch's normalised motions `[B, T, F]` and valid-frame mask `[B, T]`.
    x0: Tensor,
    mask: Tensor,
    /// The data's noised motions and their timesteps (L_simple's inputs).
    xd_t: Tensor,
    td: Tensor,
    /// Caption embeddings and the classifier-free keep flags.
    emb: Tensor,
    keep: Tensor,
    /// The RL states, timesteps, embeddings, keep flags and mask, `group_size` per state.
    xg: Tensor,
    tg: Tensor,
    eg: Tensor,
    kg: Tensor,
    mg: Tensor,
    /// `mg` as floats.
    mgf: Tensor,
    /// The feature channels the log-likelihood covers.
    dims: (i64, i64),
    /// The sampled actions and their log-likelihoods under the behaviour policy.
    actions: Tensor,
    logp_b: Tensor,
    /// Per-frame advantages of the actions.
    rewards: Tensor,
}

impl StepStats {
    /// Column names of `log.csv`, in [`StepStats::values`] order.
    pub const COLUMNS: [&'static str; 19] = [
        "step",
        "reward_sliding",
        "reward_floating",
        "reward_penetration",
        "reward_clipping",
        "reward_total",
        "loss",
        "l_ppo",
        "l_simple",
        "clip_fraction",
        "approx_kl",
        "ratio_mean",
        "ratio_min",
        "ratio_max",
        "secs",
        "l_anchor",
        "cost_m",
        "grad_norm_rl",
        "grad_norm_simple",
    ];

    /// The row of `log.csv`.
    pub fn values(&self) -> [f64; 19] {
        let p = &self.ppo;
        [
            self.step as f64,
            self.reward_sliding,
            self.reward_floating,
            self.reward_penetration,
            self.reward_clipping,
            self.reward_total,
            self.loss,
            self.l_ppo,
            self.l_simple,
            p.clip_fraction,
            p.approx_kl,
            p.ratio_mean,
            p.ratio_min,
            p.ratio_max,
            self.secs,
            self.l_anchor,
            self.cost_m,
            self.grad_norm_rl,
            self.grad_norm_simple,
        ]
    }

    /// The inverse of [`StepStats::values`]; columns missing from older logs read as 0.
    pub fn from_values(v: &[f64]) -> Self {
        let v: [f64; 19] = std::array::from_fn(|i| v.get(i).copied().unwrap_or(0.0));
        let ppo = PpoStats {
            clip_fraction: v[9],
            approx_kl: v[10],
            ratio_mean: v[11],
            ratio_min: v[12],
            ratio_max: v[13],
        };
        StepStats {
            step: v[0] as u64,
            reward_sliding: v[1],
            reward_floating: v[2],
            reward_penetration: v[3],
            reward_clipping: v[4],
            reward_total: v[5],
            loss: v[6],
            l_ppo: v[7],
            l_simple: v[8],
            ppo,
            secs: v[14],
            l_anchor: v[15],
            cost_m: v[16],
            grad_norm_rl: v[17],
            grad_norm_simple: v[18],
        }
    }
}

/// `finetune_state.json`: where a run stands, so `--resume` continues exactly.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct FinetuneState {
    /// Outer steps completed.
    pub step: u64,
    /// The pretrained checkpoint the behaviour policy comes from.
    pub pretrained: String,
    /// The run's configuration.
    pub config: FinetuneConfig,
}

impl FinetuneState {
    /// The state saved in the checkpoint folder `out`.
    pub fn read(out: &Path) -> anyhow::Result<Self> {
        let path = out.join(STATE_FILE);
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("--resume: reading {}", path.display()))?;
        serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))
    }
}

/// The config a fine-tuning run in `out` was saved with (its `.old` copy if a save was cut
/// short), the base of `finetune --resume` without `--config`.
pub fn saved_config(out: &Path) -> anyhow::Result<FinetuneConfig> {
    let dir = crate::motion::io::recover_dir(out)
        .with_context(|| format!("--resume: no checkpoint at {}", out.display()))?;
    Ok(FinetuneState::read(&dir)?.config)
}

/// File names inside a fine-tuning checkpoint (besides the model's own files).
pub const STATE_FILE: &str = "finetune_state.json";
pub use crate::model::OPTIMIZER_FILE;
/// The behaviour policy's weights, saved when it is refreshed (not `frozen`).
pub const BEHAVIOUR_FILE: &str = "behaviour.safetensors";

/// The fine-tuning state: RL policy (with its data statistics and text encoder), behaviour
/// policy, optimizer and schedule.
pub struct ReinDiffuse {
    /// The RL policy being updated, with its normaliser, text encoder and skeleton.
    pub rl: Checkpoint,
    /// The behaviour policy that samples actions (the frozen pretrained MDM).
    pub behaviour: Mdm,
    /// The RL policy's optimizer.
    pub opt: AdamW,
    /// The noise schedule.
    pub diffusion: GaussianDiffusion,
    /// The Gaussian policy around the model's mean (Eq. 3).
    pub policy: GaussianPolicy,
    /// The run's configuration.
    pub cfg: FinetuneConfig,
    /// Outer steps completed.
    pub step: u64,
}

impl ReinDiffuse {
    /// Starts from the pretrained checkpoint `dir`: the RL policy and the frozen behaviour policy
    /// both load its weights.
    pub fn new(dir: &Path, cfg: FinetuneConfig, device: tch::Device) -> anyhow::Result<Self> {
        let rl = Checkpoint::load(dir, device)?;
        let behaviour = Mdm::load(dir, device)
            .with_context(|| format!("loading the behaviour policy from {}", dir.display()))?;
        Self::from_parts(rl, behaviour, cfg)
    }

    /// Continues the run saved in `out` (RL weights, optimizer moments, step, and the behaviour
    /// policy: `pretrained` when frozen, the saved refresh otherwise).
    pub fn resume(
        out: &Path,
        pretrained: &Path,
        cfg: FinetuneConfig,
        device: tch::Device,
    ) -> anyhow::Result<Self> {
        let state = FinetuneState::read(out)?;
        let rl = Checkpoint::load(out, device)?;
        let mut behaviour = Mdm::load(pretrained, device)?;
        let saved = out.join(BEHAVIOUR_FILE);
        if cfg.behaviour != Behaviour::Frozen && saved.exists() {
            behaviour
                .vs
                .load(&saved)
                .with_context(|| format!("loading {}", saved.display()))?;
        }
        let mut me = Self::from_parts(rl, behaviour, cfg)?;
        me.opt.load(&out.join(OPTIMIZER_FILE))?;
        me.step = state.step;
        Ok(me)
    }

    fn from_parts(
        mut rl: Checkpoint,
        mut behaviour: Mdm,
        cfg: FinetuneConfig,
    ) -> anyhow::Result<Self> {
        cfg.validate()?;
        // Tuned for the guided sampler at `policy_guidance`: that is the checkpoint's default
        // (saved with its config).
        let guidance = cfg
            .guidance_param
            .or((cfg.policy_guidance != 1.0).then_some(cfg.policy_guidance));
        if let Some(g) = guidance {
            rl.model.set_guidance_param(g);
        }
        ensure!(
            behaviour.config().same_network(rl.model.config()),
            "the behaviour and RL policies have different architectures"
        );
        behaviour.vs.freeze();
        let mut opt = AdamW::new(&rl.model.vs, cfg.lr, cfg.weight_decay);
        opt.betas = cfg.betas;
        opt.eps = cfg.eps;
        let diffusion = GaussianDiffusion::cosine(rl.model.config().diffusion_steps);
        let policy = GaussianPolicy::new(cfg.sigma);
        Ok(ReinDiffuse {
            rl,
            behaviour,
            opt,
            diffusion,
            policy,
            cfg,
            step: 0,
        })
    }

    /// Writes a complete checkpoint into `dir` (a fresh folder: use it inside
    /// [`crate::motion::io::write_dir_atomic`]). Refuses to save non-finite weights.
    pub fn save(&self, dir: &Path, pretrained: &Path) -> anyhow::Result<()> {
        ensure!(
            self.weights_finite(),
            "refusing to save non-finite weights at step {}",
            self.step
        );
        self.rl.model.save(dir)?;
        save_normalizer(&self.rl.normalizer, dir)?;
        self.opt.save(&dir.join(OPTIMIZER_FILE))?;
        if self.cfg.behaviour != Behaviour::Frozen {
            self.behaviour.vs.save(dir.join(BEHAVIOUR_FILE))?;
        }
        let state = FinetuneState {
            step: self.step,
            pretrained: pretrained.display().to_string(),
            config: self.cfg.clone(),
        };
        write_atomic(
            dir.join(STATE_FILE),
            serde_json::to_string_pretty(&state)?.as_bytes(),
        )
    }

    /// Whether every RL weight is finite.
    pub fn weights_finite(&self) -> bool {
        tch::no_grad(|| {
            self.rl
                .model
                .vs
                .trainable_variables()
                .iter()
                .all(|p| p.isfinite().all().int64_value(&[]) != 0)
        })
    }

    /// The random stream of outer step `step`: batches, timesteps and action noise depend only on
    /// the seed and the step, so `--resume` continues exactly.
    pub(super) fn rng_for_step(&self, step: u64) -> NoiseRng {
        NoiseRng::new(self.cfg.seed ^ step.wrapping_add(1).wrapping_mul(0x9E37_79B9_7F4A_7C15))
    }

    /// One outer step on a random batch of `data`: sample actions, score them (`rollout`), and
    /// update the RL policy for `inner_epochs` (`update`). Fails (changing nothing
    /// more) if a loss is not finite.
    pub fn train_step(&mut self, data: &Dataset) -> anyhow::Result<StepStats> {
        if self.cfg.method == Method::RewardGrad {
            return self.reward_grad_step(data);
        }
        let mut rng = self.rng_for_step(self.step);
        let rollout = self.rollout(data, &mut rng)?;
        let stats = self.update(&rollout)?;
        self.step += 1;
        if let Behaviour::RefreshEvery(n) = self.cfg.behaviour {
            if self.step.is_multiple_of(n) {
                tch::no_grad(|| self.behaviour.vs.copy(&self.rl.model.vs))
                    .context("refreshing the behaviour policy")?;
            }
        }
        Ok(stats)
    }

    /// The sampling half of a PPO step: a batch and its states, `group_size` actions per state
    /// from the behaviour policy with their log-likelihoods (Eq. 3), and the actions' rewards
    /// (Eqs. 4-7) as advantages. Draws from `rng` in a fixed order, so `--resume` continues
    /// exactly.
    fn rollout(&self, data: &Dataset, rng: &mut NoiseRng) -> anyhow::Result<Rollout> {
        let device = self.rl.model.device();
        let cfg = &self.cfg;
        let (batch, emb) = self.draw_batch(data, rng)?;
        let (x0, mask) = (batch.x0, batch.mask);
        // L_simple always learns from the data's noised x0; the RL states are those or a late
        // state of the behaviour policy's own guided chain (`states: chain`).
        let (xd_t, td) = self.draw_noised(&x0, rng);
        let (x_t, tm) = match cfg.states {
            States::Data => (xd_t.shallow_clone(), td.shallow_clone()),
            States::Chain => {
                let (x, t, _) = self.draw_late_state(self.sampler(), &emb, &mask, rng)?;
                (x, t)
            }
        };
        let keep = self.draw_keep(x0.size()[0], rng);

        // `group_size` actions per state (DDPO-style groups): every per-state tensor repeated.
        let k = cfg.group_size.max(1) as i64;
        let rep = |x: &Tensor| x.repeat_interleave_self_int(k, 0, None);
        let (xg, tg, eg, kg, mg) = (rep(&x_t), rep(&tm), rep(&emb), rep(&keep), rep(&mask));
        let mgf = mg.to_kind(Kind::Float);
        let dims = self.logprob_dims();

        // Behaviour policy: mean, actions, their log-likelihoods (Eq. 3). `Single` samples from
        // the RL policy itself (the ablation without importance sampling).
        let (actions, logp_b) = tch::no_grad(|| {
            let (mu, _) = policy_mean(self.sampler(), &xg, &tg, &eg, &kg, &mg, cfg.policy_guidance);
            let v = rng.randn(&mu.size(), device);
            let a = self.policy.sample(&mu, &v);
            let lp = self.log_prob(&a, &mu, &mgf, &dims);
            (a, lp)
        });

        // Rewards on the joints of the actions (Eqs. 4-7).
        let rewards = tch::no_grad(|| {
            let parts = self.score(&actions, &mgf);
            if k > 1 {
                group_advantages(&parts.total, &mgf, k)
            } else if cfg.normalise_rewards {
                normalise_rewards(&parts.total, &mgf)
            } else {
                parts.total
            }
        });
        Ok(Rollout {
            x0,
            mask,
            xd_t,
            td,
            emb,
            keep,
            xg,
            tg,
            eg,
            kg,
            mg,
            mgf,
            dims,
            actions,
            logp_b,
            rewards,
        })
    }

    /// The policy the actions are sampled from: the behaviour policy, or with `Single` the RL
    /// policy itself.
    fn sampler(&self) -> &Mdm {
        if self.cfg.behaviour == Behaviour::Single {
            &self.rl.model
        } else {
            &self.behaviour
        }
    }

    /// The frame rewards (Eqs. 4-7) of normalised features `x` on the valid frames `m`.
    fn score(&self, x: &Tensor, m: &Tensor) -> RewardParts {
        let skel = self.rl.skeleton;
        let feats = self.rl.normalizer.denormalize(x);
        let joints = recover_from_ric(&feats, skel);
        let fc = skel.feature_dim() as i64;
        let contacts = feats.narrow(-1, fc - 4, 4);
        frame_rewards(&joints, Some(&contacts), m, skel, &self.cfg.rewards)
    }

    /// The learning half of a PPO step: `inner_epochs` updates of the RL policy on one rollout,
    /// each with the clipped surrogate (Eq. 8; plain policy gradient with `Single`) plus
    /// `lambda` L_simple on the data's noised motions. The stats are the last epoch's losses and
    /// the RL policy's own reward before the update.
    fn update(&mut self, r: &Rollout) -> anyhow::Result<StepStats> {
        let cfg = self.cfg.clone();
        let epochs = if cfg.behaviour == Behaviour::Single {
            1
        } else {
            cfg.inner_epochs
        };
        let mut stats = StepStats {
            step: self.step + 1,
            ..Default::default()
        };
        for epoch in 0..epochs {
            let (mu, _) = policy_mean(
                &self.rl.model,
                &r.xg,
                &r.tg,
                &r.eg,
                &r.kg,
                &r.mg,
                cfg.policy_guidance,
            );
            if epoch == 0 {
                // The RL policy's own reward: its mean before this step's update.
                let own = tch::no_grad(|| self.score(&mu.detach(), &r.mgf).means(&r.mgf));
                [
                    stats.reward_sliding,
                    stats.reward_floating,
                    stats.reward_penetration,
                    stats.reward_clipping,
                    stats.reward_total,
                ] = own;
            }
            let logp = self.log_prob(&r.actions, &mu, &r.mgf, &r.dims);
            let (l_rl, ppo) = if cfg.behaviour == Behaviour::Single {
                // Plain policy gradient: -E[log pi(a) R] over valid frames.
                let n = r.mgf.sum(Kind::Float).clamp_min(1.0);
                let l = -(&logp * &r.rewards * &r.mgf).sum(Kind::Float) / n;
                (
                    l,
                    PpoStats {
                        ratio_mean: 1.0,
                        ratio_min: 1.0,
                        ratio_max: 1.0,
                        ..Default::default()
                    },
                )
            } else {
                ppo_clip_loss(&logp, &r.logp_b, &r.rewards, &r.mgf, cfg.gamma)
            };
            let x0_cond = self.rl.model.forward_btf(
                &r.xd_t,
                &r.td,
                &r.emb,
                Some(&r.keep),
                Some(&r.mask),
                false,
            );
            let l_simple = masked_l2(&x0_cond, &r.x0, &r.mask).mean(Kind::Float);
            let (v_rl, v_simple) = (l_rl.double_value(&[]), l_simple.double_value(&[]));
            let value = v_rl + cfg.lambda * v_simple;
            ensure!(
                value.is_finite(),
                "loss became {value} at step {} (L_PPO {v_rl}, L_simple {v_simple})",
                self.step + 1
            );
            let (g_rl, g_simple) = backward_two(
                &mut self.opt,
                &self.rl.model.vs,
                &l_rl,
                &(&l_simple * cfg.lambda),
            );
            if cfg.grad_clip > 0.0 {
                clip_grad_norm(&self.rl.model.vs, cfg.grad_clip);
            }
            self.opt.step();
            stats.loss = value;
            stats.l_ppo = v_rl;
            stats.l_simple = v_simple;
            stats.ppo = ppo;
            stats.grad_norm_rl = g_rl;
            stats.grad_norm_simple = g_simple;
        }
        Ok(stats)
    }

    /// A training batch of `data` (the step's stream) and its captions' embeddings.
    pub fn draw_batch(
        &self,
        data: &Dataset,
        rng: &mut NoiseRng,
    ) -> anyhow::Result<(crate::motion::batch::Batch, Tensor)> {
        let device = self.rl.model.device();
        let batch = sample_batch(
            data,
            &self.rl.normalizer,
            self.cfg.batch_size,
            MAX_FRAMES,
            || rng.uniform(),
            device,
        )?;
        let texts: Vec<&str> = batch.texts.iter().map(String::as_str).collect();
        let emb = self.rl.text.encode(&texts)?.to_device(device);
        Ok((batch, emb))
    }

    /// `q_sample(x0, t)` at timesteps uniform in `[t_min, t_max]`, and the model-facing `t`.
    pub(super) fn draw_noised(&self, x0: &Tensor, rng: &mut NoiseRng) -> (Tensor, Tensor) {
        let t_hi = (self.cfg.t_max as usize).min(self.diffusion.num_steps() - 1) as i64;
        let t_lo = self.cfg.t_min.min(t_hi);
        let t = rng.randint(t_hi - t_lo + 1, x0.size()[0] as usize, x0.device()) + t_lo;
        let noise = rng.randn(&x0.size(), x0.device());
        (
            self.diffusion.q_sample(x0, &t, &noise),
            self.diffusion.model_timesteps(&t),
        )
    }

    /// Text keep factors `[B]`: conditioning dropped as in MDM training (the same draw for both
    /// policies), from the step's stream rather than libtorch's global generator so that
    /// resuming is exact.
    pub(super) fn draw_keep(&self, b: i64, rng: &mut NoiseRng) -> Tensor {
        let p_drop = self.rl.model.config().cond_mask_prob;
        let keep: Vec<f32> = (0..b)
            .map(|_| if rng.uniform() < p_drop { 0.0 } else { 1.0 })
            .collect();
        Tensor::from_slice(&keep).to_device(self.rl.model.device())
    }

    /// The respaced schedule of the sampling chain the states come from (`sample_steps`).
    pub fn chain_schedule(&self, model: &Mdm) -> anyhow::Result<GaussianDiffusion> {
        let trained = model.config().diffusion_steps;
        GaussianDiffusion::cosine_respaced(trained, self.cfg.sample_steps.min(trained))
    }

    /// A late state of `model`'s guided chain (`sample_steps` respaced steps at the sampling
    /// guidance), stopped at a step uniform among the last `late_steps`: `(x_k, model t_k, k)`.
    pub(super) fn draw_late_state(
        &self,
        model: &Mdm,
        emb: &Tensor,
        mask: &Tensor,
        rng: &mut NoiseRng,
    ) -> anyhow::Result<(Tensor, Tensor, usize)> {
        let chain = self.chain_schedule(model)?;
        let late = self.cfg.late_steps.clamp(1, chain.num_steps());
        let k = ((rng.uniform() * late as f64) as usize).min(late - 1);
        let shape = [mask.size()[0], mask.size()[1], model.config().input_feats()];
        let x = super::reward_grad::chain_state(
            model,
            &chain,
            emb,
            mask,
            &shape,
            self.sampling_guidance(),
            k,
            rng,
        );
        Ok((
            x,
            chain.model_timesteps(&Tensor::full(
                [shape[0]],
                k as i64,
                (Kind::Int64, model.device()),
            )),
            k,
        ))
    }

    /// The guidance the fine-tuned model samples with (`guidance_param`, else `policy_guidance`).
    pub fn sampling_guidance(&self) -> f64 {
        self.cfg.guidance_param.unwrap_or(
            self.cfg
                .policy_guidance
                .max(self.rl.model.config().guidance_param),
        )
    }

    /// The feature dimensions the log-probability runs over: all, or the ones the rewards see
    /// (root rotation and linear velocity, root height, joint positions: what `recover_from_ric`
    /// reads), `[start, end)`.
    fn logprob_dims(&self) -> (i64, i64) {
        let l = crate::motion::features::FeatureLayout::of(self.rl.skeleton);
        match self.cfg.logprob_dims {
            LogProbDims::All => (0, l.dim as i64),
            LogProbDims::Seen => (l.root_rot_vel.start as i64, l.ric.end as i64),
        }
    }

    /// Per-frame log-probability over `dims`, summed (the paper) or averaged over them.
    fn log_prob(&self, a: &Tensor, mu: &Tensor, mask: &Tensor, dims: &(i64, i64)) -> Tensor {
        let (s, e) = *dims;
        let lp =
            self.policy
                .frame_log_prob(&a.narrow(-1, s, e - s), &mu.narrow(-1, s, e - s), mask);
        if self.cfg.logprob_mean {
            lp / (e - s) as f64
        } else {
            lp
        }
    }

    /// Physical metrics of motions generated by the RL policy with full ancestral sampling
    /// (plain x0 predictions, as at inference): the mean over one motion per `(text, length)`.
    pub fn evaluate_physics(
        &self,
        texts: &[&str],
        lengths: &[usize],
        seed: u64,
        steps: usize,
        guidance: f64,
    ) -> anyhow::Result<PhysicalMetrics> {
        let joints = self
            .rl
            .sample_joints(texts, lengths, seed, steps, guidance)?;
        let all: Vec<PhysicalMetrics> = joints
            .iter()
            .map(|j| physical_metrics(j.view(), self.rl.skeleton))
            .collect();
        Ok(PhysicalMetrics::mean(&all))
    }
}

/// The policy mean (Eq. 3's x0) of `model` and its conditioned x0 (for L_simple). At guidance 1
/// (the paper) both are the conditioned x0 with the step's condition-dropout draw `keep`; above 1
/// the mean is the guided `u + s (c - u)` of sampling ([`FinetuneConfig::policy_guidance`]).
fn policy_mean(
    model: &Mdm,
    x_t: &Tensor,
    t: &Tensor,
    emb: &Tensor,
    keep: &Tensor,
    mask: &Tensor,
    guidance: f64,
) -> (Tensor, Tensor) {
    if guidance == 1.0 {
        let mu = model.forward_btf(x_t, t, emb, Some(keep), Some(mask), false);
        (mu.shallow_clone(), mu)
    } else {
        let (c, u) = model.forward_cond_uncond_btf(x_t, t, emb, Some(mask));
        (&u + (&c - &u) * guidance, c)
    }
}

/// Per-frame advantages within groups of `k` consecutive samples (the actions of one state):
/// `(R - mean_group) / (std_group + eps)` on valid frames (DDPO's per-prompt normalisation).
/// `reward`, `mask` `[G k, T]`.
pub fn group_advantages(reward: &Tensor, mask: &Tensor, k: i64) -> Tensor {
    let (n, t) = (reward.size()[0], reward.size()[1]);
    let r = reward.view([n / k, k, t]);
    let m = mask.to_kind(Kind::Float).view([n / k, k, t]);
    let cnt = m.sum_dim_intlist(1, true, Kind::Float).clamp_min(1.0);
    let mean = (&r * &m).sum_dim_intlist(1, true, Kind::Float) / &cnt;
    let var = ((&r - &mean).square() * &m).sum_dim_intlist(1, true, Kind::Float) / &cnt;
    ((r - mean) / (var.sqrt() + 1e-4) * m).view([n, t])
}

/// Backward of two loss terms into the same gradients, returning each term's gradient norm
/// (the measured ratio that sets lambda). Zeroes the gradients first.
pub(super) fn backward_two(
    opt: &mut AdamW,
    vs: &tch::nn::VarStore,
    a: &Tensor,
    b: &Tensor,
) -> (f64, f64) {
    opt.zero_grad();
    a.backward();
    let vars = vs.trainable_variables();
    let grads = || -> Vec<Tensor> {
        vars.iter()
            .map(|p| {
                if p.grad().defined() {
                    p.grad().copy()
                } else {
                    p.zeros_like()
                }
            })
            .collect()
    };
    let ga = tch::no_grad(grads);
    b.backward();
    tch::no_grad(|| {
        let gb = grads();
        let na: f64 = ga
            .iter()
            .map(|g| g.square().sum(Kind::Float).double_value(&[]))
            .sum();
        let nb: f64 = gb
            .iter()
            .zip(&ga)
            .map(|(g, g0)| (g - g0).square().sum(Kind::Float).double_value(&[]))
            .sum();
        (na.sqrt(), nb.sqrt())
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Config;
    use tch::Device;

    #[test]
    fn group_advantages_rank_actions_within_their_state() {
        // Two states, three actions each, two frames; the second frame of the last action padded.
        let r = Tensor::from_slice(&[
            1f32, 1.0, 2.0, 2.0, 3.0, 0.0, 10.0, 10.0, 11.0, 11.0, 12.0, 12.0,
        ])
        .view([6, 2]);
        let mut m = vec![1f32; 12];
        m[5] = 0.0;
        let mask = Tensor::from_slice(&m).view([6, 2]);
        let a = group_advantages(&r, &mask, 3);
        let v = |i: i64, t: i64| a.double_value(&[i, t]);
        // State 1, frame 0: rewards 1, 2, 3 -> -1.22, 0, 1.22; state 2 the same ranking at 10+.
        assert!(v(0, 0) < 0.0 && v(1, 0).abs() < 1e-4 && v(2, 0) > 0.0);
        assert!((v(3, 0) - v(0, 0)).abs() < 1e-3 && (v(5, 0) - v(2, 0)).abs() < 1e-3);
        // Frame 1 of state 1 has two valid actions (1, 2): +-1; the padded one is 0.
        assert!((v(0, 1) + 1.0).abs() < 1e-3 && (v(1, 1) - 1.0).abs() < 1e-3 && v(2, 1) == 0.0);
    }

    #[test]
    fn the_guided_policy_mean_is_the_samplers_guided_x0() {
        tch::manual_seed(3);
        let cfg = Config {
            latent_dim: 16,
            ff_size: 32,
            num_layers: 1,
            text_dim: 8,
            ..Config::small()
        };
        let m = Mdm::new(&cfg, Device::Cpu).unwrap();
        let (b, t, f) = (2, 5, cfg.input_feats());
        let x = Tensor::randn([b, t, f], (Kind::Float, Device::Cpu));
        let ts = Tensor::from_slice(&[3i64, 40]);
        let emb = Tensor::randn([b, 8], (Kind::Float, Device::Cpu));
        let keep = Tensor::from_slice(&[1f32, 0.0]);
        let mask = Tensor::ones([b, t], (Kind::Bool, Device::Cpu));
        let close = |a: &Tensor, b: &Tensor| (a - b).abs().max().double_value(&[]) < 1e-5;

        // Guidance 1: the conditioned x0 with the dropout draw (the second sample unconditioned).
        let (mu, c) = policy_mean(&m, &x, &ts, &emb, &keep, &mask, 1.0);
        assert!(close(
            &mu,
            &m.forward_btf(&x, &ts, &emb, Some(&keep), Some(&mask), false)
        ));
        assert!(close(&mu, &c));
        // Guidance 2.5: exactly what the sampler denoises with; L_simple's x0 is the conditioned one.
        let (mu, c) = policy_mean(&m, &x, &ts, &emb, &keep, &mask, 2.5);
        assert!(close(
            &mu,
            &m.forward_cfg_btf(&x, &ts, &emb, 2.5, Some(&mask))
        ));
        assert!(close(
            &c,
            &m.forward_btf(&x, &ts, &emb, None, Some(&mask), false)
        ));
        assert!(!close(&mu, &c));
    }
}
