//! Retargeting reproduces HumanML3D joints through FK from the URDF (mean < 1 cm, max < 3 cm),
//! continuously and within limits.
mod common;
use ndarray::Array3;
use reindiffuse_core::robot::{retarget, Humanoid};
use std::path::PathBuf;

/// The reference-data root, when it holds the reference motions.
fn shared() -> Option<PathBuf> {
    common::shared("reference").map(|_| common::shared_root())
}

fn reference_motions() -> Option<Vec<(String, Array3<f32>)>> {
    let s = shared()?;
    let mut files = vec![s.join("reference/humanml3d/new_joints/012314.npy")];
    let mut mdm: Vec<_> = std::fs::read_dir(s.join("reference/mdm_outputs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "npy"))
        .collect();
    mdm.sort();
    files.extend(mdm);
    Some(
        files
            .into_iter()
            .map(|f| {
                (
                    f.display().to_string(),
                    ndarray_npy::read_npy::<_, Array3<f32>>(&f).unwrap(),
                )
            })
            .collect(),
    )
}

/// The motion with each bone rescaled to the t2m length (directions kept): what a rigid robot can
/// reproduce. MDM's outputs come from `recover_from_ric`, which does not keep bone lengths.
fn with_t2m_bones(j: &Array3<f32>) -> Array3<f32> {
    let sk = &reindiffuse_core::motion::skeleton::T2M;
    let mut out = j.clone();
    for t in 0..j.shape()[0] {
        for c in 1..22 {
            let p = sk.parents[c].unwrap();
            let d: Vec<f32> = (0..3).map(|k| j[[t, c, k]] - j[[t, p, k]]).collect();
            let n = d.iter().map(|x| x * x).sum::<f32>().sqrt().max(1e-9);
            for k in 0..3 {
                out[[t, c, k]] = out[[t, p, k]] + d[k] / n * sk.bone_lengths_m[c];
            }
        }
    }
    out
}

/// Largest bone-length deviation from t2m accumulated from the root to each joint, per frame.
fn chain_length_deviation(j: &Array3<f32>, t: usize, c: usize) -> f64 {
    let sk = &reindiffuse_core::motion::skeleton::T2M;
    let mut s = 0.0;
    let mut i = c;
    while let Some(p) = sk.parents[i] {
        let n = (0..3)
            .map(|k| (j[[t, i, k]] - j[[t, p, k]]).powi(2))
            .sum::<f32>()
            .sqrt();
        s += (n - sk.bone_lengths_m[i]).abs() as f64;
        i = p;
    }
    s
}

#[test]
fn fk_reproduces_reference_motions() {
    let Some(motions) = reference_motions() else {
        return;
    };
    let h = Humanoid::t2m();
    for (name, raw) in &motions {
        // Real HumanML3D motions have t2m's bone lengths exactly; MDM outputs are projected
        // onto them first (the raw outputs are checked below).
        let j = with_t2m_bones(raw);
        let tr = retarget(&h, j.view(), 20.0).unwrap();
        let e = &tr.fk_error;
        eprintln!(
            "{name}: mean {:.5} m max {:.5} m at {:?} clamped {:.4}",
            e.mean_m, e.max_m, e.max_at, e.clamped_fraction
        );
        assert!(e.mean_m < 0.01, "{name}: mean {}", e.mean_m);
        assert!(e.max_m < 0.03, "{name}: max {}", e.max_m);
        // The raw motion: FK error bounded by the bone-length mismatch along the chain.
        let tr_raw = retarget(&h, raw.view(), 20.0).unwrap();
        let er = &tr_raw.fk_error;
        eprintln!(
            "{name} (raw bones): mean {:.4} m max {:.4} m at {:?}",
            er.mean_m, er.max_m, er.max_at
        );
        for (t, f) in tr_raw.frames.iter().enumerate() {
            for c in 0..22 {
                let want = reindiffuse_core::robot::design::hml_to_ros([
                    raw[[t, c, 0]],
                    raw[[t, c, 1]],
                    raw[[t, c, 2]],
                ]);
                let err = (0..3)
                    .map(|k| (f.links[c][k] - want[k] as f64).powi(2))
                    .sum::<f64>()
                    .sqrt();
                assert!(
                    err < chain_length_deviation(raw, t, c) + 0.03,
                    "{name} frame {t} joint {c}: {err}"
                );
            }
        }
        // Continuity: no 2 pi jumps, and fast changes (> 0.5 rad in 50 ms) are rare: they only
        // happen passing gimbal lock (an arm held out sideways), where pitch and yaw swap.
        let (mut fast, mut total) = (0usize, 0usize);
        for w in tr.frames.windows(2) {
            for (k, (a, b)) in w[0].positions.iter().zip(&w[1].positions).enumerate() {
                assert!(
                    (a - b).abs() < std::f64::consts::PI,
                    "{name}: {} jumps {a} -> {b} at t={}",
                    tr.joint_names[k],
                    w[1].t_s
                );
                fast += ((a - b).abs() > 0.5) as usize;
                total += 1;
            }
            let (q0, q1) = (w[0].root.orientation, w[1].root.orientation);
            let dot: f64 = (0..4).map(|i| q0[i] * q1[i]).sum();
            assert!(dot > 0.9, "{name}: root quaternion flips");
        }
        assert!(
            (fast as f64) < 0.002 * total as f64,
            "{name}: {fast} fast changes of {total}"
        );
        // Fast changes are the joints' own motion: no angle spins much faster than its ball turns
        // (the old pitch-roll-yaw shoulder did, passing gimbal lock with the arm out sideways).
        let spins = spinning_joint_frames(&h, &tr);
        assert!(
            spins.is_empty(),
            "{name}: joint angles spinning faster than their ball: {spins:?}"
        );
        // Within limits.
        for f in &tr.frames {
            for (k, v) in f.positions.iter().enumerate() {
                let [lo, hi] = h.links[h.dof_links[k]].limits;
                assert!(*v >= lo - 1e-9 && *v <= hi + 1e-9);
            }
        }
    }
}

/// Revolute joint-frames (frame, joint name, change, ball rotation) whose value changes by more
/// than 0.5 rad in a frame and by more than 3x the rotation of the ball it belongs to (the
/// relative rotation of the skeleton link to its skeleton parent): angles spinning at gimbal lock.
fn spinning_joint_frames(
    h: &Humanoid,
    tr: &reindiffuse_core::robot::Trajectory,
) -> Vec<(usize, String, f64, f64)> {
    let sk = h.skeleton;
    let mut out = Vec::new();
    let mut poses = [Vec::new(), Vec::new()];
    for (t, w) in tr.frames.windows(2).enumerate() {
        for (i, f) in w.iter().enumerate() {
            h.forward_kinematics(&f.root.isometry(), &f.positions, &mut poses[i]);
        }
        for c in 1..sk.num_joints() {
            let (pl, l) = (
                h.skeleton_links[sk.parents[c].unwrap()],
                h.skeleton_links[c],
            );
            let rel = |p: &[nalgebra::Isometry3<f64>]| p[pl].rotation.inverse() * p[l].rotation;
            let ball = rel(&poses[0]).angle_to(&rel(&poses[1]));
            for k in h.chain(pl, l).unwrap() {
                let (Some(d), reindiffuse_core::robot::JointKind::Revolute) =
                    (h.links[k].dof, h.links[k].kind)
                else {
                    continue;
                };
                let dq = (w[1].positions[d] - w[0].positions[d]).abs();
                if dq > 0.5 && dq > 3.0 * ball {
                    out.push((t + 1, h.links[k].joint_name.clone(), dq, ball));
                }
            }
        }
    }
    out
}

/// A rest-pose motion (HumanML3D axes) whose upper arms sweep `span_deg` either side of `center`
/// along the great circle heading `travel` (REP 103 vectors, left arm), `deg_per_frame`, with
/// the elbow bent 60 degrees towards `bend`; the right arm mirrors the left.
fn arm_sweep(
    center: [f64; 3],
    travel: [f64; 3],
    span_deg: f64,
    bend: [f64; 3],
    deg_per_frame: f64,
) -> Array3<f32> {
    use nalgebra::{Rotation3, Unit, Vector3};
    let sk = &reindiffuse_core::motion::skeleton::T2M;
    // The humanoid's rest pose (t2m bones, collar -> shoulder lateral), pelvis 0.95 m up.
    let h = Humanoid::t2m();
    let mut poses = Vec::new();
    h.forward_kinematics(
        &nalgebra::Isometry3::translation(0.0, 0.0, 0.95),
        &vec![0.0; h.num_dofs()],
        &mut poses,
    );
    let rest: Vec<Vector3<f64>> = h
        .skeleton_positions(&poses)
        .into_iter()
        .map(Vector3::from)
        .collect();
    let c = Vector3::from(center).normalize();
    let axis = Unit::new_normalize(c.cross(&Vector3::from(travel)));
    let frames = (2.0 * span_deg / deg_per_frame).round() as usize + 1;
    let mut j = Array3::<f32>::zeros((frames, 22, 3));
    for t in 0..frames {
        let mut p = rest.clone();
        let d =
            Rotation3::from_axis_angle(&axis, (t as f64 * deg_per_frame - span_deg).to_radians())
                * c;
        let fore = Rotation3::from_axis_angle(
            &Unit::new_normalize(d.cross(&Vector3::from(bend))),
            60f64.to_radians(),
        ) * d;
        for (side, (sh, el, wr)) in [(1.0, (16, 18, 20)), (-1.0, (17, 19, 21))] {
            let mirror = |v: Vector3<f64>| Vector3::new(v.x, side * v.y, v.z);
            p[el] = p[sh] + mirror(d) * sk.bone_lengths_m[el] as f64;
            p[wr] = p[el] + mirror(fore) * sk.bone_lengths_m[wr] as f64;
        }
        for (c, v) in p.iter().enumerate() {
            let hml =
                reindiffuse_core::robot::design::ros_to_hml([v.x as f32, v.y as f32, v.z as f32]);
            for k in 0..3 {
                j[[t, c, k]] = hml[k];
            }
        }
    }
    j
}

#[test]
fn arms_sweeping_through_common_poses_turn_their_joints_smoothly() {
    // Slow sweeps (1 degree per frame) of the upper arms through sideways (horizontal),
    // hanging, forward and overhead, each passing 2 degrees off the pose. Every shoulder and
    // elbow angle must then change by at most a small multiple of the sweep speed: the old
    // pitch-roll-yaw shoulder, in gimbal lock with the arm out sideways, spun its pitch and yaw
    // by up to pi within a few frames there (0.5-1 rad per frame). FK stays exact.
    let h = Humanoid::t2m();
    let (s2, c2) = 2f64.to_radians().sin_cos();
    let (fwd, up, med) = ([1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]);
    #[allow(clippy::type_complexity)] // (name, axis, start, degrees, reach): one row per sweep
    let sweeps: [(&str, [f64; 3], [f64; 3], f64, [f64; 3]); 6] = [
        (
            "sideways, horizontal sweep forward to back",
            [0.0, c2, s2],
            [-1.0, 0.0, 0.0],
            60.0,
            up,
        ),
        (
            "sideways, abduction down to up",
            [s2, c2, 0.0],
            up,
            80.0,
            fwd,
        ),
        (
            "hanging, flexion back to forward",
            [0.0, s2, -c2],
            fwd,
            60.0,
            fwd,
        ),
        ("forward, flexion down to up", [c2, s2, 0.0], up, 60.0, med),
        (
            "overhead, forward to back",
            [0.0, s2, c2],
            [-1.0, 0.0, 0.0],
            40.0,
            fwd,
        ),
        (
            "forward, horizontal sweep across to out",
            [c2, 0.0, -s2],
            [0.0, 1.0, 0.0],
            60.0,
            up,
        ),
    ];
    let step_deg = 1.0;
    for (name, center, travel, span, bend) in sweeps {
        let j = arm_sweep(center, travel, span, bend, step_deg);
        let tr = retarget(&h, j.view(), 20.0).unwrap();
        let e = &tr.fk_error;
        assert!(
            e.mean_m < 0.01 && e.max_m < 0.03,
            "{name}: FK error mean {} max {} at {:?}",
            e.mean_m,
            e.max_m,
            e.max_at
        );
        let mut worst = (0.0, String::new(), 0);
        for (t, w) in tr.frames.windows(2).enumerate() {
            for (k, n) in tr.joint_names.iter().enumerate() {
                let arm =
                    ["shoulder", "elbow"].iter().any(|p| n.contains(p)) && !n.contains("offset");
                let d = (w[1].positions[k] - w[0].positions[k]).abs();
                if arm && d > worst.0 {
                    worst = (d, n.clone(), t + 1);
                }
            }
        }
        eprintln!("{name}: {} frames, largest arm joint change {:.4} rad/frame ({} at frame {}), FK max {:.2e} m, clamped {:.4}", tr.frames.len(), worst.0, worst.1, worst.2, e.max_m, e.clamped_fraction);
        // 4x the sweep speed: the oblique shoulder's angles move at most 1 / sin(18.7 degrees)
        // times faster than the arm even where data come closest to its lock axis.
        assert!(
            worst.0 < 4.0 * step_deg.to_radians(),
            "{name}: {} changes by {} rad at frame {}",
            worst.1,
            worst.0,
            worst.2
        );
    }
}

#[test]
fn rotated_and_shifted_motion_gives_the_same_joint_angles() {
    // Retargeting is equivariant: yawing the whole motion about the vertical and shifting it
    // changes the root pose only.
    let Some(motions) = reference_motions() else {
        return;
    };
    let (_, j) = &motions[0];
    let h = Humanoid::t2m();
    let a = retarget(&h, j.view(), 20.0).unwrap();
    let (s, c) = 0.7f32.sin_cos();
    let mut r = j.clone();
    for mut f in r.outer_iter_mut() {
        for mut p in f.outer_iter_mut() {
            let (x, z) = (p[0], p[2]);
            p[0] = c * x + s * z + 1.5;
            p[2] = -s * x + c * z - 0.3;
        }
    }
    let b = retarget(&h, r.view(), 20.0).unwrap();
    for (fa, fb) in a.frames.iter().zip(&b.frames) {
        for (x, y) in fa.positions.iter().zip(&fb.positions) {
            assert!((x - y).abs() < 1e-3, "{x} vs {y}");
        }
    }
}

#[test]
fn bad_joints_are_errors_not_panics() {
    let h = Humanoid::t2m();
    assert!(retarget(&h, Array3::<f32>::zeros((0, 22, 3)).view(), 20.0).is_err());
    assert!(retarget(&h, Array3::<f32>::zeros((5, 21, 3)).view(), 20.0).is_err());
    let mut j = Array3::<f32>::ones((5, 22, 3));
    j[[2, 3, 1]] = f32::NAN;
    let e = retarget(&h, j.view(), 20.0).unwrap_err().to_string();
    assert!(e.contains("non-finite"), "{e}");
    // Degenerate (all joints at one point) input does not panic either.
    let _ = retarget(&h, Array3::<f32>::zeros((3, 22, 3)).view(), 20.0);
}
