//! `reindiffuse check` / `retarget` end to end: JSON summary fields, per-frame output, clear
//! errors on bad input.
mod common;

use common::reindiffuse as bin;

fn write(dir: &std::path::Path, name: &str, a: &ndarray::ArrayD<f32>) -> std::path::PathBuf {
    let p = dir.join(name);
    ndarray_npy::write_npy(&p, a).unwrap();
    p
}

/// The humanoid's rest pose (FK at zero), in HumanML3D axes, lowest joint on the floor, `t`
/// frames walking forward.
fn rest(t: usize) -> ndarray::ArrayD<f32> {
    let h = reindiffuse_core::robot::Humanoid::t2m();
    let mut poses = Vec::new();
    h.forward_kinematics(
        &nalgebra::Isometry3::identity(),
        &vec![0.0; h.num_dofs()],
        &mut poses,
    );
    let pos = h.skeleton_positions(&poses);
    let low = pos.iter().map(|p| p[2]).fold(f64::INFINITY, f64::min);
    let mut a = ndarray::Array3::<f32>::zeros((t, 22, 3));
    for f in 0..t {
        for c in 0..22 {
            let hml = reindiffuse_core::robot::design::ros_to_hml([
                pos[c][0] as f32,
                pos[c][1] as f32,
                (pos[c][2] - low) as f32,
            ]);
            for k in 0..3 {
                a[[f, c, k]] = hml[k] + if k == 2 { 0.05 * f as f32 } else { 0.0 };
            }
        }
    }
    a.into_dyn()
}

#[test]
fn check_prints_the_summary_and_frames() {
    let d = tempfile::tempdir().unwrap();
    let p = write(d.path(), "rest.npy", &rest(8));
    let out = bin()
        .arg("check")
        .arg(&p)
        .arg("--json")
        .arg("--frames")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for k in [
        "ground_penetration_max_m",
        "ground_penetration_frames",
        "float_frames",
        "foot_foot_penetration_max_m",
        "self_intersection_frames",
        "agreement",
    ] {
        assert!(v.get(k).is_some(), "missing {k}");
    }
    assert_eq!(v["per_frame"].as_array().unwrap().len(), 8);
    // Standing on the floor: no floating, no self-intersection, feet in contact.
    assert_eq!(v["float_frames"], 0);
    assert_eq!(v["self_intersection_frames"], 0);
    assert!(v["per_frame"][0]["feet"][0]["contact"].as_bool().unwrap());
    let text = bin().arg("check").arg(&p).output().unwrap();
    let s = String::from_utf8_lossy(&text.stdout);
    assert!(
        s.contains("ground_penetration_max_m") && s.contains("agreement"),
        "{s}"
    );
    // Lifting the figure 20 cm floats every frame.
    let mut up = rest(8);
    up.slice_mut(ndarray::s![.., .., 1])
        .mapv_inplace(|y| y + 0.2);
    let p2 = write(d.path(), "up.npy", &up);
    let v: serde_json::Value = serde_json::from_slice(
        &bin()
            .arg("check")
            .arg(&p2)
            .arg("--json")
            .output()
            .unwrap()
            .stdout,
    )
    .unwrap();
    assert_eq!(v["float_frames"], 8);
}

#[test]
fn retarget_writes_the_trajectory() {
    let d = tempfile::tempdir().unwrap();
    let p = write(d.path(), "rest.npy", &rest(5));
    let o = d.path().join("traj.json");
    assert!(bin()
        .arg("retarget")
        .arg(&p)
        .arg("-o")
        .arg(&o)
        .status()
        .unwrap()
        .success());
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&o).unwrap()).unwrap();
    let names = v["joint_names"].as_array().unwrap();
    assert_eq!(names.len(), 60);
    let f0 = &v["frames"][0];
    assert_eq!(f0["root"]["orientation"].as_array().unwrap().len(), 4);
    assert_eq!(f0["positions"].as_object().unwrap().len(), 60);
    assert!(v["fk_error"]["max_m"].as_f64().unwrap() < 1e-6);
    // The rest pose retargets to zero: every joint value.
    for (n, x) in f0["positions"].as_object().unwrap() {
        assert!(x.as_f64().unwrap().abs() < 1e-6, "{n} = {x}");
    }
}

#[test]
fn bad_input_is_a_clear_error() {
    let d = tempfile::tempdir().unwrap();
    let mut nan = rest(3);
    nan[[1, 4, 0]] = f32::NAN;
    let cases = [
        (write(d.path(), "nan.npy", &nan), "non-finite"),
        (
            write(
                d.path(),
                "shape.npy",
                &ndarray::ArrayD::<f32>::zeros(ndarray::IxDyn(&[3, 21, 3])),
            ),
            "shape",
        ),
        (
            write(
                d.path(),
                "zero.npy",
                &ndarray::ArrayD::<f32>::zeros(ndarray::IxDyn(&[0, 22, 3])),
            ),
            "zero frames",
        ),
        (
            write(
                d.path(),
                "flat.npy",
                &ndarray::ArrayD::<f32>::zeros(ndarray::IxDyn(&[3, 66])),
            ),
            "shape",
        ),
    ];
    for (p, want) in cases {
        for sub in ["check", "retarget"] {
            let mut c = bin();
            c.arg(sub).arg(&p);
            if sub == "retarget" {
                c.arg("-o").arg(d.path().join("o.json"));
            }
            let out = c.output().unwrap();
            let err = String::from_utf8_lossy(&out.stderr);
            assert_eq!(out.status.code(), Some(1), "{sub} {}: {err}", p.display());
            assert!(
                err.contains(want) && !err.contains("panicked"),
                "{sub}: {err}"
            );
        }
    }
}
