//! Benchmark of the MDM in tch (results in docs/benchmarks-mdm.md):
//! `cargo run --example bench_mdm -- CONFIG [DEVICE]` with CONFIG `small` or `mdm`.
//! Times one training step (forward + backward + AdamW, batch 64, 196 frames) and 50-step CFG
//! sampling of 196 frames at batch 1 and 32; prints the peak resident memory (VmHWM).
//! `BENCH_THREADS` sets libtorch's intra-op threads, `BENCH_REPS` the repetitions.
use reindiffuse::diffusion::{masked_l2, GaussianDiffusion, NoiseRng};
use reindiffuse::model::{Config, Mdm};
use reindiffuse::motion::padding::length_mask;
use reindiffuse::optim::AdamW;
use std::time::Instant;
use tch::{Device, Kind, Tensor};

fn peak_rss_mib() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM"))
                .map(|l| l.split_whitespace().nth(1).unwrap().parse::<f64>().unwrap() / 1024.0)
        })
        .unwrap_or(f64::NAN)
}

fn sync(d: Device) {
    if let Device::Cuda(i) = d {
        tch::Cuda::synchronize(i as i64);
    }
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let name = args.get(1).map(String::as_str).unwrap_or("small");
    let device = match args.get(2).map(String::as_str) {
        Some("cuda") => Device::Cuda(0),
        _ => Device::Cpu,
    };
    if let Some(n) = std::env::var("BENCH_THREADS")
        .ok()
        .and_then(|s| s.parse::<i32>().ok())
    {
        tch::set_num_threads(n);
    }
    let reps: usize = std::env::var("BENCH_REPS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(5);
    let cfg = Config::from_name_or_file(name)?;
    tch::manual_seed(0);
    let m = Mdm::new(&cfg, device)?;
    let f = cfg.input_feats();
    let frames = 196i64;
    println!(
        "config {name}: {} parameters, device {device:?}, threads {}",
        m.num_parameters(),
        tch::get_num_threads()
    );

    // Training step: batch 64 (BENCH_TRAIN_BATCH), 196 frames.
    let b: i64 = std::env::var("BENCH_TRAIN_BATCH")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(64);
    let d = GaussianDiffusion::cosine(cfg.diffusion_steps);
    let mut rng = NoiseRng::new(0);
    let x0 = Tensor::randn([b, frames, f], (Kind::Float, device));
    let text = Tensor::randn([b, cfg.text_dim], (Kind::Float, device));
    let mask = length_mask(&vec![frames as usize; b as usize], frames as usize, device);
    let mut opt = AdamW::new(&m.vs, 1e-4, 0.0);
    let mut step = || {
        let t = rng.randint(d.num_steps() as i64, b as usize, device);
        let noise = Tensor::randn([b, frames, f], (Kind::Float, device));
        let xt = d.q_sample(&x0, &t, &noise);
        let keep = m.net.random_cond_keep(b, device);
        let pred = m.forward_btf(&xt, &t, &text, Some(&keep), Some(&mask), true);
        let loss = masked_l2(&x0, &pred, &mask).mean(Kind::Float);
        opt.zero_grad();
        loss.backward();
        opt.step();
        sync(device);
    };
    step();
    let t0 = Instant::now();
    for _ in 0..reps {
        step();
    }
    let train_ms = t0.elapsed().as_secs_f64() * 1e3 / reps as f64;
    println!("train step (B={b}, T=196, fwd+bwd+AdamW): {train_ms:.1} ms");

    // 50-step CFG sampling (cond + uncond in one batch), 196 frames.
    let sd = GaussianDiffusion::cosine_respaced(cfg.diffusion_steps, 50.min(cfg.diffusion_steps))?;
    let sizes: &[i64] = if std::env::var_os("BENCH_SKIP_SAMPLE").is_some() {
        &[]
    } else if std::env::var_os("BENCH_SKIP_B32").is_some() {
        &[1]
    } else {
        &[1, 32]
    };
    for &bs in sizes {
        let text = Tensor::randn([bs, cfg.text_dim], (Kind::Float, device));
        let mask = length_mask(&vec![frames as usize; bs as usize], frames as usize, device);
        let run = || {
            let mut rng = NoiseRng::new(1);
            let x = tch::no_grad(|| {
                sd.p_sample_loop(
                    |x, t| m.forward_cfg_btf(x, t, &text, 2.5, Some(&mask)),
                    &[bs, frames, f],
                    device,
                    &mut rng,
                    |_| {},
                )
            });
            sync(device);
            x
        };
        let _ = run();
        let n = reps.max(1);
        let t0 = Instant::now();
        for _ in 0..n {
            let _ = run();
        }
        let s = t0.elapsed().as_secs_f64() / n as f64;
        println!("sample 50 steps (B={bs}, T=196, CFG 2.5): {:.3} s", s);
    }
    println!("peak RSS: {:.0} MiB", peak_rss_mib());
    Ok(())
}
