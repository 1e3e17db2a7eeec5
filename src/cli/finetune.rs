//! `finetune`: ReinDiffuse PPO fine-tuning of a pretrained MDM (paper, Sec. 4).
//!
//! Writes a self-contained checkpoint folder (loadable by `reindiffuse generate`) with
//! `log.csv`, `eval.csv`, `reward.png` and `l_simple.png`; checkpoints are swapped in atomically, so a crash or a
//! NaN keeps the last good one. Ctrl-C saves and exits.
use crate::device::DeviceSpec;
use crate::motion::dataset::{Dataset, Split};
use crate::motion::io::{recover_dir, write_atomic, write_dir_atomic};
use crate::motion::skeleton::Skeleton;
use crate::rl::config::{Behaviour, FinetuneConfig};
use crate::rl::rewards::ContactSource;
use crate::rl::trainer::{ReinDiffuse, StepStats};
use anyhow::{ensure, Context};
use clap::Parser;
use std::path::{Path, PathBuf};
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
    /// Config file (JSON or YAML, the fields of `FinetuneConfig`); flags override it.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Continue the run in --out exactly (optimizer, step, random stream).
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
    #[arg(long, default_value_t = 2.5)]
    pub guidance: f64,
    /// auto, cpu, cuda or cuda:N.
    #[arg(long, default_value = "auto")]
    pub device: DeviceSpec,
    #[command(flatten)]
    pub threads: super::ThreadsArg,
    /// Dataset split to train on.
    #[arg(long, default_value = "train")]
    pub split: String,
    #[arg(long)]
    pub sigma: Option<f64>,
    #[arg(long)]
    pub gamma: Option<f64>,
    #[arg(long)]
    pub lambda: Option<f64>,
    #[arg(long)]
    pub lr: Option<f64>,
    #[arg(long)]
    pub inner_epochs: Option<usize>,
    #[arg(long)]
    pub batch: Option<usize>,
    /// `frozen` (the paper), `refresh-every N` (standard PPO) or `single` (no importance sampling).
    #[arg(long)]
    pub behaviour: Option<Behaviour>,
    /// Standardise rewards per batch (off in the paper).
    #[arg(long)]
    pub normalise_rewards: bool,
    #[arg(long)]
    pub t_min: Option<i64>,
    #[arg(long)]
    pub t_max: Option<i64>,
    #[arg(long)]
    pub w_sliding: Option<f64>,
    #[arg(long)]
    pub w_floating: Option<f64>,
    #[arg(long)]
    pub w_penetration: Option<f64>,
    #[arg(long)]
    pub w_clipping: Option<f64>,
    /// `height` (foot below 5 cm, default) or `predicted` (the action's contact channels).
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
    #[arg(long)]
    pub seed: Option<u64>,
    /// `ppo` (the paper's PPO with importance sampling) or `reward-grad` (the rewards'
    /// gradient through the sampler's last step; docs/rl.md).
    #[arg(long, value_enum)]
    pub method: Option<crate::rl::config::Method>,
    /// reward-grad: weight of the L2 to the frozen model's x0.
    #[arg(long)]
    pub anchor: Option<f64>,
    /// reward-grad: weight of the physical cost (per metre).
    #[arg(long)]
    pub reward_scale: Option<f64>,
    /// reward-grad and PPO with --states chain: states from the chain's last K steps.
    #[arg(long)]
    pub late_steps: Option<usize>,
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
    /// The config file (or the paper's defaults) with the flags applied.
    pub fn config(&self) -> anyhow::Result<FinetuneConfig> {
        let mut c = match &self.config {
            Some(p) => FinetuneConfig::load(p)?,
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
             reward_scale => reward_scale, late_steps => late_steps, states => states,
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
                _ => anyhow::bail!("bad --contact-source {s:?}: expected height or predicted"),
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

/// Runs a fine-tuning session.
pub fn run(args: Args) -> anyhow::Result<()> {
    ensure!(args.save_every > 0, "--save-every must be positive");
    let cfg = args.config()?;
    args.threads.apply();
    let device = args.device.resolve()?;
    let split: Split = args.split.parse().map_err(anyhow::Error::msg)?;
    let mut rd = if args.resume {
        let dir = recover_dir(&args.out)
            .with_context(|| format!("--resume: no checkpoint at {}", args.out.display()))?;
        ReinDiffuse::resume(&dir, &args.pretrained, cfg, device)?
    } else {
        ensure!(
            !args.out.exists() || std::fs::read_dir(&args.out)?.next().is_none(),
            "{} exists and is not empty: pass --resume to continue it, or choose another --out",
            args.out.display()
        );
        ReinDiffuse::new(&args.pretrained, cfg, device)?
    };
    let skel: &'static Skeleton = rd.rl.skeleton;
    let data = Dataset::open(&args.data, split, skel)?;
    ensure!(
        !data.is_empty(),
        "{}: no motions of usable length in split {}",
        args.data.display(),
        args.split
    );
    check_statistics(&data, &rd)?;
    let prompts = eval_prompts(&args.data, skel, &data, args.eval_num)?;

    let mut log = if args.resume {
        read_log(&args.out.join("log.csv"), rd.step)?
    } else {
        Vec::new()
    };
    let mut evals: Vec<String> = if args.resume {
        read_lines(&args.out.join("eval.csv"))?
    } else {
        Vec::new()
    };
    eprintln!(
        "finetune: {} samples, device {}, method {:?}, sigma {} gamma {} lambda {} lr {:e}, behaviour {}, from step {}",
        data.len(), crate::device::describe(device), rd.cfg.method, rd.cfg.sigma, rd.cfg.gamma, rd.cfg.lambda, rd.cfg.lr, rd.cfg.behaviour, rd.step
    );

    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        // A second Ctrl-C while saving falls through to the default (kill): the swap is atomic.
        let _ = ctrlc::set_handler(move || stop.store(true, Ordering::SeqCst));
    }
    let save = |rd: &ReinDiffuse, log: &[StepStats], evals: &[String]| -> anyhow::Result<()> {
        write_dir_atomic(&args.out, |tmp| {
            rd.save(tmp, &args.pretrained)?;
            write_logs(tmp, log, evals)
        })
    };

    let total = rd.cfg.steps;
    let bar = indicatif::ProgressBar::new(total);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:30} {pos}/{len} [{elapsed_precise}<{eta_precise}] {msg}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar.set_position(rd.step);
    if rd.step == 0 && args.eval_every > 0 {
        evals.push(evaluate(&rd, &prompts, &args)?);
    }
    let (t0, secs0) = (std::time::Instant::now(), log.last().map_or(0.0, |s: &StepStats| s.secs));
    while rd.step < total {
        if stop.load(Ordering::SeqCst) {
            bar.println(format!("finetune: interrupted at step {}; saving", rd.step));
            break;
        }
        let s = match rd.train_step(&data) {
            Ok(s) => StepStats { secs: secs0 + t0.elapsed().as_secs_f64(), ..s },
            Err(e) => {
                bar.abandon();
                return Err(e.context(format!(
                    "training stopped; the last good checkpoint in {} is intact (resume with --resume)",
                    args.out.display()
                )));
            }
        };
        log.push(s);
        bar.set_position(rd.step);
        bar.set_message(match rd.cfg.method {
            crate::rl::config::Method::Ppo => format!(
                "R {:.3} (slide {:.3} float {:.3} pen {:.3} clip {:.3}) clip% {:.2} kl {:.1e} r [{:.2},{:.2}] Lsimple {:.4}",
                s.reward_total, s.reward_sliding, s.reward_floating, s.reward_penetration, s.reward_clipping,
                s.ppo.clip_fraction, s.ppo.approx_kl, s.ppo.ratio_min, s.ppo.ratio_max, s.l_simple
            ),
            crate::rl::config::Method::RewardGrad => format!(
                "cost {:.2} mm/frame (slide {:.3} float {:.3} pen {:.3}) anchor {:.4} Lsimple {:.4} |g| rl {:.2e} simple {:.2e}",
                s.cost_m * 1e3, s.reward_sliding, s.reward_floating, s.reward_penetration, s.l_anchor, s.l_simple,
                s.grad_norm_rl, s.grad_norm_simple
            ),
        });
        if args.eval_every > 0 && rd.step % args.eval_every == 0 {
            let line = evaluate(&rd, &prompts, &args)?;
            bar.println(format!("finetune: step {} eval {}", rd.step, line));
            evals.push(line);
        }
        if rd.step % args.save_every == 0 {
            save(&rd, &log, &evals)?;
        }
    }
    save(&rd, &log, &evals)?;
    bar.finish();
    eprintln!(
        "finetune: step {} checkpoint in {}",
        rd.step,
        args.out.display()
    );
    Ok(())
}

/// The model and the dataset must share the feature statistics the model was trained with.
fn check_statistics(data: &Dataset, rd: &ReinDiffuse) -> anyhow::Result<()> {
    let diff = (&data.normalizer.mean - &rd.rl.normalizer.mean)
        .abs()
        .max()
        .double_value(&[])
        .max(
            (&data.normalizer.std - &rd.rl.normalizer.std)
                .abs()
                .max()
                .double_value(&[]),
        );
    ensure!(
        diff < 1e-4,
        "{}: Mean/Std differ from the checkpoint's (max diff {diff:.3e}): fine-tune on the data the model was pretrained with",
        data.root.display()
    );
    Ok(())
}

/// `(caption, frames)` pairs for the periodic evaluation: the val split if present, else the data.
fn eval_prompts(
    root: &Path,
    skel: &'static Skeleton,
    data: &Dataset,
    n: usize,
) -> anyhow::Result<Vec<(String, usize)>> {
    let val = Dataset::open(root, Split::Val, skel)
        .ok()
        .filter(|d| !d.is_empty());
    let src = val.as_ref().unwrap_or(data);
    Ok(src
        .samples
        .iter()
        .take(n)
        .map(|s| {
            (
                s.captions[0].text.clone(),
                s.len().min(crate::motion::padding::MAX_FRAMES),
            )
        })
        .collect())
}

/// `step,skate_ratio,float_m,penetrate_m,clip_m` of plain-x0 samples (fixed seed, so comparable).
fn evaluate(rd: &ReinDiffuse, prompts: &[(String, usize)], args: &Args) -> anyhow::Result<String> {
    if prompts.is_empty() {
        return Ok(format!("{},,,,", rd.step));
    }
    let texts: Vec<&str> = prompts.iter().map(|p| p.0.as_str()).collect();
    let lengths: Vec<usize> = prompts.iter().map(|p| p.1).collect();
    let m = rd.evaluate_physics(&texts, &lengths, 1234, args.eval_steps, args.guidance)?;
    Ok(format!(
        "{},{:.6},{:.6},{:.6},{:.6}",
        rd.step, m.skate_ratio, m.float_m, m.penetrate_m, m.clip_m
    ))
}

const EVAL_HEADER: &str = "step,skate_ratio,float_m,penetrate_m,clip_m";

fn write_logs(dir: &Path, log: &[StepStats], evals: &[String]) -> anyhow::Result<()> {
    let mut csv = StepStats::COLUMNS.join(",") + "\n";
    for s in log {
        csv += &s.values().map(|v| format!("{v}")).join(",");
        csv.push('\n');
    }
    write_atomic(dir.join("log.csv"), csv.as_bytes())?;
    let mut ev = String::from(EVAL_HEADER) + "\n";
    for l in evals {
        ev += l;
        ev.push('\n');
    }
    write_atomic(dir.join("eval.csv"), ev.as_bytes())?;
    let series = |f: fn(&StepStats) -> f64| {
        log.iter()
            .map(|s| (s.step as f64, f(s)))
            .collect::<Vec<_>>()
    };
    crate::cli::plot::loss_curve_png(
        &series(|s| s.reward_total.max(1e-9)),
        &dir.join("reward.png"),
    )?;
    crate::cli::plot::loss_curve_png(&series(|s| s.l_simple), &dir.join("l_simple.png"))?;
    Ok(())
}

fn read_lines(path: &Path) -> anyhow::Result<Vec<String>> {
    if !path.exists() {
        return Ok(Vec::new());
    }
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    Ok(text
        .lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .map(str::to_string)
        .collect())
}

/// The rows of `log.csv` up to `step` (a resumed run continues the log).
fn read_log(path: &Path, step: u64) -> anyhow::Result<Vec<StepStats>> {
    let mut out = Vec::new();
    for (i, line) in read_lines(path)?.iter().enumerate() {
        let v: Vec<f64> = line
            .split(',')
            .map(|x| x.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .with_context(|| format!("{}:{}: bad row", path.display(), i + 2))?;
        ensure!(
            v.len() == 14 || v.len() == 15 || v.len() == StepStats::COLUMNS.len(),
            "{}:{}: expected {} columns, got {}",
            path.display(),
            i + 2,
            StepStats::COLUMNS.len(),
            v.len()
        );
        let s = StepStats::from_values(&v);
        if s.step <= step {
            out.push(s);
        }
    }
    Ok(out)
}
