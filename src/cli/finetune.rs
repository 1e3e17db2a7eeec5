//! `finetune`: ReinDiffuse fine-tuning of a pretrained MDM (paper, Sec. 4). The run itself
//! (loop, evaluation, resume, the checkpoint folder and its logs) is [`crate::rl::run`]; this
//! parses the flags and shows progress. Ctrl-C saves and exits.
use crate::device::DeviceSpec;
use crate::rl::config::{Behaviour, FinetuneConfig, Method};
use crate::rl::rewards::ContactSource;
use crate::rl::run::{FinetuneRun, FinetuneSpec};
use crate::rl::trainer::{saved_config, StepStats};
use clap::Parser;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// ReinDiffuse fine-tuning: PPO with importance sampling on frame-wise physical rewards.
#[derive(Parser, Debug)]
#[command(name = "finetune", version, about)]
pub struct Args {
    /// Pretrained MDM checkpoint folder (the frozen behaviour policy and the RL policy's start).
    #[arg(long)]
    pub pretrained: PathBuf,
    /// Dataset folder in the HumanML3D layout.
    #[arg(long)]
    pub data: PathBuf,
    /// Checkpoint folder to write.
    #[arg(long)]
    pub out: PathBuf,
    /// Config file (JSON or YAML, the fields of `FinetuneConfig`); flags override it. With
    /// --resume and no --config: the run's own saved config.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Continue the run in --out exactly (optimizer, step, random stream, and its saved config
    /// unless --config is given).
    #[arg(long)]
    pub resume: bool,
    /// Total outer steps (with --resume: the step to reach).
    #[arg(long)]
    pub steps: Option<u64>,
    /// Write a checkpoint every K steps (and at the end).
    #[arg(long, default_value_t = 500)]
    pub save_every: u64,
    /// Evaluate the four physical metrics on generated motions every E steps (0: never).
    #[arg(long, default_value_t = 500)]
    pub eval_every: u64,
    /// Motions generated per evaluation (captions of the val split, else train).
    #[arg(long, default_value_t = 8)]
    pub eval_num: usize,
    /// Sampling steps and guidance of the evaluation.
    #[arg(long, default_value_t = 50)]
    pub eval_steps: usize,
    /// Guidance scale of the evaluation's sampling.
    #[arg(long, default_value_t = 2.5)]
    pub guidance: f64,
    /// auto, cpu, cuda or cuda:N.
    #[arg(long, default_value = "auto")]
    pub device: DeviceSpec,
    /// libtorch CPU threads.
    #[command(flatten)]
    pub threads: super::ThreadsArg,
    /// Dataset split to train on.
    #[arg(long, default_value = "train")]
    pub split: String,
    /// Standard deviation of the Gaussian policy (the config's `sigma`).
    #[arg(long)]
    pub sigma: Option<f64>,
    /// PPO clip range (the config's `gamma`).
    #[arg(long)]
    pub gamma: Option<f64>,
    /// Weight of L_simple beside the RL loss (the config's `lambda`).
    #[arg(long)]
    pub lambda: Option<f64>,
    /// AdamW learning rate.
    #[arg(long)]
    pub lr: Option<f64>,
    /// Inner PPO epochs over each batch of samples.
    #[arg(long)]
    pub inner_epochs: Option<usize>,
    /// Motions per batch.
    #[arg(long)]
    pub batch: Option<usize>,
    /// `frozen` (the paper), `refresh-every N` (standard PPO) or `single` (no importance sampling).
    #[arg(long)]
    pub behaviour: Option<Behaviour>,
    /// Standardise rewards per batch (off in the paper).
    #[arg(long)]
    pub normalise_rewards: bool,
    /// Smallest diffusion timestep sampled.
    #[arg(long)]
    pub t_min: Option<i64>,
    /// Largest diffusion timestep sampled (clamped to the schedule).
    #[arg(long)]
    pub t_max: Option<i64>,
    /// Weight of the sliding reward.
    #[arg(long)]
    pub w_sliding: Option<f64>,
    /// Weight of the floating reward.
    #[arg(long)]
    pub w_floating: Option<f64>,
    /// Weight of the penetration reward.
    #[arg(long)]
    pub w_penetration: Option<f64>,
    /// Weight of the clipping reward.
    #[arg(long)]
    pub w_clipping: Option<f64>,
    /// `height` (foot below 5 cm, default), `ramp` (a soft, differentiable height gate, 1 at 1 cm
    /// to 0 at 5 cm), `swing-ramp` (the ramp on the swing foot, the stance foot not lifted by
    /// it) or `predicted` (the action's contact channels).
    #[arg(long)]
    pub contact_source: Option<String>,
    /// Guidance scale of the policy mean: 1 = the paper's conditioned x0; above 1 = the
    /// classifier-free-guided x0 the sampler uses.
    #[arg(long)]
    pub policy_guidance: Option<f64>,
    /// Guidance scale the fine-tuned checkpoint samples with by default (its config.json
    /// `guidance_param`) [default: --policy-guidance when above 1, else the pretrained model's].
    #[arg(long)]
    pub guidance_param: Option<f64>,
    /// Seed of batches, timesteps and action noise.
    #[arg(long)]
    pub seed: Option<u64>,
    /// `ppo` (the paper's PPO with importance sampling) or `reward-grad` (the rewards'
    /// gradient through the sampler's last step; docs/rl.md).
    #[arg(long, value_enum)]
    pub method: Option<Method>,
    /// reward-grad: weight of the L2 to the frozen model's x0.
    #[arg(long)]
    pub anchor: Option<f64>,
    /// reward-grad: weight of the physical cost (per metre).
    #[arg(long)]
    pub reward_scale: Option<f64>,
    /// reward-grad and PPO with --states chain: states from the chain's last K steps.
    #[arg(long)]
    pub late_steps: Option<usize>,
    /// reward-grad: sampling steps the cost's gradient flows through, from the state on (1: the
    /// x0 predicted at the state).
    #[arg(long)]
    pub grad_steps: Option<usize>,
    /// reward-grad: weight of the L2 between the scored x0's root velocities and the frozen
    /// model's (keeps each motion's path and pace).
    #[arg(long)]
    pub root_anchor: Option<f64>,
    /// PPO: `data` (q_sample of data, the paper) or `chain` (the behaviour policy's own guided
    /// chain).
    #[arg(long, value_enum)]
    pub states: Option<crate::rl::config::States>,
    /// PPO: actions per state, advantages normalised within each state's group.
    #[arg(long)]
    pub group_size: Option<usize>,
    /// PPO: log-probability over `all` feature dimensions or the `seen` ones.
    #[arg(long, value_enum)]
    pub logprob_dims: Option<crate::rl::config::LogProbDims>,
    /// PPO: average the log-probability over its dimensions.
    #[arg(long)]
    pub logprob_mean: bool,
}

impl Args {
    /// The config file (or, resuming, the run's saved config; else the paper's defaults) with
    /// the flags applied.
    pub fn config(&self) -> anyhow::Result<FinetuneConfig> {
        let mut c = match &self.config {
            Some(p) => FinetuneConfig::load(p)?,
            // Resuming a run with the paper's defaults would silently switch its method and
            // learning rate halfway.
            None if self.resume => saved_config(&self.out)?,
            None => FinetuneConfig::default(),
        };
        macro_rules! set {
            ($($flag:ident => $($field:ident).+),* $(,)?) => { $(if let Some(v) = self.$flag.clone() { c.$($field).+ = v; })* };
        }
        set!(sigma => sigma, gamma => gamma, lambda => lambda, lr => lr, inner_epochs => inner_epochs,
             batch => batch_size, behaviour => behaviour, t_min => t_min, t_max => t_max, seed => seed,
             steps => steps, w_sliding => rewards.sliding_weight, w_floating => rewards.floating_weight,
             w_penetration => rewards.penetration_weight, w_clipping => rewards.clipping_weight,
             policy_guidance => policy_guidance, method => method, anchor => anchor,
             reward_scale => reward_scale, late_steps => late_steps, grad_steps => grad_steps, root_anchor => root_anchor,
             states => states,
             group_size => group_size, logprob_dims => logprob_dims);
        if self.logprob_mean {
            c.logprob_mean = true;
        }
        if self.guidance_param.is_some() {
            c.guidance_param = self.guidance_param;
        }
        if self.normalise_rewards {
            c.normalise_rewards = true;
        }
        if let Some(s) = &self.contact_source {
            c.rewards.contact_source = match s.as_str() {
                "height" => ContactSource::Height,
                "predicted" => ContactSource::Predicted,
                "ramp" => ContactSource::Ramp,
                "swing-ramp" => ContactSource::SwingRamp,
                _ => {
                    anyhow::bail!("bad --contact-source {s:?}: expected height, predicted, ramp or swing-ramp")
                }
            };
        }
        c.validate()?;
        Ok(c)
    }
}

/// The `finetune` binary.
pub fn main() -> std::process::ExitCode {
    super::report(run(Args::parse()))
}

/// Runs one fine-tuning run: from a pretrained checkpoint or, with `--resume`, from its own.
pub fn run(args: Args) -> anyhow::Result<()> {
    let kernels = crate::device::cap_cpu_kernels_for_training();
    let cfg = args.config()?;
    args.threads.apply();
    let device = args.device.resolve()?;
    let spec = FinetuneSpec {
        pretrained: args.pretrained.clone(),
        data: args.data.clone(),
        split: args.split.parse().map_err(anyhow::Error::msg)?,
        out: args.out.clone(),
        resume: args.resume,
        save_every: args.save_every,
        eval_every: args.eval_every,
        eval_num: args.eval_num,
        eval_steps: args.eval_steps,
        eval_guidance: args.guidance,
    };
    let mut run = FinetuneRun::open(spec, cfg, device)?;
    let c = &run.rd.cfg;
    eprintln!(
        "finetune: {} samples, device {}, {kernels}, method {:?}, sigma {} gamma {} lambda {} lr {:e}, behaviour {}, from step {}",
        run.data.len(), crate::device::describe(device), c.method, c.sigma, c.gamma, c.lambda, c.lr, c.behaviour, run.step()
    );
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        // A second Ctrl-C while saving falls through to the default (kill): the swap is atomic.
        let _ = ctrlc::set_handler(move || stop.store(true, Ordering::SeqCst));
    }
    let bar = indicatif::ProgressBar::new(run.rd.cfg.steps);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:30} {pos}/{len} [{elapsed_precise}<{eta_precise}] {msg}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar.set_position(run.step());
    let method = run.rd.cfg.method;
    let result = run.train(
        &stop,
        |s| {
            bar.set_position(s.step);
            bar.set_message(progress_message(method, s));
        },
        |e| {
            let m = &e.metrics;
            bar.println(format!(
                "finetune: step {} eval skate {:.4} float {:.4} m penetrate {:.4} m clip {:.4} m",
                e.step, m.skate_ratio, m.float_m, m.penetrate_m, m.clip_m
            ))
        },
    );
    if let Err(e) = result {
        bar.abandon();
        return Err(e);
    }
    bar.finish();
    if stop.load(Ordering::SeqCst) {
        eprintln!("finetune: interrupted at step {}; saved", run.step());
    }
    eprintln!(
        "finetune: step {} checkpoint in {}",
        run.step(),
        args.out.display()
    );
    Ok(())
}

/// The progress bar's message after a step.
fn progress_message(method: Method, s: &StepStats) -> String {
    match method {
        Method::Ppo => format!(
            "R {:.3} (slide {:.3} float {:.3} pen {:.3} clip {:.3}) clip% {:.2} kl {:.1e} r [{:.2},{:.2}] Lsimple {:.4}",
            s.reward_total, s.reward_sliding, s.reward_floating, s.reward_penetration, s.reward_clipping,
            s.ppo.clip_fraction, s.ppo.approx_kl, s.ppo.ratio_min, s.ppo.ratio_max, s.l_simple
        ),
        Method::RewardGrad => format!(
            "cost {:.2} mm/frame (slide {:.3} float {:.3} pen {:.3}) anchor {:.4} Lsimple {:.4} |g| rl {:.2e} simple {:.2e}",
            s.cost_m * 1e3, s.reward_sliding, s.reward_floating, s.reward_penetration, s.l_anchor, s.l_simple,
            s.grad_norm_rl, s.grad_norm_simple
        ),
    }
}
