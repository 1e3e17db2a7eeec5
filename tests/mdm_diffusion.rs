//! Diffusion parity with the reference `GaussianDiffusion`/`SpacedDiffusion` (fixture
//! `diffusion.safetensors`, keys `T{steps}[_respaced{n}].{quantity}`), and seeded sampling.
mod common;
use reindiffuse::diffusion::{GaussianDiffusion, NoiseRng};
use std::collections::{BTreeMap, HashMap};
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
