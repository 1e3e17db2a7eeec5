//! Diffusion parity with the reference `GaussianDiffusion`/`SpacedDiffusion` (fixture
//! `diffusion.safetensors`, keys `T{steps}[_respaced{n}].{quantity}`), and seeded sampling.
mod common;
use reindiffuse::diffusion::{GaussianDiffusion, NoiseRng, Sampler};
use std::collections::{BTreeMap, HashMap};
use std::ops::ControlFlow;
use std::path::PathBuf;
use tch::{Device, Kind, Tensor};

fn fixture() -> Option<PathBuf> {
    let dir = std::env::var_os("REINDIFFUSE_MDM_FIXTURE")
        .map(PathBuf::from)
        .unwrap_or_else(|| common::shared_root().join("fixtures/mdm_parity_small"));
    let f = dir.join("diffusion.safetensors");
    if f.exists() {
        Some(f)
    } else {
        eprintln!("skipping: {} not found", f.display());
        None
    }
}

/// Parses `T1000_respaced50` into (1000, Some(50)).
fn parse_schedule(name: &str) -> (usize, Option<usize>) {
    let rest = name
        .strip_prefix('T')
        .unwrap_or_else(|| panic!("unexpected key prefix {name}"));
    match rest.split_once("_respaced") {
        Some((a, b)) => (a.parse().unwrap(), Some(b.parse().unwrap())),
        None => (rest.parse().unwrap(), None),
    }
}

/// max |a-b| / max |b| in f64.
fn rel_err(a: &Tensor, b: &Tensor) -> f64 {
    let a = a.to_kind(Kind::Double);
    let b = b.to_kind(Kind::Double);
    assert_eq!(a.size(), b.size());
    let scale = b.abs().max().double_value(&[]).max(1e-300);
    (a - b).abs().max().double_value(&[]) / scale
}

#[test]
fn schedules_and_posteriors_match_reference() {
    let Some(path) = fixture() else { return };
    let all: HashMap<String, Tensor> = Tensor::read_safetensors(&path)
        .unwrap()
        .into_iter()
        .collect();
    let mut groups: BTreeMap<String, HashMap<String, Tensor>> = BTreeMap::new();
    for (k, v) in all {
        let (g, q) = k
            .split_once('.')
            .unwrap_or_else(|| panic!("key {k} has no quantity"));
        groups
            .entry(g.to_string())
            .or_default()
            .insert(q.to_string(), v);
    }
    assert!(!groups.is_empty());
    for (name, q) in &groups {
        let (steps, respaced) = parse_schedule(name);
        let d = match respaced {
            Some(n) => GaussianDiffusion::cosine_respaced(steps, n).unwrap(),
            None => GaussianDiffusion::cosine(steps),
        };
        let vectors: [(&str, &Vec<f64>); 6] = [
            ("betas", &d.betas),
            ("alphas_cumprod", &d.alphas_cumprod),
            ("posterior_variance", &d.posterior_variance),
            (
                "posterior_log_variance_clipped",
                &d.posterior_log_variance_clipped,
            ),
            ("posterior_mean_coef1", &d.posterior_mean_coef1),
            ("posterior_mean_coef2", &d.posterior_mean_coef2),
        ];
        let mut checked = 0;
        for (qn, ours) in vectors {
            if let Some(r) = q.get(qn) {
                let e = rel_err(&Tensor::from_slice(ours), r);
                assert!(e < 1e-6, "{name}.{qn}: relative error {e:e}");
                checked += 1;
            }
        }
        if let Some(m) = q.get("timestep_map") {
            assert_eq!(
                Tensor::from_slice(&d.timestep_map),
                *m,
                "{name}.timestep_map"
            );
            checked += 1;
        }
        if let (Some(x0), Some(noise), Some(t)) = (q.get("x0"), q.get("noise"), q.get("t")) {
            let xt = d.q_sample(x0, t, noise);
            if let Some(r) = q.get("q_sample") {
                let e = rel_err(&xt, r);
                assert!(e < 1e-6, "{name}.q_sample: relative error {e:e}");
                checked += 1;
            }
            let (mean, _var, logvar) = d.q_posterior(x0, q.get("q_sample").unwrap_or(&xt), t);
            if let Some(r) = q.get("posterior_mean") {
                let e = rel_err(&mean, r);
                assert!(e < 1e-6, "{name}.posterior_mean: relative error {e:e}");
                checked += 1;
            }
            if let Some(r) = q.get("posterior_logvar") {
                let e = rel_err(&logvar, r);
                assert!(e < 1e-6, "{name}.posterior_logvar: relative error {e:e}");
                checked += 1;
            }
        }
        // Every quantity in the group was understood.
        let known = checked
            + ["x0", "noise", "t"]
                .iter()
                .filter(|k| q.contains_key(**k))
                .count();
        assert_eq!(
            known,
            q.len(),
            "{name}: unchecked quantities in {:?}",
            q.keys().collect::<Vec<_>>()
        );
        eprintln!("{name}: {checked} quantities match");
    }
}

#[test]
fn respacing_keeps_alphas_cumprod_of_the_base_process() {
    let base = GaussianDiffusion::cosine(1000);
    let d = GaussianDiffusion::cosine_respaced(1000, 50).unwrap();
    assert_eq!(d.num_steps(), 50);
    for (i, &m) in d.timestep_map.iter().enumerate() {
        assert!((d.alphas_cumprod[i] - base.alphas_cumprod[m as usize]).abs() < 1e-12);
    }
    assert!(GaussianDiffusion::cosine_respaced(50, 100).is_err());
    assert!(GaussianDiffusion::cosine_respaced(50, 0).is_err());
}

#[test]
fn seeded_sampling_is_reproducible() {
    let d = GaussianDiffusion::cosine_respaced(100, 10).unwrap();
    // A toy denoiser that pulls towards a fixed target, exercising the whole loop.
    let target = Tensor::linspace(-1.0, 1.0, 12, (Kind::Float, Device::Cpu)).view([1, 3, 4]);
    let mut seen = Vec::new();
    let mut run = |seed: u64| {
        let mut rng = NoiseRng::new(seed);
        d.p_sample_loop(
            |x, t| {
                seen.push(t.int64_value(&[0]));
                &target * 0.9 + x * 0.1
            },
            &[2, 3, 4],
            Device::Cpu,
            &mut rng,
            |_| {},
        )
    };
    let a = run(7);
    let b = run(7);
    let c = run(8);
    assert_eq!(a, b);
    assert!((&a - &c).abs().max().double_value(&[]) > 1e-3);
    // The model saw the trained-process timesteps in descending order, ending at 0.
    assert_eq!(
        seen[..10].to_vec(),
        d.timestep_map.iter().rev().copied().collect::<Vec<_>>()
    );
    assert_eq!(seen[9], 0);
    // Samples approach the denoiser's fixed point (x = target).
    let err = (&a.get(0) - target.get(0)).abs().max().double_value(&[]);
    assert!(err < 0.5, "sample far from the fixed point: {err}");
}

// The few-step samplers (diffusion::Sampler): DDIM (Song et al. 2021, eq. 12) and
// DPM-Solver++(2M) (Lu et al. 2022, Algorithm 2).
fn max_abs(t: &Tensor) -> f64 {
    t.abs().max().double_value(&[])
}

#[test]
fn names_round_trip() {
    for m in Sampler::ALL {
        assert_eq!(m.name().parse::<Sampler>().unwrap(), m);
        let json = serde_json::to_string(&m).unwrap();
        assert_eq!(json, format!("\"{}\"", m.name()));
        assert_eq!(serde_json::from_str::<Sampler>(&json).unwrap(), m);
    }
    assert!("plms".parse::<Sampler>().is_err());
}

#[test]
fn ddim_with_eta_one_is_the_ancestral_posterior() {
    // Full schedule and respaced alike: sigma^2 = beta~_t and the DDIM mean is the
    // posterior mean (Song et al. 2021, sec. 4.1: eta = 1 is the DDPM).
    for d in [
        GaussianDiffusion::cosine(100),
        GaussianDiffusion::cosine_respaced(100, 50).unwrap(),
    ] {
        let x0 = Tensor::linspace(-1.5, 1.5, 24, (Kind::Double, Device::Cpu)).view([2, 3, 4]);
        let xt = Tensor::linspace(2.0, -0.5, 24, (Kind::Double, Device::Cpu)).view([2, 3, 4]);
        for i in 0..d.num_steps() {
            let s2 = d.ddim_sigma(i, 1.0).powi(2);
            let pv = d.posterior_variance[i];
            assert!(
                (s2 - pv).abs() <= 1e-9 * pv.max(1e-12),
                "step {i}: {s2} vs {pv}"
            );
            let t = Tensor::full([2], i as i64, (Kind::Int64, Device::Cpu));
            let (mean, _, _) = d.q_posterior(&x0, &xt, &t);
            let ddim = d.ddim_step(&x0, &xt, i, 1.0, None);
            let err = max_abs(&(ddim - mean));
            assert!(err < 1e-6, "step {i}: DDIM mean differs by {err}");
        }
    }
}

#[test]
fn every_step_count_starts_at_the_noisiest_timestep() {
    for steps in [1, 2, 4, 10, 20, 50] {
        let d = GaussianDiffusion::cosine_respaced(100, steps).unwrap();
        assert_eq!(d.num_steps(), steps);
        assert_eq!(d.timestep_map.last(), Some(&99), "{steps} steps");
        // The chain's last step lands on the data (abar_{t-1} = 1).
        assert_eq!(d.alphas_cumprod_prev[0], 1.0);
    }
}

#[test]
fn true_x0_is_reproduced_at_any_step_count() {
    let x0 = Tensor::linspace(-2.0, 2.0, 36, (Kind::Float, Device::Cpu)).view([3, 3, 4]);
    for steps in [1, 2, 4, 10, 50, 100] {
        let d = GaussianDiffusion::cosine_respaced(100, steps).unwrap();
        for sampler in [Sampler::Ddim, Sampler::Dpmpp2m] {
            let mut rng = NoiseRng::new(3);
            let out = d
                .sample_loop_until(
                    sampler,
                    |_, _| x0.shallow_clone(),
                    &[3, 3, 4],
                    Device::Cpu,
                    &mut rng,
                    |_| ControlFlow::Continue(()),
                )
                .unwrap();
            let err = max_abs(&(&out - &x0));
            assert!(err < 1e-5, "{sampler} with {steps} steps: off by {err}");
        }
    }
}

#[test]
fn deterministic_samplers_depend_on_the_starting_noise_only() {
    let d = GaussianDiffusion::cosine_respaced(100, 10).unwrap();
    let target = Tensor::linspace(-1.0, 1.0, 12, (Kind::Float, Device::Cpu)).view([1, 3, 4]);
    for sampler in Sampler::ALL {
        let run = |seed: u64| {
            let mut rng = NoiseRng::new(seed);
            let mut calls = 0;
            let out = d
                .sample_loop_until(
                    sampler,
                    |x, _| {
                        calls += 1;
                        &target * 0.9 + x * 0.1
                    },
                    &[2, 3, 4],
                    Device::Cpu,
                    &mut rng,
                    |_| ControlFlow::Continue(()),
                )
                .unwrap();
            (out, calls, rng.seed())
        };
        let (a, calls, rng_after_a) = run(7);
        let (b, _, _) = run(7);
        let (c, _, _) = run(8);
        assert_eq!(a, b, "{sampler}: same seed, another sample");
        assert!(max_abs(&(&a - &c)) > 1e-4, "{sampler}: the seed is ignored");
        assert_eq!(calls, 10, "{sampler}: one model call per step");
        // The deterministic ones draw the starting noise and nothing else.
        let mut one_draw = NoiseRng::new(7);
        let _ = one_draw.randn(&[2, 3, 4], Device::Cpu);
        let drew_once = one_draw.seed() == rng_after_a;
        assert_eq!(drew_once, sampler != Sampler::Ancestral, "{sampler}");
    }
}

#[test]
fn a_stop_ends_the_loop_after_that_step() {
    let d = GaussianDiffusion::cosine_respaced(100, 10).unwrap();
    for sampler in Sampler::ALL {
        let mut calls = 0;
        let out = d.sample_loop_until(
            sampler,
            |x, _| {
                calls += 1;
                x * 0.5
            },
            &[1, 2, 2],
            Device::Cpu,
            &mut NoiseRng::new(1),
            |done| {
                if done == 3 {
                    ControlFlow::Break(())
                } else {
                    ControlFlow::Continue(())
                }
            },
        );
        assert!(out.is_none());
        assert_eq!(calls, 3, "{sampler}");
    }
}
