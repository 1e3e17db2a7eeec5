//! The README's main job end to end (procedural motions, so it needs no model): every prompt
//! gets joints, a trajectory for the URDF, a physics report, a GIF, and the summary table.
use std::process::Command;

#[test]
fn demo_writes_every_artefact_for_every_motion() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_reindiffuse"))
        .args(["demo", "--procedural", "--out", out.to_str().unwrap(), "--device", "cpu"])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(stdout.contains("| motion |") && stdout.contains("motion_node"), "{stdout}");
    let names: Vec<String> = std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    let stems: Vec<&String> = names.iter().filter(|n| n.ends_with(".npy")).collect();
    assert_eq!(stems.len(), 4, "{names:?}");
    for s in stems {
        let stem = s.trim_end_matches(".npy");
        for ext in [".traj.json", ".physics.json", ".gif"] {
            assert!(out.join(format!("{stem}{ext}")).exists(), "{stem}{ext} missing");
        }
        let traj: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join(format!("{stem}.traj.json"))).unwrap()).unwrap();
        assert!(traj["fk_error"]["mean_m"].as_f64().unwrap() < 0.01, "{stem}: FK error");
        let phys: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join(format!("{stem}.physics.json"))).unwrap()).unwrap();
        // The corpus motions are physically clean: no penetration, no clipping.
        assert_eq!(phys["metrics"]["penetrate_m"].as_f64().unwrap(), 0.0, "{stem}");
        assert_eq!(phys["metrics"]["clip_m"].as_f64().unwrap(), 0.0, "{stem}");
    }
    assert!(std::fs::read_to_string(out.join("summary.md")).unwrap().contains("procedural generator"));
}
