//! Hyper-parameters of ReinDiffuse fine-tuning, as a serde config file (JSON or YAML) whose
//! every field can also be set by a `finetune` flag. Defaults are the paper's (Sec. 5.2).
use super::rewards::RewardConfig;
use anyhow::{ensure, Context};
use serde::{Deserialize, Serialize};
use std::{fmt, path::Path, str::FromStr};

/// Which policy samples the actions that the RL policy is updated on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Behaviour {
    /// The frozen pretrained policy samples all actions (the paper's importance sampling).
    Frozen,
    /// Standard PPO: the behaviour policy is refreshed from the RL policy every N steps.
    RefreshEvery(u64),
    /// Ablation without importance sampling: the RL policy samples its own actions and is
    /// updated by the plain policy gradient `-E[log pi(a) R]` (no ratio, no clipping).
    Single,
}

impl FromStr for Behaviour {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let s = s.trim();
        match s {
            "frozen" => Ok(Behaviour::Frozen),
            "single" => Ok(Behaviour::Single),
            _ => match s
                .strip_prefix("refresh-every")
                .map(|n| n.trim_start_matches([' ', '=', ':']).parse::<u64>())
            {
                Some(Ok(n)) if n > 0 => Ok(Behaviour::RefreshEvery(n)),
                _ => Err(format!(
                    "bad behaviour policy {s:?}: expected frozen, single or refresh-every N"
                )),
            },
        }
    }
}

impl fmt::Display for Behaviour {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Behaviour::Frozen => write!(f, "frozen"),
            Behaviour::Single => write!(f, "single"),
            Behaviour::RefreshEvery(n) => write!(f, "refresh-every {n}"),
        }
    }
}

/// How the RL policy is updated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// The paper's PPO with importance sampling (Sec. 4.4, Eq. 8).
    #[default]
    Ppo,
    /// The rewards' gradient through `recover_from_ric` into the guided x0 at late states of the
    /// model's own sampling chain, anchored to the frozen model (`rl::reward_grad`).
    RewardGrad,
}

/// Where the states `x_t` that PPO updates on come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum States {
    /// `q_sample` of data motions at a uniform timestep (the paper, Fig. 2).
    #[default]
    Data,
    /// A late state of the behaviour policy's own guided sampling chain (what inference sees).
    Chain,
}

/// The feature dimensions of the PPO log-probability.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum LogProbDims {
    /// All 263 (the paper).
    #[default]
    All,
    /// The 67 the rewards see through `recover_from_ric` (root, joint positions): the other 196
    /// add only noise to the ratio.
    Seen,
}

/// Everything that shapes a fine-tuning run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FinetuneConfig {
    /// `ppo` (the paper) or `reward-grad`.
    pub method: Method,
    /// Policy standard deviation over the normalised features (Eq. 3; paper 0.15).
    pub sigma: f64,
    /// PPO clip range gamma (Eq. 8; paper 0.2).
    pub gamma: f64,
    /// Weight lambda of L_simple in `L = L_PPO + lambda L_simple` (paper 0.4).
    pub lambda: f64,
    /// AdamW learning rate (paper 1e-7).
    pub lr: f64,
    /// AdamW defaults (PyTorch): betas, eps, weight decay.
    pub betas: (f64, f64),
    /// AdamW epsilon (see `betas`).
    pub eps: f64,
    /// AdamW weight decay (see `betas`).
    pub weight_decay: f64,
    /// Inner PPO epochs over each batch of samples (paper 4).
    pub inner_epochs: usize,
    /// Motions per batch (paper 32).
    pub batch_size: usize,
    /// Outer steps (paper 50k).
    pub steps: u64,
    /// Diffusion timesteps sampled uniformly from `[t_min, t_max]` (inclusive; `t_max` is
    /// clamped to the model's schedule).
    pub t_min: i64,
    /// See `t_min`.
    pub t_max: i64,
    /// Which policy samples the actions (frozen: the paper).
    pub behaviour: Behaviour,
    /// Standardise rewards per batch (an advantage); off in the paper.
    pub normalise_rewards: bool,
    /// Global gradient-norm clip (0 disables).
    pub grad_clip: f64,
    /// Guidance scale of the policy mean. 1 (the paper): the mean is the model's conditioned x0,
    /// with MDM's condition dropout. Above 1: the mean is the classifier-free-guided x0
    /// `u + s (c - u)` that sampling uses (both branches for every sample, no dropout), so the
    /// rewards score, and PPO shapes, what the guided sampler produces; L_simple stays on `c`.
    /// Why: with the paper's mean, PPO moves `c` and guidance amplifies the move s-fold at
    /// sampling (docs/results/guidance_*.md).
    pub policy_guidance: f64,
    /// `guidance_param` written into the fine-tuned checkpoint's config.json (the scale it
    /// samples with by default). None: `policy_guidance` when above 1, else the pretrained
    /// model's.
    pub guidance_param: Option<f64>,
    /// The rewards' weights and thresholds.
    pub rewards: RewardConfig,
    /// Seed of batches, timesteps and action noise.
    pub seed: u64,
    /// PPO: where the states come from.
    pub states: States,
    /// PPO: actions sampled per state; above 1, advantages are normalised within each state's
    /// group (DDPO) instead of over the batch.
    pub group_size: usize,
    /// PPO: dimensions of the log-probability.
    pub logprob_dims: LogProbDims,
    /// PPO: average the log-probability over its dimensions instead of summing (keeps the
    /// ratio of 263 dimensions from saturating the clip).
    pub logprob_mean: bool,
    /// `reward-grad`: respaced sampling steps of the chain the states come from (inference's 50).
    pub sample_steps: usize,
    /// `reward-grad`: the state is drawn uniformly among the chain's last `late_steps` steps.
    pub late_steps: usize,
    /// `reward-grad`: weight of the physical cost (metres per frame, [`RewardConfig`] weights).
    pub reward_scale: f64,
    /// `reward-grad`: weight of the L2 between the RL and the frozen policy's x0 at the state.
    pub anchor: f64,
    /// `reward-grad`: sampling steps the cost's gradient flows through (DRaFT-K): 1 scores the
    /// x0 predicted at the drawn state (ReFL, DRaFT-1); K > 1 continues the chain from there
    /// for K steps with gradient and scores the x0 of the last (fewer when the state is closer
    /// to the end of the chain), so that the steps that decide a motion's structure (a gait's
    /// cadence) get the gradient of the final motion's cost.
    pub grad_steps: usize,
    /// `reward-grad`: weight of the L2 between the scored x0's root channels (angular and
    /// horizontal linear velocity, the first 3 features) and the frozen policy's at the state.
    /// Slowing down is the cheapest way to slide less (sliding scales with the walking speed);
    /// this keeps each motion's path and pace, so the feet have to plant instead.
    pub root_anchor: f64,
}

impl Default for FinetuneConfig {
    fn default() -> Self {
        Self {
            sigma: 0.15,
            gamma: 0.2,
            lambda: 0.4,
            lr: 1e-7,
            betas: (0.9, 0.999),
            eps: 1e-8,
            weight_decay: 0.01,
            inner_epochs: 4,
            batch_size: 32,
            steps: 50_000,
            t_min: 0,
            t_max: 999,
            behaviour: Behaviour::Frozen,
            normalise_rewards: false,
            grad_clip: 1.0,
            policy_guidance: 1.0,
            guidance_param: None,
            rewards: RewardConfig::default(),
            seed: 0,
            method: Method::Ppo,
            states: States::Data,
            group_size: 1,
            logprob_dims: LogProbDims::All,
            logprob_mean: false,
            sample_steps: 50,
            late_steps: 10,
            reward_scale: 1.0,
            anchor: 0.0,
            grad_steps: 1,
            root_anchor: 0.0,
        }
    }
}

impl FinetuneConfig {
    /// Reads a JSON or YAML config file (unknown keys are errors).
    pub fn load(path: &Path) -> anyhow::Result<Self> {
        let text =
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        let cfg: Self = match path.extension().and_then(|e| e.to_str()) {
            Some("yaml" | "yml") => serde_yaml_ng::from_str(&text)
                .with_context(|| format!("parsing {}", path.display()))?,
            _ => serde_json::from_str(&text)
                .with_context(|| format!("parsing {}", path.display()))?,
        };
        cfg.validate()
            .with_context(|| format!("in {}", path.display()))?;
        Ok(cfg)
    }

    /// Rejects values that cannot train.
    pub fn validate(&self) -> anyhow::Result<()> {
        ensure!(
            self.sigma > 0.0 && self.sigma.is_finite(),
            "sigma must be > 0, got {}",
            self.sigma
        );
        ensure!(
            (0.0..1.0).contains(&self.gamma),
            "gamma must be in [0, 1), got {}",
            self.gamma
        );
        ensure!(
            self.lambda >= 0.0,
            "lambda must be >= 0, got {}",
            self.lambda
        );
        ensure!(
            self.lr > 0.0 && self.lr.is_finite(),
            "lr must be > 0, got {}",
            self.lr
        );
        ensure!(
            self.policy_guidance >= 1.0 && self.policy_guidance.is_finite(),
            "policy_guidance must be a finite number >= 1, got {}",
            self.policy_guidance
        );
        ensure!(
            self.guidance_param
                .is_none_or(|g| g >= 0.0 && g.is_finite()),
            "guidance_param must be a finite number >= 0"
        );
        ensure!(self.inner_epochs > 0, "inner_epochs must be > 0");
        ensure!(self.group_size > 0, "group_size must be > 0");
        ensure!(
            self.sample_steps > 0 && self.late_steps > 0 && self.grad_steps > 0,
            "sample_steps, late_steps and grad_steps must be > 0"
        );
        ensure!(
            self.reward_scale >= 0.0 && self.anchor >= 0.0 && self.root_anchor >= 0.0,
            "reward_scale, anchor and root_anchor must be >= 0"
        );
        ensure!(self.batch_size > 0, "batch_size must be > 0");
        ensure!(
            0 <= self.t_min && self.t_min <= self.t_max,
            "need 0 <= t_min <= t_max, got {}..{}",
            self.t_min,
            self.t_max
        );
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_papers() {
        let c = FinetuneConfig::default();
        assert_eq!((c.sigma, c.gamma, c.lambda, c.lr), (0.15, 0.2, 0.4, 1e-7));
        assert_eq!((c.inner_epochs, c.batch_size, c.steps), (4, 32, 50_000));
        assert_eq!(c.behaviour, Behaviour::Frozen);
        c.validate().unwrap();
    }

    #[test]
    fn the_shipped_configs_load() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models");
        // The shipped default: the reward gradient, DRaFT-5, loose anchors, 180 steps.
        let default = FinetuneConfig::load(&dir.join("finetune-default.yaml")).unwrap();
        assert_eq!(
            (default.method, default.guidance_param, default.steps),
            (Method::RewardGrad, Some(2.5), 180)
        );
        let paper = FinetuneConfig::load(&dir.join("finetune-paper-ppo.yaml")).unwrap();
        assert_eq!(
            (paper.method, paper.guidance_param, paper.sigma),
            (Method::Ppo, Some(1.5), 0.15)
        );
        let physics = FinetuneConfig::load(&dir.join("finetune-physics.yaml")).unwrap();
        assert_eq!((physics.sigma, physics.lambda), (0.1, 2.0));
        // The two PPO recipes differ only where docs/results.md says they do.
        let same = FinetuneConfig {
            sigma: 0.1,
            lambda: 2.0,
            guidance_param: None,
            ..paper
        };
        assert_eq!(same, physics);
        let rg = FinetuneConfig::load(&dir.join("finetune-reward-grad.yaml")).unwrap();
        assert_eq!(
            (rg.method, rg.guidance_param, rg.policy_guidance),
            (Method::RewardGrad, Some(1.5), 1.5)
        );
        let ppo = FinetuneConfig::load(&dir.join("finetune-ppo.yaml")).unwrap();
        assert_eq!(
            (ppo.method, ppo.states, ppo.group_size, ppo.logprob_dims),
            (Method::Ppo, States::Chain, 4, LogProbDims::Seen)
        );
        // The both-feet recipe differs from the swing-ramp one in its contact gate only.
        let swing = FinetuneConfig::load(&dir.join("finetune-swing-ramp.yaml")).unwrap();
        assert_eq!(
            swing.rewards.contact_source,
            crate::rl::rewards::ContactSource::SwingRamp
        );
        let both = FinetuneConfig::load(&dir.join("finetune-both-feet.yaml")).unwrap();
        assert_eq!(
            (both.rewards.contact_source, both.rewards.contact_height_m),
            (crate::rl::rewards::ContactSource::Ramp, 0.10)
        );
        let same = FinetuneConfig {
            rewards: swing.rewards,
            ..both
        };
        assert_eq!(same, swing);
        // The root-anchor recipe: both feet, flights to 0.6 s, DRaFT-5 and the root anchor.
        let root = FinetuneConfig::load(&dir.join("finetune-root-anchor.yaml")).unwrap();
        let same = FinetuneConfig {
            grad_steps: 5,
            root_anchor: 10.0,
            rewards: RewardConfig {
                max_flight_s: Some(0.6),
                ..both.rewards
            },
            ..both
        };
        assert_eq!(same, root);
        // The tight-anchor recipe differs from it in the flight limit (the corpus's longest) and
        // the guidance it samples at, which the weights do not depend on.
        let tight = FinetuneConfig::load(&dir.join("finetune-tight-anchor.yaml")).unwrap();
        assert_eq!(tight.rewards.max_flight_s, Some(0.55));
        assert_eq!(
            FinetuneConfig {
                rewards: root.rewards,
                guidance_param: root.guidance_param,
                ..tight
            },
            root
        );
        // The lambda-60 recipe differs from the root-anchor one in lambda only.
        let l60 = FinetuneConfig::load(&dir.join("finetune-lambda60.yaml")).unwrap();
        assert_eq!(l60.lambda, 60.0);
        assert_eq!(
            FinetuneConfig {
                lambda: 30.0,
                ..l60
            },
            root
        );
        // The loose-anchor recipe loosens the tight-anchor one's anchors and frees flights to
        // 0.6 s; the default is it trained three times as long.
        let loose = FinetuneConfig::load(&dir.join("finetune-loose-anchor.yaml")).unwrap();
        assert_eq!(
            (loose.anchor, loose.lambda, loose.rewards.max_flight_s),
            (100.0, 15.0, Some(0.6))
        );
        assert_eq!(
            FinetuneConfig {
                anchor: tight.anchor,
                lambda: tight.lambda,
                rewards: RewardConfig {
                    max_flight_s: tight.rewards.max_flight_s,
                    ..loose.rewards
                },
                ..loose
            },
            tight
        );
        assert_eq!(
            FinetuneConfig {
                steps: 60,
                ..default
            },
            loose
        );
    }

    #[test]
    fn behaviour_parses_and_config_files_reject_unknown_keys() {
        assert_eq!(
            "refresh-every 10".parse::<Behaviour>().unwrap(),
            Behaviour::RefreshEvery(10)
        );
        assert_eq!("single".parse::<Behaviour>().unwrap(), Behaviour::Single);
        assert!("refresh-every 0".parse::<Behaviour>().is_err());
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("c.yaml");
        std::fs::write(
            &p,
            "sigma: 0.25\nbehaviour: !refresh-every 5\nrewards:\n  clipping_weight: 2.0\n",
        )
        .unwrap();
        let c = FinetuneConfig::load(&p).unwrap();
        assert_eq!(
            (c.sigma, c.behaviour, c.rewards.clipping_weight),
            (0.25, Behaviour::RefreshEvery(5), 2.0)
        );
        std::fs::write(&p, "sigmaa: 0.25\n").unwrap();
        let e = format!("{:#}", FinetuneConfig::load(&p).unwrap_err());
        assert!(e.contains("sigmaa") && e.contains("c.yaml"), "{e}");
        std::fs::write(&p, "sigma: -1\n").unwrap();
        assert!(format!("{:#}", FinetuneConfig::load(&p).unwrap_err()).contains("sigma must be"));
    }
}
