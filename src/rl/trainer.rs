//! One ReinDiffuse update (paper, Fig. 2 and Sec. 4.2-4.4).
//!
//! For a data batch: sample `t`, `x_t = q_sample(x0, t)`; the behaviour policy (the frozen
//! pretrained MDM) predicts the mean and samples actions `a = mu + sigma v`; frame rewards are
//! computed on the joints of `a`; then the RL policy is updated for `inner_epochs` on those
//! samples with `L = L_PPO(r_i = pi_RL(a_i) / pi_PT(a_i)) + lambda L_simple`.
//!
//! Both policies run without dropout, so the ratio is exactly 1 while their weights agree.
use super::config::{Behaviour, FinetuneConfig};
use super::policy::GaussianPolicy;
use super::ppo::{normalise_rewards, ppo_clip_loss, PpoStats};
use super::rewards::frame_rewards;
use crate::diffusion::{masked_l2, GaussianDiffusion, NoiseRng};
use crate::eval::physical::{physical_metrics, PhysicalMetrics};
use crate::model::checkpoint::{save_normalizer, Checkpoint};
use crate::model::{AdamW, Mdm};
use crate::motion::io::write_atomic;
use crate::motion::{
    batch::sample_batch, dataset::Dataset, padding::MAX_FRAMES, recover::recover_from_ric,
};
use crate::text::TextEncoder;
use anyhow::{ensure, Context};
use serde::{Deserialize, Serialize};
use std::path::Path;
use tch::{Kind, Tensor};

/// What one outer step measured (means over valid frames; losses of the last inner epoch).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct StepStats {
    pub step: u64,
    pub reward_sliding: f64,
    pub reward_floating: f64,
    pub reward_penetration: f64,
    pub reward_clipping: f64,
    pub reward_total: f64,
    pub loss: f64,
    pub l_ppo: f64,
    pub l_simple: f64,
    #[serde(flatten)]
    pub ppo: PpoStats,
    /// Wall-clock seconds of the run when the step ended (over resumes; set by the caller).
    pub secs: f64,
}

impl StepStats {
    /// Column names of `log.csv`, in [`StepStats::values`] order.
    pub const COLUMNS: [&'static str; 15] = [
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
    ];

    /// The row of `log.csv`.
    pub fn values(&self) -> [f64; 15] {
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
        ]
    }

    /// The inverse of [`StepStats::values`]; logs written before the `secs` column read as 0 s.
    pub fn from_values(v: &[f64]) -> Self {
        let v: [f64; 15] = std::array::from_fn(|i| v.get(i).copied().unwrap_or(0.0));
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
        }
    }
}

/// `finetune_state.json`: where a run stands, so `--resume` continues exactly.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct FinetuneState {
    pub step: u64,
    /// The pretrained checkpoint the behaviour policy comes from.
    pub pretrained: String,
    pub config: FinetuneConfig,
}

/// File names inside a fine-tuning checkpoint (besides the model's own files).
pub const STATE_FILE: &str = "finetune_state.json";
pub const OPTIMIZER_FILE: &str = "optimizer.safetensors";
/// The behaviour policy's weights, saved when it is refreshed (not `frozen`).
pub const BEHAVIOUR_FILE: &str = "behaviour.safetensors";

/// The fine-tuning state: RL policy (with its data statistics and text encoder), behaviour
/// policy, optimizer and schedule.
pub struct ReinDiffuse {
    /// The RL policy being updated, with its normaliser, text encoder and skeleton.
    pub rl: Checkpoint,
    /// The behaviour policy that samples actions (the frozen pretrained MDM).
    pub behaviour: Mdm,
    pub opt: AdamW,
    pub diffusion: GaussianDiffusion,
    pub policy: GaussianPolicy,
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
        let state_path = out.join(STATE_FILE);
        let state: FinetuneState = serde_json::from_str(
            &std::fs::read_to_string(&state_path)
                .with_context(|| format!("--resume: reading {}", state_path.display()))?,
        )
        .with_context(|| format!("parsing {}", state_path.display()))?;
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

    fn from_parts(mut rl: Checkpoint, mut behaviour: Mdm, cfg: FinetuneConfig) -> anyhow::Result<Self> {
        cfg.validate()?;
        // Tuned for the guided sampler at `policy_guidance`: that is the checkpoint's default
        // (saved with its config).
        let guidance = cfg.guidance_param.or((cfg.policy_guidance != 1.0).then_some(cfg.policy_guidance));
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
    fn rng_for_step(&self, step: u64) -> NoiseRng {
        NoiseRng::new(self.cfg.seed ^ step.wrapping_add(1).wrapping_mul(0x9E37_79B9_7F4A_7C15))
    }

    /// One outer step on a random batch of `data`: sample actions, score them, and update the
    /// RL policy for `inner_epochs`. Fails (changing nothing more) if a loss is not finite.
    pub fn train_step(&mut self, data: &Dataset) -> anyhow::Result<StepStats> {
        let device = self.rl.model.device();
        let mut rng = self.rng_for_step(self.step);
        let cfg = self.cfg.clone();
        let batch = sample_batch(
            data,
            &self.rl.normalizer,
            cfg.batch_size,
            MAX_FRAMES,
            || rng.uniform(),
            device,
        )?;
        let (x0, mask) = (&batch.x0, &batch.mask);
        let b = x0.size()[0];
        let texts: Vec<&str> = batch.texts.iter().map(String::as_str).collect();
        let emb = self.rl.text.encode(&texts)?.to_device(device);

        let t_hi = (cfg.t_max as usize).min(self.diffusion.num_steps() - 1) as i64;
        let t_lo = cfg.t_min.min(t_hi);
        let t = rng.randint(t_hi - t_lo + 1, b as usize, device) + t_lo;
        let noise = rng.randn(&x0.size(), device);
        let x_t = self.diffusion.q_sample(x0, &t, &noise);
        let tm = self.diffusion.model_timesteps(&t);
        // Conditioning dropped as in MDM training (same draw for both policies), drawn from the
        // step's stream rather than libtorch's global generator so that resuming is exact.
        let p_drop = self.rl.model.config().cond_mask_prob;
        let keep: Vec<f32> = (0..b)
            .map(|_| if rng.uniform() < p_drop { 0.0 } else { 1.0 })
            .collect();
        let keep = Tensor::from_slice(&keep).to_device(device);
        let maskf = mask.to_kind(Kind::Float);

        // Behaviour policy: mean, actions, their log-likelihoods (Eq. 3). `Single` samples from
        // the RL policy itself (the ablation without importance sampling).
        let (actions, logp_b) = tch::no_grad(|| {
            let sampler = if cfg.behaviour == Behaviour::Single {
                &self.rl.model
            } else {
                &self.behaviour
            };
            let (mu, _) = policy_mean(sampler, &x_t, &tm, &emb, &keep, mask, cfg.policy_guidance);
            let v = rng.randn(&mu.size(), device);
            let a = self.policy.sample(&mu, &v);
            let lp = self.policy.frame_log_prob(&a, &mu, &maskf);
            (a, lp)
        });

        // Rewards on the joints of the actions (Eqs. 4-7).
        let skel = self.rl.skeleton;
        let (rewards, means) = tch::no_grad(|| {
            let feats = self.rl.normalizer.denormalize(&actions);
            let joints = recover_from_ric(&feats, skel);
            let fc = skel.feature_dim() as i64;
            let contacts = feats.narrow(-1, fc - 4, 4);
            let parts = frame_rewards(&joints, Some(&contacts), &maskf, skel, &cfg.rewards);
            let means = parts.means(&maskf);
            let r = if cfg.normalise_rewards {
                normalise_rewards(&parts.total, &maskf)
            } else {
                parts.total
            };
            (r, means)
        });

        let epochs = if cfg.behaviour == Behaviour::Single {
            1
        } else {
            cfg.inner_epochs
        };
        let mut stats = StepStats {
            step: self.step + 1,
            ..Default::default()
        };
        [
            stats.reward_sliding,
            stats.reward_floating,
            stats.reward_penetration,
            stats.reward_clipping,
            stats.reward_total,
        ] = means;
        for _ in 0..epochs {
            let (mu, x0_cond) = policy_mean(&self.rl.model, &x_t, &tm, &emb, &keep, mask, cfg.policy_guidance);
            let logp = self.policy.frame_log_prob(&actions, &mu, &maskf);
            let (l_rl, ppo) = if cfg.behaviour == Behaviour::Single {
                // Plain policy gradient: -E[log pi(a) R] over valid frames.
                let n = maskf.sum(Kind::Float).clamp_min(1.0);
                let l = -(&logp * &rewards * &maskf).sum(Kind::Float) / n;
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
                ppo_clip_loss(&logp, &logp_b, &rewards, &maskf, cfg.gamma)
            };
            let l_simple = masked_l2(&x0_cond, x0, mask).mean(Kind::Float);
            let loss = &l_rl + &l_simple * cfg.lambda;
            let value = loss.double_value(&[]);
            ensure!(
                value.is_finite(),
                "loss became {value} at step {} (L_PPO {}, L_simple {})",
                self.step + 1,
                l_rl.double_value(&[]),
                l_simple.double_value(&[])
            );
            self.opt.zero_grad();
            loss.backward();
            if cfg.grad_clip > 0.0 {
                clip_grad_norm(&self.rl.model.vs, cfg.grad_clip);
            }
            self.opt.step();
            stats.loss = value;
            stats.l_ppo = l_rl.double_value(&[]);
            stats.l_simple = l_simple.double_value(&[]);
            stats.ppo = ppo;
        }
        self.step += 1;
        if let Behaviour::RefreshEvery(n) = cfg.behaviour {
            if self.step % n == 0 {
                tch::no_grad(|| self.behaviour.vs.copy(&self.rl.model.vs))
                    .context("refreshing the behaviour policy")?;
            }
        }
        Ok(stats)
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
        let joints = self.rl.sample_joints(texts, lengths, seed, steps, guidance)?;
        let all: Vec<PhysicalMetrics> =
            joints.iter().map(|j| physical_metrics(j.view(), self.rl.skeleton)).collect();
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

/// Scales all gradients of `vs` so that their global L2 norm is at most `max_norm`.
pub fn clip_grad_norm(vs: &tch::nn::VarStore, max_norm: f64) {
    tch::no_grad(|| {
        let grads: Vec<Tensor> = vs
            .trainable_variables()
            .iter()
            .map(|p| p.grad())
            .filter(|g| g.defined())
            .collect();
        if grads.is_empty() {
            return;
        }
        let total = grads
            .iter()
            .map(|g| g.square().sum(Kind::Float))
            .fold(Tensor::from(0f32), |a, b| a + b)
            .sqrt()
            .double_value(&[]);
        if total > max_norm {
            let scale = max_norm / (total + 1e-6);
            for mut g in grads {
                let _ = g.g_mul_scalar_(scale);
            }
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Config;
    use tch::Device;

    #[test]
    fn the_guided_policy_mean_is_the_samplers_guided_x0() {
        tch::manual_seed(3);
        let cfg = Config { latent_dim: 16, ff_size: 32, num_layers: 1, text_dim: 8, ..Config::small() };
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
        assert!(close(&mu, &m.forward_btf(&x, &ts, &emb, Some(&keep), Some(&mask), false)));
        assert!(close(&mu, &c));
        // Guidance 2.5: exactly what the sampler denoises with; L_simple's x0 is the conditioned one.
        let (mu, c) = policy_mean(&m, &x, &ts, &emb, &keep, &mask, 2.5);
        assert!(close(&mu, &m.forward_cfg_btf(&x, &ts, &emb, 2.5, Some(&mask))));
        assert!(close(&c, &m.forward_btf(&x, &ts, &emb, None, Some(&mask), false)));
        assert!(!close(&mu, &c));
    }
}
