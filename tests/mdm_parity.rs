//! MDM trans_enc parity with the reference PyTorch model (fixture made with the reference code).
//! Folder from `REINDIFFUSE_MDM_FIXTURE`, default `../shared/fixtures/mdm_parity_small`; device from
//! `REINDIFFUSE_TEST_DEVICE` (default cpu; `scripts/gpu.sh` runs them on CUDA).
mod common;
use reindiffuse::model::{Config, Mdm};
use std::collections::HashMap;
use std::path::PathBuf;
use tch::{Kind, Tensor};

fn fixture_dir() -> Option<PathBuf> {
    let dir = std::env::var_os("REINDIFFUSE_MDM_FIXTURE")
        .map(PathBuf::from)
        .unwrap_or_else(|| common::shared_root().join("fixtures/mdm_parity_small"));
    if dir.join("model.safetensors").exists() {
        Some(dir)
    } else {
        eprintln!("skipping: MDM fixture not found at {}", dir.display());
        None
    }
}

fn read(path: PathBuf) -> HashMap<String, Tensor> {
    Tensor::read_safetensors(&path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .into_iter()
        .map(|(k, t)| (k, t.to_device(common::test_device())))
        .collect()
}

/// Largest difference allowed against the reference: float32 on the CPU; CUDA's kernels sum in
/// other orders.
fn tolerance() -> f64 {
    if common::test_device().is_cuda() {
        1e-4
    } else {
        1e-5
    }
}

fn max_abs(a: &Tensor, b: &Tensor) -> f64 {
    assert_eq!(a.size(), b.size());
    (a - b).abs().max().double_value(&[])
}

#[test]
fn mdm_matches_reference_outputs() {
    let Some(dir) = fixture_dir() else { return };
    let cfg = Config::load(dir.join("config.json")).unwrap();
    let model = Mdm::load(&dir, common::test_device()).unwrap();
    // Every tensor of the reference state dict is used by the model (no name left over) ...
    let sd = read(dir.join("model.safetensors"));
    let ours = model.vs.variables();
    for k in sd.keys() {
        assert!(
            ours.contains_key(k),
            "reference parameter {k} has no counterpart"
        );
    }
    assert_eq!(ours.len(), sd.len());
    let io = read(dir.join("io.safetensors"));
    let x = &io["x"];
    let sz = x.size();
    assert_eq!(sz[1], cfg.njoints);
    assert_eq!(sz[2], cfg.nfeats);
    let t = &io["timesteps"];
    let text = &io["text_embed"];
    tch::no_grad(|| {
        let cond = model.net.forward(x, t, text, false, None, false);
        let uncond = model.net.forward(x, t, text, true, None, false);
        let (ec, eu) = (
            max_abs(&cond, &io["out_cond"]),
            max_abs(&uncond, &io["out_uncond"]),
        );
        eprintln!("max |diff| cond {ec:e} uncond {eu:e}");
        assert!(ec < tolerance(), "out_cond differs by {ec}");
        assert!(eu < tolerance(), "out_uncond differs by {eu}");
        // The conditioning matters (the test would not catch a model that ignores the text otherwise).
        assert!(max_abs(&io["out_cond"], &io["out_uncond"]) > 1e-3);

        // CFG in one batch of 2B equals the two separate passes combined.
        let (b, j, nf, tt) = x.size4().unwrap();
        let xb = x.permute([0, 3, 1, 2]).reshape([b, tt, j * nf]);
        let s = 2.5;
        let g = model.forward_cfg_btf(&xb, t, text, s, None);
        let want = &io["out_uncond"] + (&io["out_cond"] - &io["out_uncond"]) * s;
        let want = want.permute([0, 3, 1, 2]).reshape([b, tt, j * nf]);
        let eg = max_abs(&g, &want);
        assert!(eg < 1e-4, "cfg differs by {eg}");
    });
}

#[test]
fn frame_mask_isolates_padding_when_enabled() {
    // With mask_frames, frames beyond a sample's length cannot change its valid outputs.
    let cfg = Config {
        latent_dim: 32,
        ff_size: 64,
        num_layers: 2,
        text_dim: 16,
        mask_frames: true,
        ..Config::small()
    };
    tch::manual_seed(0);
    let m = Mdm::new(&cfg, common::test_device()).unwrap();
    let x = Tensor::randn([2, 10, 263], (Kind::Float, common::test_device()));
    let t = Tensor::from_slice(&[3i64, 7]);
    let text = Tensor::randn([2, 16], (Kind::Float, common::test_device()));
    let mask = reindiffuse::motion::padding::length_mask(&[6, 10], 10, common::test_device());
    let x2 = x.copy();
    let _ = x2.narrow(1, 6, 4).get(0).fill_(5.0); // change sample 0's padding
    tch::no_grad(|| {
        let a = m.forward_btf(&x, &t, &text, None, Some(&mask), false);
        let b = m.forward_btf(&x2, &t, &text, None, Some(&mask), false);
        assert!(max_abs(&a.narrow(1, 0, 6), &b.narrow(1, 0, 6)) < tolerance());
        // without the mask the padding leaks into valid frames
        let c = m.forward_btf(&x, &t, &text, None, None, false);
        let d = m.forward_btf(&x2, &t, &text, None, None, false);
        assert!(max_abs(&c.narrow(1, 0, 6), &d.narrow(1, 0, 6)) > 1e-4);
    });
}

#[test]
fn save_load_roundtrip_keeps_outputs() {
    let cfg = Config {
        latent_dim: 32,
        ff_size: 64,
        num_layers: 1,
        text_dim: 8,
        ..Config::small()
    };
    let m = Mdm::new(&cfg, common::test_device()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    m.save(dir.path()).unwrap();
    let m2 = Mdm::load(dir.path(), common::test_device()).unwrap();
    assert_eq!(m2.config(), &cfg);
    let x = Tensor::randn([1, 5, 263], (Kind::Float, common::test_device()));
    let t = Tensor::from_slice(&[1i64]);
    let text = Tensor::randn([1, 8], (Kind::Float, common::test_device()));
    tch::no_grad(|| {
        let a = m.forward_btf(&x, &t, &text, None, None, false);
        let b = m2.forward_btf(&x, &t, &text, None, None, false);
        assert!(max_abs(&a, &b) == 0.0);
    });
    // A config whose sizes do not match the weights is a clear error, not a panic.
    let bad = Config {
        latent_dim: 64,
        ..cfg
    };
    let err = Mdm::load_with_config(
        &bad,
        dir.path().join("model.safetensors"),
        common::test_device(),
    )
    .unwrap_err();
    assert!(format!("{err:#}").contains("model.safetensors"), "{err:#}");
}

#[test]
fn positional_tables_are_buffers_not_parameters() {
    let cfg = Config::small();
    let m = Mdm::new(&cfg, common::test_device()).unwrap();
    let (d, f, ff, l) = (
        cfg.latent_dim,
        cfg.input_feats(),
        cfg.ff_size,
        cfg.num_layers,
    );
    // input + output + text + two time linears + layers (in_proj, out_proj, ff, 2 norms)
    let expected = (f * d + d)
        + (d * f + f)
        + (cfg.text_dim * d + d)
        + 2 * (d * d + d)
        + l * ((3 * d * d + 3 * d) + (d * d + d) + (d * ff + ff) + (ff * d + d) + 4 * d);
    assert_eq!(m.num_parameters(), expected);
    // but both tables are saved, as in the reference state dict
    let names = m.vs.variables();
    assert!(
        names.contains_key("sequence_pos_encoder.pe")
            && names.contains_key("embed_timestep.sequence_pos_encoder.pe")
    );
}
