//! End-to-end: `reindiffuse pretrain` on a tiny dataset the test writes, `--resume`, then
//! `reindiffuse generate`, and the argument checks of `generate`.
mod common;
use ndarray::{Array1, Array2};
use reindiffuse::model::{Checkpoint, Config};
use reindiffuse::motion::io::write_npy;
use std::path::{Path, PathBuf};
use std::process::Command;

use common::reindiffuse as bin;

/// Four smooth pseudo-motions (40..70 frames) in the HumanML3D layout.
fn write_dataset(root: &Path) {
    for d in ["new_joint_vecs", "texts"] {
        std::fs::create_dir_all(root.join(d)).unwrap();
    }
    let texts = [
        "a person walks forward",
        "someone jumps",
        "a man waves his hand",
        "a person turns around",
    ];
    let mut names = String::new();
    for (i, text) in texts.iter().enumerate() {
        let t = 40 + 10 * i;
        let f = Array2::from_shape_fn((t, 263), |(r, c)| {
            (r as f32 * 0.1 + c as f32 * 0.37 + i as f32).sin() * 0.1
        });
        write_npy(root.join(format!("new_joint_vecs/m{i}.npy")), &f.into_dyn()).unwrap();
        std::fs::write(
            root.join(format!("texts/m{i}.txt")),
            format!("{text}#{text}#0.0#0.0\n"),
        )
        .unwrap();
        names.push_str(&format!("m{i}\n"));
    }
    std::fs::write(root.join("train.txt"), names).unwrap();
    write_npy(root.join("Mean.npy"), &Array1::<f32>::zeros(263).into_dyn()).unwrap();
    write_npy(
        root.join("Std.npy"),
        &Array1::<f32>::from_elem(263, 0.1).into_dyn(),
    )
    .unwrap();
}

/// A temp dir with the tiny dataset (`data/`) and a 1-layer `small` config `tweak`ed
/// (`tiny.json`): (dir, data, config path).
fn tiny(tweak: impl FnOnce(Config) -> Config) -> (tempfile::TempDir, PathBuf, PathBuf) {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("data");
    write_dataset(&data);
    let cfg = tweak(Config {
        latent_dim: 32,
        ff_size: 64,
        num_layers: 1,
        diffusion_steps: 20,
        ..Config::small()
    });
    let cfg_path = tmp.path().join("tiny.json");
    cfg.save(&cfg_path).unwrap();
    (tmp, data, cfg_path)
}

/// libtorch's random generator is one per process: the tests of this file that run torch in
/// process (checkpoint loading, sampling, the library's training run) take turns, or the seeded
/// library run draws numbers another test consumed (step 1 of two fresh runs differed once).
static TORCH: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn torch_turn() -> std::sync::MutexGuard<'static, ()> {
    TORCH.lock().unwrap_or_else(|e| e.into_inner())
}

fn run_ok(cmd: &mut Command) -> String {
    let out = cmd.output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "command failed: {err}");
    err
}

// Over 120 lines: one end-to-end scenario (pretrain, resume, generate) whose steps read the
// files the previous ones wrote.
#[test]
fn pretrain_resume_and_generate() {
    let _torch = torch_turn();
    if common::minilm().is_none() {
        return;
    }
    let (tmp, data, cfg_path) = tiny(|c| Config {
        lambda_rcxyz: 1.0,
        lambda_vel: 1.0,
        lambda_fc: 1.0,
        ..c
    });
    let ck = tmp.path().join("ck");
    let common = |c: &mut Command| {
        c.args([
            "--data",
            data.to_str().unwrap(),
            "--out",
            ck.to_str().unwrap(),
            "--batch",
            "4",
            "--device",
            "cpu",
        ]);
    };
    let mut c = bin();
    c.args([
        "pretrain",
        "--config",
        cfg_path.to_str().unwrap(),
        "--steps",
        "3",
        "--save-every",
        "2",
    ]);
    common(&mut c);
    run_ok(&mut c);
    for f in [
        "model.safetensors",
        "config.json",
        "Mean.npy",
        "Std.npy",
        "optimizer.safetensors",
        "train_state.json",
        "log.csv",
        "loss.png",
    ] {
        assert!(ck.join(f).exists(), "checkpoint lacks {f}");
    }
    assert!(!tmp.path().join("ck.tmp").exists());
    let state: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(ck.join("train_state.json")).unwrap())
            .unwrap();
    assert_eq!(state["step"], 3);
    let log = std::fs::read_to_string(ck.join("log.csv")).unwrap();
    assert_eq!(log.lines().count(), 1 + 3);
    // every loss term is finite and the geometric ones were computed
    let last: Vec<f64> = log
        .lines()
        .last()
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    assert!(last[1..6].iter().all(|v| v.is_finite()) && last[3] > 0.0 && last[4] > 0.0);
    let loaded = Checkpoint::load(&ck, tch::Device::Cpu).unwrap();
    assert_eq!(loaded.model.config(), &Config::load(&cfg_path).unwrap());
    let w1 = std::fs::read(ck.join("model.safetensors")).unwrap();

    // --resume continues the step count (3 -> 5) and the log.
    let mut c = bin();
    c.args(["pretrain", "--resume", "--steps", "5"]);
    common(&mut c);
    let err = run_ok(&mut c);
    assert!(err.contains("resuming at step 3"), "{err}");
    let state: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(ck.join("train_state.json")).unwrap())
            .unwrap();
    assert_eq!(state["step"], 5);
    let log = std::fs::read_to_string(ck.join("log.csv")).unwrap();
    let steps: Vec<i64> = log
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    assert_eq!(steps, vec![1, 2, 3, 4, 5]);
    assert_ne!(
        w1,
        std::fs::read(ck.join("model.safetensors")).unwrap(),
        "weights did not change"
    );

    // --workers 2: micro-batches on two threads train and write a checkpoint (reproducibility:
    // the test below).
    let parallel = |dir: &str, extra: &[&str]| {
        let mut c = bin();
        c.args([
            "pretrain",
            "--config",
            cfg_path.to_str().unwrap(),
            "--steps",
            "2",
            "--micro-batch",
            "2",
            "--workers",
            "2",
        ]);
        c.args([
            "--data",
            data.to_str().unwrap(),
            "--out",
            tmp.path().join(dir).to_str().unwrap(),
            "--batch",
            "4",
            "--device",
            "cpu",
        ]);
        c.args(extra);
        c.output().unwrap()
    };
    let o = parallel("w1", &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let log = std::fs::read_to_string(tmp.path().join("w1/log.csv")).unwrap();
    assert_eq!(log.lines().count(), 1 + 2);
    assert!(
        log.lines().skip(1).all(|l| l
            .split(',')
            .skip(1)
            .all(|v| v.parse::<f64>().unwrap().is_finite())),
        "{log}"
    );
    Checkpoint::load(tmp.path().join("w1"), tch::Device::Cpu)
        .expect("the --workers checkpoint loads");
    let o = parallel("w3", &["--threads", "2"]);
    assert!(
        !o.status.success() && String::from_utf8_lossy(&o.stderr).contains("leave --threads at 1")
    );

    // generate: joints [N, T, 22, 3], features and sidecar; same seed -> same motion.
    let out = tmp.path().join("gen/motion.npy");
    let gen_with = |seed: &str, guidance: Option<&str>| {
        let mut c = bin();
        c.args([
            "generate",
            "--checkpoint",
            ck.to_str().unwrap(),
            "--text",
            "a person walks forward",
            "--seconds",
            "2",
        ]);
        c.args([
            "--num",
            "2",
            "--seed",
            seed,
            "--steps",
            "5",
            "-o",
            out.to_str().unwrap(),
            "--device",
            "cpu",
        ]);
        if let Some(g) = guidance {
            c.args(["--guidance", g]);
        }
        run_ok(&mut c);
        reindiffuse::motion::io::read_npy(&out).unwrap()
    };
    let gen = |seed: &str| gen_with(seed, Some("2.5"));
    let j = gen("1");
    assert_eq!(j.shape(), &[2, 40, 22, 3]);
    assert!(j.iter().all(|v| v.is_finite()));
    let f = reindiffuse::motion::io::read_npy(tmp.path().join("gen/motion.features.npy")).unwrap();
    assert_eq!(f.shape(), &[2, 40, 263]);
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(tmp.path().join("gen/motion.json")).unwrap())
            .unwrap();
    assert_eq!(meta["lengths"], serde_json::json!([40, 40]));
    assert_eq!(meta["texts"][1], "a person walks forward");
    assert_eq!(gen("1"), j);
    assert_ne!(gen("2"), j);

    // Without --guidance the checkpoint's own guidance_param is used (and recorded).
    let cfg_path = ck.join("config.json");
    let mut cfg: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&cfg_path).unwrap()).unwrap();
    assert_eq!(cfg["guidance_param"], 2.5, "pretrain writes MDM's default");
    cfg["guidance_param"] = serde_json::json!(1.25);
    std::fs::write(&cfg_path, serde_json::to_string(&cfg).unwrap()).unwrap();
    let own = gen_with("1", None);
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(tmp.path().join("gen/motion.json")).unwrap())
            .unwrap();
    assert_eq!(meta["guidance"], 1.25);
    assert_ne!(own, j, "guidance 1.25 sampled like 2.5");
    assert_eq!(gen_with("1", Some("1.25")), own);
}

/// Two `pretrain` processes with the same seed write bit-identical weights (serial and with
/// `--workers 2`), and a run stopped after 2 steps and resumed to 4 equals an uninterrupted
/// 4-step run: what a shipped model's script must reproduce. Dropout and condition dropping on,
/// so the global generator's state matters (the initial weights and the masks once came from an
/// unseeded generator). The first process caps its CPU kernels itself, the second is given the
/// caps: on an AVX-512 CPU they differ unless the binary applies them.
#[test]
fn pretrain_is_reproducible_across_processes_and_resumes() {
    let _torch = torch_turn();
    if common::minilm().is_none() {
        return;
    }
    let (tmp, data, cfg_path) = tiny(|c| c);
    let cfg = Config::load(&cfg_path).unwrap();
    assert!(cfg.dropout > 0.0 && cfg.cond_mask_prob > 0.0);
    let caps = reindiffuse::device::TRAINING_KERNEL_CAPS;
    // A run's kernels are capped by the binary or, with `caller_caps`, by its environment.
    let run_with = |dir: &str, steps: &str, extra: &[&str], caller_caps: bool| {
        let mut c = bin();
        for (var, cap) in caps {
            if caller_caps {
                c.env(var, cap);
            } else {
                c.env_remove(var);
            }
        }
        c.args([
            "pretrain",
            "--config",
            cfg_path.to_str().unwrap(),
            "--steps",
            steps,
            "--seed",
            "7",
        ]);
        c.args([
            "--data",
            data.to_str().unwrap(),
            "--out",
            tmp.path().join(dir).to_str().unwrap(),
            "--batch",
            "4",
            "--device",
            "cpu",
        ]);
        c.args(extra);
        let log = run_ok(&mut c);
        if !caller_caps {
            let named = caps.map(|(var, cap)| format!("{var}={cap}")).join(" ");
            assert!(log.contains(&named), "no {named} in {log}");
        }
        std::fs::read(tmp.path().join(dir).join("model.safetensors")).unwrap()
    };
    let run = |dir: &str, steps: &str, extra: &[&str]| run_with(dir, steps, extra, false);
    let a = run("a", "4", &[]);
    // (assert! rather than assert_eq!: a failure would print the whole file.)
    assert!(
        a == run_with("b", "4", &[], true),
        "two processes with the same seed differ"
    );
    run("c", "2", &[]);
    assert!(
        a == run("c", "4", &["--resume"]),
        "2 steps + resume to 4 differ from 4 steps"
    );
    let par = ["--micro-batch", "2", "--workers", "2"];
    assert!(
        run("p", "3", &par) == run("q", "3", &par),
        "--workers 2 runs with the same seed differ"
    );
}

/// The run type itself, without the binary: a run stopped after 2 steps and reopened with
/// `resume` continues its log (steps 1..=4, each once, the same losses) and ends with the
/// weights of an uninterrupted 4-step run; a new run refuses a folder that holds a checkpoint.
#[test]
fn pretrain_run_resumes_in_the_library() {
    let _torch = torch_turn();
    use reindiffuse::model::run::{PretrainRun, PretrainSpec};
    if common::minilm().is_none() {
        return;
    }
    tch::set_num_threads(1); // as `reindiffuse pretrain` runs
    let (tmp, data, cfg_path) = tiny(|c| c);
    let spec = |dir: &str, steps: u64, resume: bool| PretrainSpec {
        data: data.clone(),
        out: tmp.path().join(dir),
        config: cfg_path.display().to_string(),
        text_encoder: None,
        lr: None,
        steps,
        batch: 4,
        micro_batch: 16,
        workers: 1,
        split: reindiffuse::motion::dataset::Split::Train,
        save_every: 1,
        seed: 7,
        resume,
    };
    let train = |s: PretrainSpec| {
        let mut run = PretrainRun::open(s, tch::Device::Cpu).unwrap();
        run.embed_captions(|_, _| {}).unwrap();
        let mut seen = Vec::new();
        run.train(|row| seen.push(row.step)).unwrap();
        (run, seen)
    };
    let (a, _) = train(spec("a", 4, false));
    let (_, first) = train(spec("b", 2, false));
    let (b, second) = train(spec("b", 4, true));
    assert_eq!((first, second), (vec![1, 2], vec![3, 4]));
    let steps: Vec<u64> = b.log.iter().map(|r| r.step).collect();
    assert_eq!(
        steps,
        [1, 2, 3, 4],
        "the resumed log continues the saved one"
    );
    for (x, y) in a.log.iter().zip(&b.log) {
        assert_eq!(
            x.terms, y.terms,
            "step {}: losses differ after resume",
            x.step
        );
    }
    let weights = |d: &str| std::fs::read(tmp.path().join(d).join("model.safetensors")).unwrap();
    assert!(
        weights("a") == weights("b"),
        "2 steps + resume to 4 differ from 4 steps"
    );
    let err = PretrainRun::open(spec("a", 4, false), tch::Device::Cpu)
        .err()
        .expect("overwrote");
    assert!(format!("{err:#}").contains("pass --resume"), "{err:#}");
}

#[test]
fn generate_rejects_bad_arguments() {
    let tmp = tempfile::tempdir().unwrap();
    let ck = tmp.path().join("none");
    for (flag, value, expect) in [
        ("--text", "  ", "--text is empty"),
        ("--seconds", "0", "outside (0, 9.8]"),
        ("--seconds", "9.9", "outside (0, 9.8]"),
        ("--seconds", "-1", "outside (0, 9.8]"),
        ("--steps", "0", "--steps must be at least 1"),
    ] {
        let mut c = bin();
        c.args([
            "generate",
            "--checkpoint",
            ck.to_str().unwrap(),
            "-o",
            tmp.path().join("o.npy").to_str().unwrap(),
        ]);
        if flag != "--text" {
            c.args(["--text", "walk"]);
        }
        c.arg(format!("{flag}={value}"));
        let out = c.output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{flag} {value} accepted");
        assert!(err.contains(expect), "{flag} {value}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
    // A missing checkpoint is a clear error too.
    let out = bin()
        .args([
            "generate",
            "--checkpoint",
            ck.to_str().unwrap(),
            "--text",
            "walk",
            "-o",
            "x.npy",
            "--device",
            "cpu",
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("does not exist"));
}
