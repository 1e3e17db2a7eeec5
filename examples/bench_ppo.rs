//! Benchmark of one ReinDiffuse PPO step in tch (results in docs/benchmarks-ppo.md):
//! `cargo run --release --example bench_ppo -- CONFIG DATA [FINETUNE]` with CONFIG `small` or
//! `mdm`, DATA a HumanML3D-layout folder (e.g. `reindiffuse synth --out /tmp/ppo-corpus --count
//! 300 --seed 1`) and FINETUNE an optional fine-tuning config file (YAML/JSON, loaded as
//! `finetune --config` loads it, e.g. `models/finetune-ppo.yaml`).
//!
//! Saves a freshly initialised MDM of CONFIG (with DATA's Mean/Std) as the "pretrained"
//! checkpoint in a temp dir, builds `rl::trainer::ReinDiffuse` on it with FINETUNE (without it:
//! the paper's defaults, batch 32, 4 inner epochs, sigma 0.15, frozen behaviour policy) and times
//! `ReinDiffuse::train_step`: 1 warm-up, then `BENCH_REPS` (default 5) reps; prints min/median
//! seconds per step, steps/s and the peak resident memory (VmHWM). `BENCH_THREADS` sets libtorch's
//! intra-op threads (the CLI default is 1). The captions are embedded before timing (as `pretrain`
//! does with `warm_text`), so the steps measure the PPO update and not MiniLM; `BENCH_COLD_TEXT=1`
//! skips that, so each step also embeds its captions that are not cached yet.
//!
//! `mdm` is the official architecture except for the text encoder: its CLIP (512-d) has no
//! weights here, so the bench uses MiniLM (`text_dim` 384), which changes only `embed_text`
//! (384x512 instead of 512x512 weights).
//!
//! `BENCH_PROFILE=1` additionally times the parts of the step. Paper defaults: batch + text,
//! draws, behaviour forward, rewards, and per inner epoch forward, backward, grad clip, AdamW,
//! with the calls `train_step` made when the earlier series ran (one RL forward and one backward
//! per epoch; `train_step` now adds a separate L_simple forward and backs the two terms up one
//! after the other to log their gradient norms). With `states: chain` (FINETUNE): the chain
//! sampling of the states alone (`reward_grad::chain_state` from noise to the last step, per
//! chain step), and `train_step` with `states: data` (the same step without the chain).
use reindiffuse::diffusion::{masked_l2, NoiseRng};
use reindiffuse::model::checkpoint::save_normalizer;
use reindiffuse::model::{Config, Mdm};
use reindiffuse::motion::dataset::{Dataset, Split};
use reindiffuse::motion::padding::MAX_FRAMES;
use reindiffuse::motion::recover::recover_from_ric;
use reindiffuse::motion::skeleton::T2M;
use reindiffuse::optim::clip_grad_norm;
use reindiffuse::rl::config::{FinetuneConfig, States};
use reindiffuse::rl::ppo::ppo_clip_loss;
use reindiffuse::rl::reward_grad::chain_state;
use reindiffuse::rl::rewards::frame_rewards;
use reindiffuse::rl::trainer::ReinDiffuse;
use std::path::PathBuf;
use std::time::Instant;
use tch::{Device, Kind, Tensor};

/// `VmHWM` (peak) or `VmRSS` (now) of this process, MiB.
fn rss_mib(key: &str) -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with(key))
                .and_then(|l| l.split_whitespace().nth(1)?.parse::<f64>().ok())
        })
        .map(|kib| kib / 1024.0)
        .unwrap_or(f64::NAN)
}

fn min_median(v: &[f64]) -> (f64, f64) {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    let med = if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    };
    (s[0], med)
}

fn env<T: std::str::FromStr>(name: &str) -> Option<T> {
    std::env::var(name).ok().and_then(|s| s.parse().ok())
}

// Over 120 lines: a benchmark script, each configuration timed in turn.
fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    anyhow::ensure!(
        args.len() >= 3,
        "usage: bench_ppo small|mdm DATA [FINETUNE_CONFIG]"
    );
    let name = args[1].as_str();
    let data_dir = PathBuf::from(&args[2]);
    if let Some(n) = env::<i32>("BENCH_THREADS") {
        tch::set_num_threads(n);
    }
    let reps: usize = env("BENCH_REPS").unwrap_or(5).max(1);

    let mut cfg = Config::from_name_or_file(name)?;
    if cfg.text_encoder == "clip" {
        // No CLIP weights here: MiniLM instead (only embed_text's input width changes).
        cfg.text_encoder = "minilm".into();
        cfg.text_dim = 384;
    }
    let data = Dataset::open(&data_dir, Split::Train, &T2M)?;
    anyhow::ensure!(
        !data.is_empty(),
        "{}: no usable motions",
        data_dir.display()
    );

    // A random-init "pretrained" checkpoint: timing does not depend on the weights' values.
    let tmp = tempfile::tempdir()?;
    tch::manual_seed(0);
    let m = Mdm::new(&cfg, Device::Cpu)?;
    let n_par = m.num_parameters();
    m.save(tmp.path())?;
    save_normalizer(&data.normalizer, tmp.path())?;
    drop(m);

    // FINETUNE as `finetune --config` reads it; none: the paper's defaults (batch 32, 4 inner
    // epochs, sigma 0.15, frozen behaviour, q_sample states of data).
    let fcfg = match args.get(3) {
        Some(p) => FinetuneConfig::load(std::path::Path::new(p))?,
        None => FinetuneConfig::default(),
    };
    let mut rd = ReinDiffuse::new(tmp.path(), fcfg.clone(), Device::Cpu)?;
    let captions: Vec<&str> = data
        .samples
        .iter()
        .flat_map(|s| s.captions.iter().map(|c| c.text.as_str()))
        .collect();
    let t0 = Instant::now();
    // BENCH_COLD_TEXT: leave the cache empty, as `finetune` does: steps then embed the captions
    // they have not seen yet.
    let n_txt = if std::env::var_os("BENCH_COLD_TEXT").is_some() {
        0
    } else {
        rd.rl.text.warm(&captions, 64, |_, _| {})?
    };
    println!(
        "config {name}: {n_par} parameters, {} motions, {n_txt} captions embedded in {:.1} s, threads {}",
        data.len(),
        t0.elapsed().as_secs_f64(),
        tch::get_num_threads()
    );
    println!(
        "PPO step ({}): method {:?}, batch {}, T={MAX_FRAMES}, {} inner epochs, sigma {}, gamma {}, \
         lambda {}, lr {:e}, behaviour {}",
        args.get(3).map_or("paper defaults", String::as_str),
        fcfg.method,
        fcfg.batch_size,
        fcfg.inner_epochs,
        fcfg.sigma,
        fcfg.gamma,
        fcfg.lambda,
        fcfg.lr,
        fcfg.behaviour
    );
    println!(
        "  states {:?} (late_steps {} of sample_steps {}), group_size {}, logprob_dims {:?}, \
         logprob_mean {}, policy_guidance {}, guidance_param {:?}, rewards.max_flight_s {:?}",
        fcfg.states,
        fcfg.late_steps,
        fcfg.sample_steps,
        fcfg.group_size,
        fcfg.logprob_dims,
        fcfg.logprob_mean,
        fcfg.policy_guidance,
        fcfg.guidance_param,
        fcfg.rewards.max_flight_s
    );
    if fcfg.states == States::Chain {
        // The chain's schedule, to check against tools/bench_ppo_torch.py's.
        let trained = cfg.diffusion_steps;
        let chain = rd.chain_schedule(&rd.behaviour)?;
        let n = chain.num_steps();
        let ac = &chain.alphas_cumprod;
        println!(
            "  chain schedule: {n} of {trained} steps, timestep_map[..3] {:?} [-3..] {:?}, \
             alphas_cumprod[0, 1, {}, -2, -1] {:.9} {:.9} {:.9} {:.9} {:.9e}, sum {:.9}",
            &chain.timestep_map[..3],
            &chain.timestep_map[n - 3..],
            n / 2,
            ac[0],
            ac[1],
            ac[n / 2],
            ac[n - 2],
            ac[n - 1],
            ac.iter().sum::<f64>()
        );
    }

    // Model, optimizer state, MiniLM and the corpus, before any step (the PyTorch anchor holds
    // neither MiniLM nor the corpus).
    println!("RSS before the first step: {:.0} MiB", rss_mib("VmRSS"));
    let s = rd.train_step(&data)?; // warm-up
    println!(
        "warm-up: reward_total {:.3}, loss {:.4}",
        s.reward_total, s.loss
    );
    let mut times = Vec::with_capacity(reps);
    for _ in 0..reps {
        let t0 = Instant::now();
        rd.train_step(&data)?;
        times.push(t0.elapsed().as_secs_f64());
    }
    let (min, med) = min_median(&times);
    let all: Vec<String> = times.iter().map(|t| format!("{t:.3}")).collect();
    println!("train_step x{reps}: [{}] s", all.join(", "));
    println!(
        "min {min:.3} s/step, median {med:.3} s/step, {:.3} steps/s (from min)",
        1.0 / min
    );

    if std::env::var_os("BENCH_PROFILE").is_some() {
        if rd.cfg.states == States::Chain {
            profile_chain(&mut rd, &data, reps)?;
        } else {
            profile(&mut rd, &data, reps)?;
        }
    }
    println!("peak RSS: {:.0} MiB", rss_mib("VmHWM"));
    Ok(())
}

/// The parts of `ReinDiffuse::train_step`, timed separately with the calls it makes (run after
/// the timed steps; the AdamW updates it applies change nothing about the cost).
fn profile(rd: &mut ReinDiffuse, data: &Dataset, reps: usize) -> anyhow::Result<()> {
    let cfg = &rd.cfg;
    let dev = Device::Cpu;
    let mut best = [f64::INFINITY; 8];
    let names = [
        "batch + text lookup",
        "q_sample + draws",
        "behaviour forward + log-prob",
        "rewards (denormalise, recover_from_ric, frame_rewards)",
        "one inner epoch: forward + losses",
        "one inner epoch: zero_grad + backward",
        "one inner epoch: grad-norm clip (optim::clip_grad_norm)",
        "one inner epoch: AdamW step",
    ];
    for r in 0..reps {
        let mut rng = NoiseRng::new(1000 + r as u64);
        let mut lap = {
            let mut t = Instant::now();
            move || {
                let e = t.elapsed().as_secs_f64();
                t = Instant::now();
                e
            }
        };
        let mut tick = |i: usize, e: f64| best[i] = best[i].min(e);
        let (batch, emb) = rd.draw_batch(data, &mut rng)?;
        let (x0, mask) = (&batch.x0, &batch.mask);
        let b = x0.size()[0];
        tick(0, lap());
        let t = rng.randint(rd.diffusion.num_steps() as i64, b as usize, dev);
        let noise = rng.randn(&x0.size(), dev);
        let x_t = rd.diffusion.q_sample(x0, &t, &noise);
        let tm = rd.diffusion.model_timesteps(&t);
        let keep = Tensor::ones([b], (Kind::Float, dev));
        let maskf = mask.to_kind(Kind::Float);
        tick(1, lap());
        let (actions, logp_b) = tch::no_grad(|| {
            let mu = rd
                .behaviour
                .forward_btf(&x_t, &tm, &emb, Some(&keep), Some(mask), false);
            let v = rng.randn(&mu.size(), dev);
            let a = rd.policy.sample(&mu, &v);
            let lp = rd.policy.frame_log_prob(&a, &mu, &maskf);
            (a, lp)
        });
        tick(2, lap());
        let rewards = tch::no_grad(|| {
            let feats = rd.rl.normalizer.denormalize(&actions);
            let joints = recover_from_ric(&feats, rd.rl.skeleton);
            let contacts = feats.narrow(-1, rd.rl.skeleton.feature_dim() as i64 - 4, 4);
            let parts = frame_rewards(
                &joints,
                Some(&contacts),
                &maskf,
                rd.rl.skeleton,
                &cfg.rewards,
            );
            let _ = parts.means(&maskf);
            parts.total
        });
        tick(3, lap());
        let mu = rd
            .rl
            .model
            .forward_btf(&x_t, &tm, &emb, Some(&keep), Some(mask), false);
        let logp = rd.policy.frame_log_prob(&actions, &mu, &maskf);
        let (l_rl, _) = ppo_clip_loss(&logp, &logp_b, &rewards, &maskf, cfg.gamma);
        let l_simple = masked_l2(&mu, x0, mask).mean(Kind::Float);
        let loss = &l_rl + &l_simple * cfg.lambda;
        let _ = loss.double_value(&[]);
        tick(4, lap());
        rd.opt.zero_grad();
        loss.backward();
        tick(5, lap());
        clip_grad_norm(&rd.rl.model.vs, cfg.grad_clip);
        tick(6, lap());
        rd.opt.step();
        tick(7, lap());
    }
    println!("profile (min of {reps}):");
    for (n, t) in names.iter().zip(best) {
        println!("  {n}: {:.1} ms", t * 1e3);
    }
    Ok(())
}

/// `states: chain`: the chain sampling of the states alone (the guided chain from noise to the
/// last respaced step, i.e. the longest chain a step draws: `sample_steps - 1` CFG forwards), and
/// `train_step` with `states: data`, which is the same step without the chain (its q_sample states
/// are drawn anyway, for L_simple). A step draws its state at a step uniform among the last
/// `late_steps`, so it runs on average `sample_steps - 1 - (late_steps - 1) / 2` chain steps.
fn profile_chain(rd: &mut ReinDiffuse, data: &Dataset, reps: usize) -> anyhow::Result<()> {
    let chain = rd.chain_schedule(&rd.behaviour)?;
    let guidance = rd.sampling_guidance();
    let n_chain = chain.num_steps() - 1;
    let late = rd.cfg.late_steps.clamp(1, chain.num_steps());
    let mean_steps = n_chain as f64 - (late - 1) as f64 / 2.0;
    let mut chain_t = Vec::with_capacity(reps);
    for r in 0..reps {
        let mut rng = NoiseRng::new(2000 + r as u64);
        let (batch, emb) = rd.draw_batch(data, &mut rng)?;
        let shape = [
            batch.mask.size()[0],
            batch.mask.size()[1],
            rd.behaviour.config().input_feats(),
        ];
        let t0 = Instant::now();
        let x = chain_state(
            &rd.behaviour,
            &chain,
            &emb,
            &batch.mask,
            &shape,
            guidance,
            0,
            &mut rng,
        );
        let _ = x.double_value(&[0, 0, 0]);
        chain_t.push(t0.elapsed().as_secs_f64());
    }
    let (cmin, cmed) = min_median(&chain_t);
    rd.cfg.states = States::Data;
    let mut rest = Vec::with_capacity(reps);
    for _ in 0..reps {
        let t0 = Instant::now();
        rd.train_step(data)?;
        rest.push(t0.elapsed().as_secs_f64());
    }
    rd.cfg.states = States::Chain;
    let (rmin, rmed) = min_median(&rest);
    println!("profile (min / median of {reps}):");
    println!(
        "  chain to the last step ({n_chain} CFG steps, guidance {guidance}, batch {}): \
         {cmin:.3} / {cmed:.3} s, {:.1} ms per chain step; a step's mean chain \
         ({mean_steps:.1} steps): {:.3} s",
        rd.cfg.batch_size,
        cmin / n_chain as f64 * 1e3,
        cmin / n_chain as f64 * mean_steps
    );
    println!(
        "  train_step with states: data (the step without the chain): {rmin:.3} / {rmed:.3} s"
    );
    Ok(())
}
