//! The motion CLI end to end: `reindiffuse metrics`, `joints`, `features` on the real shared
//! files and on bad files made here.
mod common;
use ndarray::{ArrayD, Ix3, IxDyn};
use reindiffuse::motion::io::{read_npy, write_npy};
use std::path::{Path, PathBuf};
use std::process::Output;

fn bin(args: &[&str]) -> Output {
    common::reindiffuse()
        .args(args)
        .output()
        .expect("run reindiffuse")
}

fn shared() -> Option<PathBuf> {
    common::shared("reference")
}

fn json_lines(out: &Output) -> Vec<serde_json::Value> {
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout.clone())
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

#[test]
fn metrics_match_the_reference_for_joints_and_features() {
    let Some(root) = shared() else { return };
    let reference: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(root.join("physics_metrics.json")).unwrap())
            .unwrap();
    let want = |file: &str| {
        reference["motions"]
            .as_array()
            .unwrap()
            .iter()
            .find(|m| m["file"] == file)
            .unwrap()
            .clone()
    };

    let mdm = root.join("mdm_outputs");
    let feats = root.join("humanml3d/new_joint_vecs/012314.npy");
    let lines = json_lines(&bin(&[
        "metrics",
        mdm.to_str().unwrap(),
        feats.to_str().unwrap(),
    ]));
    assert_eq!(lines.len(), 6, "4 MDM motions, 1 feature file, the mean");
    for line in &lines[..5] {
        let file = line["file"].as_str().unwrap();
        let key = if file.ends_with("012314.npy") {
            "humanml3d/new_joints/012314.npy".to_string() // features recover to these joints
        } else {
            format!(
                "mdm_outputs/{}",
                Path::new(file).file_name().unwrap().to_str().unwrap()
            )
        };
        let w = want(&key);
        assert_eq!(line["frames"], w["frames"], "{file}");
        for k in ["skate_ratio", "float_m", "penetrate_m", "clip_m"] {
            let (g, r) = (line[k].as_f64().unwrap(), w[k].as_f64().unwrap());
            assert!((g - r).abs() < 1e-4, "{file} {k}: {g} vs {r}");
        }
    }
    let mean = &lines[5]["mean"];
    let avg: f64 = lines[..5]
        .iter()
        .map(|l| l["skate_ratio"].as_f64().unwrap())
        .sum::<f64>()
        / 5.0;
    assert!((mean["skate_ratio"].as_f64().unwrap() - avg).abs() < 1e-12);
    assert_eq!(lines[5]["motions"], 5);
}

#[test]
fn normalised_features_use_mean_std() {
    let Some(root) = shared() else { return };
    let dir = tempfile::tempdir().unwrap();
    let h = root.join("humanml3d");
    let (mean, std) = (
        read_npy(h.join("Mean.npy")).unwrap(),
        read_npy(h.join("Std.npy")).unwrap(),
    );
    let feats = read_npy(h.join("new_joint_vecs/012314.npy")).unwrap();
    let normed = (&feats - &mean) / &std;
    let p = dir.path().join("normed.npy");
    write_npy(&p, &normed).unwrap();
    let (m, s) = (h.join("Mean.npy"), h.join("Std.npy"));
    let lines = json_lines(&bin(&[
        "metrics",
        p.to_str().unwrap(),
        "--mean",
        m.to_str().unwrap(),
        "--std",
        s.to_str().unwrap(),
    ]));
    assert!(
        (lines[0]["skate_ratio"].as_f64().unwrap() - 0.136095).abs() < 1e-4,
        "{:?}",
        lines[0]
    );
    assert!(
        (lines[0]["float_m"].as_f64().unwrap() - 0.428326).abs() < 1e-4,
        "{:?}",
        lines[0]
    );
    let table = bin(&[
        "metrics",
        "--format",
        "table",
        p.to_str().unwrap(),
        "--mean",
        m.to_str().unwrap(),
        "--std",
        s.to_str().unwrap(),
    ]);
    let text = String::from_utf8(table.stdout).unwrap();
    assert!(
        text.contains("Skate ratio") && text.contains("Penetrate (m)") && text.contains("0.1361"),
        "{text}"
    );
}

#[test]
fn joints_and_features_commands_round_trip() {
    let Some(root) = shared() else { return };
    let dir = tempfile::tempdir().unwrap();
    let (j_out, f_out, j2_out) = (
        dir.path().join("j.npy"),
        dir.path().join("f.npy"),
        dir.path().join("j2.npy"),
    );
    let feats = root.join("humanml3d/new_joint_vecs/012314.npy");
    let out = bin(&[
        "joints",
        feats.to_str().unwrap(),
        "-o",
        j_out.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let got = read_npy(&j_out).unwrap();
    let want = read_npy(root.join("humanml3d/new_joints/012314.npy")).unwrap();
    let err = (&got - &want).mapv(f32::abs).fold(0.0f32, |m, &x| m.max(x));
    assert!(err < 1e-4, "joints command: {err} m");

    // joints -> features -> joints: the input lowered onto the floor (it is already on the t2m
    // skeleton, at the origin, facing +Z), minus the last frame.
    let out = bin(&[
        "features",
        j_out.to_str().unwrap(),
        "-o",
        f_out.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(read_npy(&f_out).unwrap().shape(), &[169, 263]);
    assert!(bin(&[
        "joints",
        f_out.to_str().unwrap(),
        "-o",
        j2_out.to_str().unwrap()
    ])
    .status
    .success());
    let back = read_npy(&j2_out)
        .unwrap()
        .into_dimensionality::<Ix3>()
        .unwrap();
    let want = want.into_dimensionality::<Ix3>().unwrap();
    let floor = want
        .slice(ndarray::s![.., .., 1])
        .fold(f32::INFINITY, |m, &y| m.min(y));
    let mut err = 0.0f32;
    for ((t, j, c), &v) in back.indexed_iter() {
        let w = want[[t, j, c]] - if c == 1 { floor } else { 0.0 };
        err = err.max((v - w).abs());
    }
    assert!(err < 1e-3, "round trip through the CLI: {err} m");
}

#[test]
fn bad_input_fails_cleanly_naming_file_and_problem() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let write = |name: &str, shape: &[usize], fill: f32| {
        let p = d.join(name);
        write_npy(&p, &ArrayD::from_elem(IxDyn(shape), fill)).unwrap();
        p.to_str().unwrap().to_string()
    };
    std::fs::write(d.join("empty.npy"), b"").unwrap();
    std::fs::write(d.join("text.npy"), b"not numpy at all").unwrap();
    let empty = d.join("empty.npy").to_str().unwrap().to_string();
    let text = d.join("text.npy").to_str().unwrap().to_string();
    let shape = write("shape.npy", &[10, 7], 0.0);
    let nan = write("nan.npy", &[10, 22, 3], f32::NAN);
    let zero = write("zero.npy", &[0, 263], 0.0);
    let one = write("one.npy", &[1, 22, 3], 0.0);
    let feats = write("feats.npy", &[3, 263], 0.0);
    let out = d.join("out.npy").to_str().unwrap().to_string();
    let cases: Vec<(Vec<&str>, &str, &str)> = vec![
        (vec!["metrics", &empty], "empty.npy", "empty file"),
        (vec!["metrics", &text], "text.npy", "not an .npy file"),
        (vec!["metrics", &shape], "shape.npy", "neither joints"),
        (vec!["metrics", &nan], "nan.npy", "NaN"),
        (vec!["metrics", &zero], "zero.npy", "no frames"),
        (
            vec!["metrics", "/nonexistent/x.npy"],
            "x.npy",
            "cannot read",
        ),
        (vec!["joints", &nan, "-o", &out], "nan.npy", "NaN"),
        (
            vec!["joints", &one, "-o", &out],
            "one.npy",
            "expected features",
        ),
        (
            vec!["features", &feats, "-o", &out],
            "feats.npy",
            "expected joints",
        ),
        (vec!["features", &one, "-o", &out], "one.npy", "2 frames"),
        (
            vec!["features", &text, "-o", &out],
            "text.npy",
            "not an .npy file",
        ),
    ];
    for (args, file, problem) in cases {
        let o = bin(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
        assert!(
            err.contains(file) && err.contains(problem),
            "{args:?}: {err}"
        );
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
    assert!(!d.join("out.npy").exists(), "failed commands write nothing");

    // A folder with good and bad files: the good ones are reported, the run still fails.
    let good = d.join("mixed");
    std::fs::create_dir(&good).unwrap();
    write_npy(
        good.join("a.npy"),
        &ArrayD::from_elem(IxDyn(&[5, 22, 3]), 1.0),
    )
    .unwrap();
    std::fs::write(good.join("b.npy"), b"").unwrap();
    let o = bin(&["metrics", good.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    let stdout = String::from_utf8(o.stdout).unwrap();
    assert!(
        stdout.contains("a.npy") && stdout.contains("\"motions\":1"),
        "{stdout}"
    );
    assert!(String::from_utf8_lossy(&o.stderr).contains("b.npy"));
}
