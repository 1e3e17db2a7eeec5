//! Per-part profile of one MDM pre-training step and of CFG sampling (results in
//! docs/benchmarks-mdm.md):
//! `cargo run --release --example profile_mdm -- DATA_DIR [CONFIG]` (CONFIG `small` by default;
//! DATA_DIR a HumanML3D-layout folder, e.g. written by `reindiffuse synth`).
//! Env: `PROFILE_THREADS` (libtorch intra-op threads), `PROFILE_REPS` (repetitions; the minimum is
//! reported, the box being shared), `PROFILE_BATCH` (default 64), `PROFILE_GEO=1` (time the
//! geometric losses even if the config's lambdas are 0).
use reindiffuse::diffusion::{masked_l2, GaussianDiffusion, NoiseRng};
use reindiffuse::model::{Checkpoint, Config, Mdm, TrainOptions, Trainer};
use reindiffuse::motion::dataset::{Dataset, Split};
use reindiffuse::motion::recover::recover_from_ric;
use reindiffuse::motion::skeleton::Skeleton;
use reindiffuse::text::{load_encoder, TextEncoder};
use std::collections::BTreeMap;
use std::time::Instant;
use tch::{Device, Kind, Tensor};

fn env<T: std::str::FromStr>(k: &str, d: T) -> T {
    std::env::var(k)
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(d)
}

/// Minimum wall time (ms) per named part over the repetitions.
#[derive(Default)]
struct Timer(BTreeMap<&'static str, f64>);

impl Timer {
    fn time<R>(&mut self, name: &'static str, f: impl FnOnce() -> R) -> R {
        let t0 = Instant::now();
        let r = f();
        let ms = t0.elapsed().as_secs_f64() * 1e3;
        let e = self.0.entry(name).or_insert(f64::INFINITY);
        *e = e.min(ms);
        r
    }
}

// Over 120 lines: a profiling script, each stage timed in turn and printed as it goes.
fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let data_dir = args.get(1).expect("usage: profile_mdm DATA_DIR [CONFIG]");
    let cfg = Config::from_name_or_file(args.get(2).map(String::as_str).unwrap_or("small"))?;
    if let Some(n) = std::env::var("PROFILE_THREADS")
        .ok()
        .and_then(|s| s.parse::<i32>().ok())
    {
        tch::set_num_threads(n);
    }
    let reps: usize = env("PROFILE_REPS", 5);
    let batch: usize = env("PROFILE_BATCH", 64);
    let device = Device::Cpu;
    let skel = Skeleton::for_feature_dim(cfg.input_feats() as usize).expect("skeleton");
    let t0 = Instant::now();
    let data = Dataset::open(data_dir, Split::Train, skel)?;
    println!(
        "dataset: {} samples, opened in {:.1} s",
        data.len(),
        t0.elapsed().as_secs_f64()
    );
    tch::manual_seed(0);
    let model = Mdm::new(&cfg, device)?;
    println!(
        "config: {} parameters, {} threads (interop {})",
        model.num_parameters(),
        tch::get_num_threads(),
        tch::get_num_interop_threads()
    );
    let text = load_encoder(&cfg.text_encoder, device)?;
    let opts = TrainOptions {
        batch,
        seed: 0,
        micro_batch: env("PROFILE_MICRO", 16),
        ..Default::default()
    };
    let mut tr = Trainer::new(model, text, data.normalizer.clone(), skel, opts)?;
    let geo = std::env::var_os("PROFILE_GEO").is_some();

    // Text: distinct captions of the corpus, and the cost of a cold MiniLM batch.
    let mut distinct: Vec<&str> = data
        .samples
        .iter()
        .flat_map(|s| s.captions.iter().map(|c| c.text.as_str()))
        .collect();
    distinct.sort_unstable();
    distinct.dedup();
    println!("distinct captions: {}", distinct.len());

    let mut tm = Timer::default();
    let mut rng = NoiseRng::new(1);
    let t0 = Instant::now();
    if std::env::var_os("PROFILE_COLD").is_none() {
        let n = tr.warm_text(&data, |_, _| {})?;
        println!(
            "pre-encoded {n} captions in {:.1} s",
            t0.elapsed().as_secs_f64()
        );
    }
    if let Some(n) = std::env::var("PROFILE_LOOP")
        .ok()
        .and_then(|s| s.parse::<usize>().ok())
    {
        // Only train steps (for `perf record`).
        let t0 = Instant::now();
        for _ in 0..n {
            tr.train_step(&data)?;
        }
        println!(
            "{n} train steps: {:.1} ms/step",
            t0.elapsed().as_secs_f64() * 1e3 / n as f64
        );
        return Ok(());
    }
    let mut frames = Vec::new();
    for rep in 0..=reps {
        let reindiffuse::motion::batch::Batch {
            x0, mask, texts, ..
        } = tm.time("1 batch assembly", || tr.batch(&data))?;
        frames.push(x0.size()[1]);
        let refs: Vec<&str> = texts.iter().map(String::as_str).collect();
        if rep == 0 {
            // Cold: nothing cached yet.
            let _ = tm.time("2a text cold (64 new captions)", || tr.text.encode(&refs))?;
        }
        let emb = tm.time("2b text cached", || tr.text.encode(&refs))?;
        let b = x0.size()[0];
        let (pred, simple) = tm.time("3 forward + L_simple", || {
            let t = rng.randint(tr.diffusion.num_steps() as i64, b as usize, device);
            let noise = rng.randn(&x0.size(), device);
            let x_t = tr.diffusion.q_sample(&x0, &t, &noise);
            let keep = tr.model.net.random_cond_keep(b, device);
            let pred = tr.model.forward_btf(
                &x_t,
                &tr.diffusion.model_timesteps(&t),
                &emb,
                Some(&keep),
                Some(&mask),
                true,
            );
            let l = masked_l2(&x0, &pred, &mask).mean(Kind::Float);
            (pred, l)
        });
        let loss = if geo {
            let l = tm.time("4 geometric losses (2x recover_from_ric + xyz)", || {
                let gt = recover_from_ric(&tr.normalizer.denormalize(&x0), skel);
                let pr = recover_from_ric(&tr.normalizer.denormalize(&pred), skel);
                let (bb, tt, _) = x0.size3().unwrap();
                let j = skel.num_joints() as i64;
                masked_l2(
                    &gt.reshape([bb, tt, j * 3]),
                    &pr.reshape([bb, tt, j * 3]),
                    &mask,
                )
                .mean(Kind::Float)
            });
            simple + l
        } else {
            simple
        };
        let _ = tm.time("5 loss.item()", || loss.double_value(&[]));
        tm.time("6 zero_grad + backward", || {
            tr.opt.zero_grad();
            loss.backward()
        });
        tm.time("7 AdamW step", || tr.opt.step());
        if rep == 0 {
            tm.0.clear(); // warm-up
        }
    }
    let mut sum = 0.0;
    for (k, v) in &tm.0 {
        if !k.starts_with("2a") {
            sum += v;
        }
        println!("{k:<48} {v:>9.1} ms");
    }
    println!(
        "{:<48} {sum:>9.1} ms  (padded frames per batch: {frames:?})",
        "sum of per-part minima (warm)"
    );

    // Whole train_step, as the pretrain loop runs it.
    let mut best = f64::INFINITY;
    for _ in 0..reps {
        let t0 = Instant::now();
        tr.train_step(&data)?;
        best = best.min(t0.elapsed().as_secs_f64() * 1e3);
    }
    println!("{:<48} {best:>9.1} ms", "Trainer::train_step (min)");

    // Sampling: 50-step CFG at batch 1, 196 frames.
    let ck = Checkpoint::from_parts(
        tr.model,
        tr.normalizer,
        load_encoder(&cfg.text_encoder, device)?,
    )?;
    let s = ck.sampler();
    let _ = s.sample(
        &["a person walks forward"],
        &[196],
        0,
        50.min(cfg.diffusion_steps),
        2.5,
    )?;
    let mut best = f64::INFINITY;
    for _ in 0..reps {
        let t0 = Instant::now();
        let _ = s.sample(
            &["a person walks forward"],
            &[196],
            0,
            50.min(cfg.diffusion_steps),
            2.5,
        )?;
        best = best.min(t0.elapsed().as_secs_f64());
    }
    println!(
        "{:<48} {best:>9.3} s",
        "sample 50 steps B=1 T=196 CFG 2.5 (min)"
    );
    let x = Tensor::randn([1, 196, cfg.input_feats()], (Kind::Float, device));
    let emb = ck.text.encode(&["a person walks forward"])?;
    let t = Tensor::from_slice(&[10i64]);
    let mut best = f64::INFINITY;
    for _ in 0..reps * 5 {
        let t0 = Instant::now();
        let _ = tch::no_grad(|| ck.model.forward_cfg_btf(&x, &t, &emb, 2.5, None));
        best = best.min(t0.elapsed().as_secs_f64() * 1e3);
    }
    println!(
        "{:<48} {best:>9.2} ms",
        "one CFG forward B=1 (2 in the batch) (min)"
    );
    let _ = GaussianDiffusion::cosine(10);
    Ok(())
}
