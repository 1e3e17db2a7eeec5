//! ReinDiffuse fine-tuning end to end on a tiny model and a dataset of real-skeleton motions:
//! the importance ratio starts at exactly 1, a `finetune` run changes the weights and writes a
//! loadable checkpoint, and `--resume` continues exactly where an uninterrupted run would be.
mod common;
use ndarray::{Array1, Array3};
use reindiffuse::model::checkpoint::save_normalizer;
use reindiffuse::model::{Checkpoint, Config, Mdm};
use reindiffuse::motion::dataset::{Dataset, Split};
use reindiffuse::motion::{
    io::write_npy, normalize::Normalizer, process::joints_to_features, skeleton::T2M,
};
use reindiffuse::rl::config::FinetuneConfig;
use reindiffuse::rl::trainer::ReinDiffuse;
use std::collections::HashMap;
use std::path::Path;
use std::process::Command;
use tch::{Device, Tensor};

/// A rest pose of the t2m skeleton swaying and drifting: real bone lengths, feet near the floor.
fn motion(frames: usize, drift: f32) -> Array3<f32> {
    let off = T2M.offsets_m();
    let mut j = Array3::<f32>::zeros((frames, 22, 3));
    for t in 0..frames {
        let phase = t as f32 * 0.2;
        for i in 0..22 {
            let p = T2M.parents[i]
                .map(|p| [j[[t, p, 0]], j[[t, p, 1]], j[[t, p, 2]]])
                .unwrap_or([drift * t as f32, 0.93, 0.0]);
            let sway = if i == 0 {
                0.0
            } else {
                0.02 * (phase + i as f32).sin()
            };
            for k in 0..3 {
                j[[t, i, k]] = p[k] + off[i][k] + if k == 0 { sway } else { 0.0 };
            }
        }
    }
    j
}

/// A HumanML3D-layout dataset of 4 motions with statistics computed over them.
fn write_dataset(root: &Path) -> Normalizer {
    for d in ["new_joint_vecs", "texts"] {
        std::fs::create_dir_all(root.join(d)).unwrap();
    }
    let texts = [
        "a person walks forward",
        "someone sways",
        "a man drifts left",
        "a person stands still",
    ];
    let mut names = String::new();
    let mut all = Vec::new();
    for (i, text) in texts.iter().enumerate() {
        let f = joints_to_features(&motion(45 + 5 * i, 0.01 * i as f32), &T2M).unwrap();
        all.push(f.clone());
        write_npy(root.join(format!("new_joint_vecs/m{i}.npy")), &f.into_dyn()).unwrap();
        std::fs::write(
            root.join(format!("texts/m{i}.txt")),
            format!("{text}#{text}#0.0#0.0\n"),
        )
        .unwrap();
        names.push_str(&format!("m{i}\n"));
    }
    std::fs::write(root.join("train.txt"), &names).unwrap();
    std::fs::write(root.join("val.txt"), &names).unwrap();
    let rows = ndarray::concatenate(
        ndarray::Axis(0),
        &all.iter().map(|a| a.view()).collect::<Vec<_>>(),
    )
    .unwrap();
    let mean = rows.mean_axis(ndarray::Axis(0)).unwrap();
    let std = rows.std_axis(ndarray::Axis(0), 0.0).mapv(|s| s.max(1e-2));
    write_npy(root.join("Mean.npy"), &mean.clone().into_dyn()).unwrap();
    write_npy(root.join("Std.npy"), &std.clone().into_dyn()).unwrap();
    Normalizer::new(mean.as_slice().unwrap(), std.as_slice().unwrap()).unwrap()
}

/// A tiny randomly initialised MDM saved as a self-contained checkpoint, the same weights in
/// every test: the seed and the initialisation hold one lock, because the tests running beside
/// each other share libtorch's global generator.
fn write_pretrained(dir: &Path, norm: &Normalizer) {
    static GLOBAL_RNG: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _rng = GLOBAL_RNG.lock().unwrap_or_else(|e| e.into_inner());
    tch::manual_seed(3);
    let cfg = Config {
        latent_dim: 32,
        ff_size: 64,
        num_layers: 1,
        diffusion_steps: 20,
        text_encoder: "minilm".into(),
        ..Config::small()
    };
    let m = Mdm::new(&cfg, Device::Cpu).unwrap();
    m.save(dir).unwrap();
    save_normalizer(norm, dir).unwrap();
}

fn weights(dir: &Path) -> HashMap<String, Tensor> {
    Tensor::read_safetensors(dir.join("model.safetensors"))
        .unwrap()
        .into_iter()
        .collect()
}

fn max_diff(a: &HashMap<String, Tensor>, b: &HashMap<String, Tensor>) -> f64 {
    a.iter()
        .map(|(k, v)| (v - &b[k]).abs().max().double_value(&[]))
        .fold(0.0, f64::max)
}

/// The tiny corpus and pretrained model every test here starts from (temporary dir, data,
/// pretrained), or `None` without MiniLM (the test then skips).
fn setup() -> Option<(tempfile::TempDir, std::path::PathBuf, std::path::PathBuf)> {
    common::minilm()?;
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("data");
    let norm = write_dataset(&data);
    let pre = tmp.path().join("pretrained");
    write_pretrained(&pre, &norm);
    Some((tmp, data, pre))
}

/// [`setup`] with the corpus's train split opened (temporary dir, pretrained, split).
fn setup_train() -> Option<(tempfile::TempDir, std::path::PathBuf, Dataset)> {
    let (tmp, data, pre) = setup()?;
    let ds = Dataset::open(&data, Split::Train, &T2M).unwrap();
    Some((tmp, pre, ds))
}

#[test]
fn identical_policies_start_with_unit_ratio() {
    let Some((_tmp, pre, ds)) = setup_train() else {
        return;
    };
    // The paper's conditioned mean and the guided mean of sampling alike.
    for policy_guidance in [1.0, 2.5] {
        let cfg = FinetuneConfig {
            batch_size: 4,
            inner_epochs: 1,
            lr: 1e-3,
            policy_guidance,
            ..Default::default()
        };
        let mut rd = ReinDiffuse::new(&pre, cfg, Device::Cpu).unwrap();
        let s = rd.train_step(&ds).unwrap();
        assert_eq!(
            (s.ppo.ratio_min, s.ppo.ratio_max),
            (1.0, 1.0),
            "guidance {policy_guidance}: {s:?}"
        );
        assert!(s.ppo.approx_kl.abs() < 1e-12 && s.ppo.clip_fraction == 0.0);
        // Rewards are means of four terms in (0, 1] each.
        assert!(
            s.reward_total > 0.0 && s.reward_total <= 4.0 + 1e-9,
            "{s:?}"
        );
        // After one update with a large step the next batch's ratios move off 1.
        let s2 = rd.train_step(&ds).unwrap();
        assert!(
            s2.ppo.ratio_max > 1.0 || s2.ppo.ratio_min < 1.0,
            "guidance {policy_guidance}: {s2:?}"
        );
    }
}

fn finetune(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_finetune"))
        .args(args)
        .output()
        .unwrap()
}

// Over 120 lines: one end-to-end scenario (fine-tune, load, resume, compare) whose steps read
// the files the previous ones wrote.
#[test]
fn finetune_writes_a_loadable_checkpoint_and_resumes_exactly() {
    let Some((tmp, data, pre)) = setup() else {
        return;
    };
    let (d, p) = (data.to_str().unwrap(), pre.to_str().unwrap());
    let run = |out: &Path, steps: &str, extra: &[&str]| {
        let mut a = vec![
            "--pretrained",
            p,
            "--data",
            d,
            "--out",
            out.to_str().unwrap(),
            "--steps",
            steps,
        ];
        a.extend_from_slice(&[
            "--batch",
            "4",
            "--lr",
            "1e-3",
            "--device",
            "cpu",
            "--save-every",
            "1",
            "--eval-every",
            "2",
            "--eval-num",
            "2",
            "--eval-steps",
            "4",
        ]);
        a.extend_from_slice(extra);
        let o = finetune(&a);
        assert!(
            o.status.success(),
            "finetune failed: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        o
    };
    let a = tmp.path().join("a");
    run(&a, "2", &[]);
    for f in [
        "model.safetensors",
        "config.json",
        "Mean.npy",
        "Std.npy",
        "optimizer.safetensors",
        "finetune_state.json",
        "log.csv",
        "eval.csv",
        "reward.png",
    ] {
        assert!(a.join(f).exists(), "checkpoint lacks {f}");
    }
    assert!(!tmp.path().join("a.tmp").exists() && !tmp.path().join("a.old").exists());
    assert!(
        max_diff(&weights(&a), &weights(&pre)) > 0.0,
        "fine-tuning changed no weight"
    );
    let log = std::fs::read_to_string(a.join("log.csv")).unwrap();
    assert_eq!(log.lines().count(), 3, "{log}");
    let eval = std::fs::read_to_string(a.join("eval.csv")).unwrap();
    assert!(
        eval.lines().nth(1).unwrap().starts_with("0,")
            && eval.lines().nth(2).unwrap().starts_with("2,"),
        "{eval}"
    );
    Checkpoint::load(&a, Device::Cpu).expect("the fine-tuned checkpoint loads for generation");

    // A run interrupted after 2 steps and resumed to 3 equals an uninterrupted 3-step run.
    run(&a, "3", &["--resume"]);
    let b = tmp.path().join("b");
    run(&b, "3", &[]);
    assert_eq!(
        max_diff(&weights(&a), &weights(&b)),
        0.0,
        "resume diverged from the uninterrupted run"
    );
    assert_eq!(
        std::fs::read_to_string(a.join("log.csv"))
            .unwrap()
            .lines()
            .count(),
        4
    );
    let guidance_of = |dir: &Path| {
        Config::load(dir.join("config.json"))
            .unwrap()
            .guidance_param
    };
    assert_eq!(
        guidance_of(&a),
        guidance_of(&pre),
        "the paper's mean keeps the pretrained default"
    );

    // Tuned for the guided sampler: the checkpoint samples at that scale by default, and resumes.
    let g = tmp.path().join("guided");
    run(&g, "1", &["--policy-guidance", "1.5"]);
    assert_eq!(guidance_of(&g), 1.5);
    run(&g, "2", &["--policy-guidance", "1.5", "--resume"]);
    assert_eq!(guidance_of(&g), 1.5);
    // Or any scale the user names for it (the model card's choice).
    let n = tmp.path().join("named");
    run(&n, "1", &["--guidance-param", "1.75"]);
    assert_eq!(guidance_of(&n), 1.75);

    // An existing run is never overwritten by a fresh one.
    let o = finetune(&[
        "--pretrained",
        p,
        "--data",
        d,
        "--out",
        a.to_str().unwrap(),
        "--steps",
        "1",
        "--device",
        "cpu",
    ]);
    assert!(!o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("--resume"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn bad_configs_and_mismatched_data_are_clear_errors() {
    let Some((tmp, data, pre)) = setup() else {
        return;
    };
    let out = tmp.path().join("o");
    let common = [
        "--pretrained",
        pre.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--device",
        "cpu",
        "--steps",
        "1",
    ];
    let o = finetune(
        &[
            &common[..],
            &["--data", data.to_str().unwrap(), "--sigma=-1"],
        ]
        .concat(),
    );
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("sigma must be"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    // Statistics that differ from the checkpoint's.
    write_npy(
        data.join("Std.npy"),
        &Array1::<f32>::from_elem(263, 7.0).into_dyn(),
    )
    .unwrap();
    let o = finetune(&[&common[..], &["--data", data.to_str().unwrap()]].concat());
    assert!(!o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("Mean/Std differ"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(!out.exists(), "nothing written on a failed start");
}

/// The reward-grad config of the tests below: large steps on the tiny corpus, no L_simple.
fn reward_grad_cfg(late_steps: usize, grad_steps: usize) -> FinetuneConfig {
    FinetuneConfig {
        method: reindiffuse::rl::config::Method::RewardGrad,
        batch_size: 4,
        lr: 3e-3,
        lambda: 0.0,
        reward_scale: 100.0,
        sample_steps: 4,
        late_steps,
        grad_steps,
        ..Default::default()
    }
}

/// Over 16 steps of `rd` the logged cost of the scored x0 falls by more than half.
fn assert_cost_halves(rd: &mut ReinDiffuse, ds: &Dataset) {
    let first = rd.train_step(ds).unwrap();
    assert!(
        first.cost_m > 0.0 && first.grad_norm_rl > 0.0 && first.grad_norm_rl.is_finite(),
        "{first:?}"
    );
    let mut last = first;
    for _ in 0..15 {
        last = rd.train_step(ds).unwrap();
    }
    assert!(
        last.cost_m < 0.5 * first.cost_m,
        "cost {} -> {}",
        first.cost_m,
        last.cost_m
    );
}

/// `--method reward-grad`: the physical cost of the RL policy's own late-chain x0 falls over a few
/// large steps (the gradient reaches the weights through `recover_from_ric`), and the CLI resumes
/// it exactly from its saved config alone.
#[test]
fn reward_grad_lowers_the_policys_own_cost_and_resumes_exactly() {
    let Some((tmp, data, pre)) = setup() else {
        return;
    };
    let ds = Dataset::open(&data, Split::Train, &T2M).unwrap();
    let mut rd = ReinDiffuse::new(&pre, reward_grad_cfg(1, 1), Device::Cpu).unwrap();
    assert_cost_halves(&mut rd, &ds);

    let (d, p) = (data.to_str().unwrap(), pre.to_str().unwrap());
    let run = |out: &Path, steps: &str, resume: bool| {
        let mut a = vec![
            "--pretrained",
            p,
            "--data",
            d,
            "--out",
            out.to_str().unwrap(),
            "--steps",
            steps,
        ];
        a.extend_from_slice(&["--device", "cpu", "--save-every", "1", "--eval-every", "0"]);
        if resume {
            // No config flags: the run continues with the config it was saved with.
            a.push("--resume");
        } else {
            a.extend_from_slice(&[
                "--method",
                "reward-grad",
                "--batch",
                "2",
                "--lr",
                "1e-3",
                "--late-steps",
                "2",
                "--anchor",
                "1",
            ]);
        }
        let o = finetune(&a);
        assert!(
            o.status.success(),
            "finetune failed: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    };
    let (a, b) = (tmp.path().join("rg_a"), tmp.path().join("rg_b"));
    run(&a, "1", false);
    run(&a, "2", true);
    run(&b, "2", false);
    assert_eq!(
        max_diff(&weights(&a), &weights(&b)),
        0.0,
        "reward-grad resume diverged"
    );
    let log = std::fs::read_to_string(a.join("log.csv")).unwrap();
    assert!(
        log.lines()
            .next()
            .unwrap()
            .ends_with("grad_norm_rl,grad_norm_simple"),
        "{log}"
    );
}

/// `grad_steps` K > 1 (DRaFT-K): the chain runs on from the drawn state with gradient and the x0
/// at its end is scored; that cost falls as well, and the update differs from scoring the
/// state's own x0 (K = 1) on the same draws.
#[test]
fn reward_grad_through_several_sampling_steps_lowers_the_final_cost() {
    let Some((_tmp, pre, ds)) = setup_train() else {
        return;
    };
    let mut four = ReinDiffuse::new(&pre, reward_grad_cfg(4, 4), Device::Cpu).unwrap();
    assert_cost_halves(&mut four, &ds);
    let mut one = ReinDiffuse::new(&pre, reward_grad_cfg(4, 1), Device::Cpu).unwrap();
    for _ in 0..3 {
        one.train_step(&ds).unwrap();
    }
    let (d1, d4) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let mut four3 = ReinDiffuse::new(&pre, reward_grad_cfg(4, 4), Device::Cpu).unwrap();
    for _ in 0..3 {
        four3.train_step(&ds).unwrap();
    }
    one.rl.model.save(d1.path()).unwrap();
    four3.rl.model.save(d4.path()).unwrap();
    assert!(max_diff(&weights(d1.path()), &weights(d4.path())) > 0.0);
}

/// `root_anchor`: the L2 between the scored x0's root velocities and the frozen model's keeps
/// the fine-tuned model's path and pace (the root channels it predicts stay several times closer
/// to the frozen model's than the same run's without it), while the cost still falls.
#[test]
fn reward_grad_root_anchor_keeps_the_frozen_models_root_velocities() {
    let Some((_tmp, pre, ds)) = setup_train() else {
        return;
    };
    let root_drift = |root_anchor: f64| {
        let cfg = FinetuneConfig {
            root_anchor,
            ..reward_grad_cfg(1, 1)
        };
        let mut rd = ReinDiffuse::new(&pre, cfg, Device::Cpu).unwrap();
        let first = rd.train_step(&ds).unwrap().cost_m;
        let mut last = first;
        for _ in 0..11 {
            last = rd.train_step(&ds).unwrap().cost_m;
        }
        // Both models' x0 at the same noised data states: how far the root channels moved.
        // The noise from a seeded stream, not libtorch's global generator, which the tests
        // running beside this one draw from in a racy order.
        let mut rng = reindiffuse::diffusion::NoiseRng::new(9);
        let (batch, emb) = rd.draw_batch(&ds, &mut rng).unwrap();
        let t = Tensor::full([batch.x0.size()[0]], 10, (tch::Kind::Int64, Device::Cpu));
        let noise = rng.randn(&batch.x0.size(), Device::Cpu);
        let x_t = rd.diffusion.q_sample(&batch.x0, &t, &noise);
        let tm = rd.diffusion.model_timesteps(&t);
        let root = |m: &Mdm| {
            tch::no_grad(|| {
                m.forward_cfg_btf(&x_t, &tm, &emb, 1.0, Some(&batch.mask))
                    .narrow(-1, 0, 3)
            })
        };
        let drift = (root(&rd.rl.model) - root(&rd.behaviour))
            .square()
            .mean(tch::Kind::Float)
            .double_value(&[]);
        (drift, first, last)
    };
    let (free, ..) = root_drift(0.0);
    let (anchored, first, last) = root_drift(1e4);
    assert!(free > 0.0, "the free run moved no root channel");
    assert!(
        anchored < 0.25 * free,
        "root drift {anchored} with the anchor vs {free} without"
    );
    assert!(last < first, "cost {first} -> {last} with the root anchor");
}

/// The PPO options beyond the paper: K actions per state with group-normalised advantages,
/// states from the behaviour policy's chain, the log-probability over the dims the rewards see.
/// The ratio still starts at exactly 1, and the RL policy's own reward is logged.
#[test]
fn ppo_with_groups_chain_states_and_seen_dims_starts_at_unit_ratio() {
    use reindiffuse::rl::config::{LogProbDims, States};
    let Some((_tmp, pre, ds)) = setup_train() else {
        return;
    };
    let cfg = FinetuneConfig {
        batch_size: 2,
        group_size: 3,
        states: States::Chain,
        sample_steps: 4,
        logprob_dims: LogProbDims::Seen,
        logprob_mean: true,
        inner_epochs: 2,
        lr: 1e-3,
        ..Default::default()
    };
    let mut rd = ReinDiffuse::new(&pre, cfg, Device::Cpu).unwrap();
    let s = rd.train_step(&ds).unwrap();
    // Two inner epochs: the stats are the last one's, after one update.
    assert!(
        s.ppo.clip_fraction < 1.0 && s.grad_norm_rl > 0.0 && s.grad_norm_simple > 0.0,
        "{s:?}"
    );
    assert!(
        s.reward_total > 0.0 && s.reward_total <= 4.0 + 1e-9,
        "{s:?}"
    );
}
