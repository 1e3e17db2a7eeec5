//! The README's main job end to end (procedural motions, so it needs no model): every prompt
//! gets joints, a trajectory for the URDF, a physics report, a GIF, the same for the Unitree G1
//! (trajectory JSON, BeyondMimic CSV, GMR pickle, the project's NPZ, GIF), and the summary table.
use std::path::Path;
use std::process::Command;

#[test]
fn demo_writes_every_artefact_for_every_motion() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_reindiffuse"))
        .args([
            "demo",
            "--procedural",
            "--out",
            out.to_str().unwrap(),
            "--device",
            "cpu",
        ])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        stdout.contains("| motion |") && stdout.contains("motion_node"),
        "{stdout}"
    );
    let stems = motion_npys(&out);
    assert_eq!(stems.len(), 4, "{stems:?}");
    for s in &stems {
        let stem = s.trim_end_matches(".npy");
        for ext in [".traj.json", ".physics.json", ".gif"] {
            assert!(
                out.join(format!("{stem}{ext}")).exists(),
                "{stem}{ext} missing"
            );
        }
        let traj: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join(format!("{stem}.traj.json"))).unwrap())
                .unwrap();
        assert!(
            traj["fk_error"]["mean_m"].as_f64().unwrap() < 0.01,
            "{stem}: FK error"
        );
        check_g1(&out, stem);
        let phys: serde_json::Value = serde_json::from_slice(
            &std::fs::read(out.join(format!("{stem}.physics.json"))).unwrap(),
        )
        .unwrap();
        // The corpus motions are physically clean: no penetration, no clipping.
        assert_eq!(
            phys["metrics"]["penetrate_m"].as_f64().unwrap(),
            0.0,
            "{stem}"
        );
        assert_eq!(phys["metrics"]["clip_m"].as_f64().unwrap(), 0.0, "{stem}");
    }
    let summary = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(summary.contains("procedural generator"));
    assert!(
        summary.contains("| G1 IK err (m) |") && summary.contains("Unitree G1"),
        "{summary}"
    );
    // The kinematic classifier recognises each prompt's procedural family (sides are random).
    for kind in ["| walk |", "| jump |", "| wave (", "| kick ("] {
        assert!(summary.contains(kind), "{kind} missing from\n{summary}");
    }
    // MDM's results layout: [N, J, 3, T] plus the dictionary's other fields.
    let all = reindiffuse::motion::io::read_npy(out.join("results.npy")).unwrap();
    let meta: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("results.json")).unwrap()).unwrap();
    assert_eq!(all.shape()[..3], [4, 22, 3]);
    assert_eq!(meta["text"].as_array().unwrap().len(), 4);
    let len0 = meta["lengths"][0].as_u64().unwrap() as usize;
    let first = reindiffuse::motion::io::read_npy(out.join(&stems[0])).unwrap();
    assert_eq!(first.shape()[0], len0);
    assert_eq!(
        all[[0, 15, 1, 0]],
        first[[0, 15, 1]],
        "results.npy is not [N, J, 3, T]"
    );
}

/// The G1's files of motion `stem`: the trajectory (29 joints at 50 Hz), the CSV and NPZ
/// exports of the same frames, the rapier report and the GIF.
fn check_g1(out: &Path, stem: &str) {
    let read = |ext: &str| {
        std::fs::read(out.join(format!("{stem}_g1{ext}")))
            .unwrap_or_else(|e| panic!("{stem}_g1{ext}: {e}"))
    };
    let traj: serde_json::Value = serde_json::from_slice(&read(".json")).unwrap();
    let names = traj["joint_names"].as_array().unwrap();
    assert_eq!(names.len(), 29, "{stem}: G1 joints");
    assert_eq!(traj["fps"].as_f64(), Some(50.0), "{stem}");
    let frames = traj["frames"].as_array().unwrap().len();
    assert!(frames > 100, "{stem}: {frames} G1 frames");
    assert!(
        traj["fk_error"]["mean_m"].as_f64().unwrap().is_finite(),
        "{stem}: G1 IK error"
    );
    assert_eq!(traj["limits"]["rate_hz"].as_f64(), Some(50.0), "{stem}");
    // Headerless (BeyondMimic's np.loadtxt): every row 7 + 29 numbers; the rate in the sidecar.
    let csv = String::from_utf8(read(".csv")).unwrap();
    for (i, row) in csv.lines().enumerate() {
        let vals: Vec<f64> = row
            .split(',')
            .map(|v| {
                v.parse()
                    .unwrap_or_else(|e| panic!("{stem}_g1.csv:{}: {e}", i + 1))
            })
            .collect();
        assert_eq!(vals.len(), 7 + 29, "{stem}_g1.csv:{}", i + 1);
    }
    assert_eq!(csv.lines().count(), frames, "{stem}: CSV rows");
    let side: serde_json::Value = serde_json::from_slice(&read(".csv.json")).unwrap();
    assert_eq!(side["fps"].as_f64(), Some(50.0), "{stem}_g1.csv.json");
    assert_eq!(side["columns"][7].as_str(), Some("left_hip_pitch_joint"));
    // GMR's pickle (loaded with pickle + numpy in tests/robot_export.rs).
    assert!(read(".pkl").starts_with(b"\x80\x03}"), "{stem}_g1.pkl");
    let mut npz = zip::ZipArchive::new(std::io::Cursor::new(read(".npz"))).unwrap();
    for key in ["fps", "root_pos", "root_rot", "dof_pos", "joint_names"] {
        assert!(
            npz.by_name(&format!("{key}.npy")).is_ok(),
            "{stem}_g1.npz: no {key}"
        );
    }
    let phys: serde_json::Value = serde_json::from_slice(&read(".physics.json")).unwrap();
    assert_eq!(phys["frames"].as_u64(), Some(frames as u64), "{stem}");
    let gif = image::codecs::gif::GifDecoder::new(std::io::Cursor::new(read(".gif"))).unwrap();
    use image::AnimationDecoder;
    let n = gif.into_frames().count();
    assert_eq!(n, frames.div_ceil(5), "{stem}_g1.gif: frames");
}

/// The per-motion joint files in `out` (every `.npy` but `results.npy`), sorted.
fn motion_npys(out: &std::path::Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".npy") && n != "results.npy")
        .collect();
    v.sort();
    v
}

/// With the shipped default model (no flag): motions come from the model, and the summary says so.
#[test]
fn demo_runs_the_default_model() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_reindiffuse"))
        .args([
            "demo",
            "--out",
            out.to_str().unwrap(),
            "--device",
            "cpu",
            "--seconds",
            "3",
        ])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(stdout.contains("models/default"), "{stdout}");
    // Each prompt sampled as motion_node samples a goal: its candidates as one batch.
    assert!(stdout.contains(" candidates per prompt)"), "{stdout}");
    // Sampled at the model's own guidance scale (config.json), and the summary says which.
    let cfg = reindiffuse::model::Config::load(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("models/default/config.json"),
    )
    .unwrap();
    assert!(
        stdout.contains(&format!("(guidance {},", cfg.guidance_param)),
        "{stdout}"
    );
    let all = reindiffuse::motion::io::read_npy(out.join("results.npy")).unwrap();
    assert_eq!(all.shape(), [4, 22, 3, 60]);
    assert!(all.iter().all(|v| v.is_finite()));
    for n in motion_npys(&out) {
        assert!(out.join(n.replace(".npy", ".gif")).exists());
        assert!(out.join(n.replace(".npy", "_g1.gif")).exists());
    }
}
