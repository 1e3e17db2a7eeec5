//! Real robots through joint maps (`urdf/g1.yaml`, `urdf/talos.yaml`, both from the
//! example-robot-data wheel, installed into the per-user cache on first use): the real motion
//! 012314, every corpus family and the shipped model's outputs retargeted at 50 Hz stay inside
//! every URDF position and velocity limit, follow their scaled targets within 5 cm on average,
//! and never put a foot more than 1 cm into the ground. On the G1, real 012314 and the shipped
//! model's motions also give a posture a tracker can follow (issue 33): no joint within 1 % of
//! its range from a limit on more than 5 % of frames, no mapped body more than 10 cm from its
//! target, every sole contact point of a planted foot within 5 mm of the ground and its yaw
//! within 10 degrees of the human's heel-toe line, the rate limiter on at most 1 % of
//! joint-frames. A second engine (pybullet) poses the same URDFs from
//! TRAJ.json in crates/core/tests/robot_pybullet.rs.
mod common;
use rand::SeedableRng;
use reindiffuse::robot::ik::{lowest_point_z, sole_points};
use reindiffuse::robot::{JointMap, Target, Trajectory};
use reindiffuse::synth::{families::Family, generate_family};
use std::path::{Path, PathBuf};

/// The tracking-policy rate the issue asks for.
const RATE_HZ: f64 = 50.0;
/// Mean distance of the mapped bodies from their (scaled) targets, metres.
const MAX_MEAN_ERROR_M: f64 = 0.05;
/// How far a foot's collision geometry may go below the ground, metres.
const MAX_FOOT_DEPTH_M: f64 = 0.01;

fn map_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("urdf")
        .join(name)
}

fn real_or_synthetic() -> ndarray::Array3<f32> {
    common::real_or_synthetic().0
}

/// A joint this close to a limit (fraction of its range) is at the limit.
const AT_LIMIT_FRACTION: f64 = 0.01;
/// The most frames any one joint may spend at a limit (issue 33).
const MAX_AT_LIMIT_FRAMES: f64 = 0.05;
/// The farthest any mapped body may be from its target on any frame, metres (issue 33).
const MAX_BODY_ERROR_M: f64 = 0.10;
/// How far a planted foot's sole contact point may be from the ground, metres (issue 33).
const MAX_SOLE_HEIGHT_M: f64 = 0.005;
/// How far a planted foot may turn about the vertical from the human's heel-toe line, radians:
/// the line is an estimate from two joints, and turning the foot a little is how the IK reaches
/// a knee beside the foot's line (`urdf/g1.yaml`'s `stance.yaw`); a free yaw turns it 71 degrees.
const MAX_STANCE_YAW_RAD: f64 = 0.175;
/// The least share of the human's contact time (output frames) whose planted feet the sole bound
/// measures: a stricter stance test must not pass it by planting nothing. The shipped model's
/// run is exempt: its feet slide faster than `SKATE_SPEED_M_S` on most contact frames.
const MIN_PLANTED_SHARE: f64 = 0.75;

/// Asserts that `p`'s planted frames cover at least [`MIN_PLANTED_SHARE`] of its contact time.
fn assert_planted_share(p: &Posture, what: &str) {
    let share = p.planted_frames as f64 / (p.contact_frames as f64 * RATE_HZ / 20.0);
    assert!(
        share >= MIN_PLANTED_SHARE,
        "{what}: planted on {:.0} % of the contact time",
        100.0 * share
    );
}

/// The most joint-frames the rate limiter may hold back (issue 33).
const MAX_HELD_BACK: f64 = 0.01;

/// The posture measures of issue 33 on a mapped robot's output at 50 Hz.
#[derive(Debug, Default)]
struct Posture {
    /// Largest fraction of frames one joint spends within `AT_LIMIT_FRACTION` of a limit.
    at_limit: f64,
    /// That joint.
    at_limit_joint: String,
    /// Largest |height| of a planted foot's sole contact point, metres.
    sole_m: f64,
    /// Largest turn of a planted foot about the vertical away from its stance target (the
    /// human's heel-toe line), radians.
    yaw_rad: f64,
    /// Output frames with a planted foot, and the human's contact frames (input rate).
    planted_frames: usize,
    contact_frames: usize,
    /// Joint-frames the rate limiter held back, as a fraction.
    held: f64,
}

/// Measures `traj` (at `RATE_HZ`, from `joints` at 20 fps) against issue 33's posture bounds.
fn posture(m: &JointMap, joints: &ndarray::Array3<f32>, traj: &Trajectory) -> Posture {
    let targets = m.targets(joints.view(), 20.0).unwrap();
    let dofs = m.robot.num_dofs();
    let mut out = Posture::default();
    let mut counts = vec![0usize; dofs];
    for f in &traj.frames {
        for (d, &v) in f.positions.iter().enumerate() {
            let [lo, hi] = m.robot.links[m.robot.dof_links[d]].limits;
            let tol = AT_LIMIT_FRACTION * (hi - lo);
            counts[d] += (v - lo < tol || hi - v < tol) as usize;
        }
    }
    let (d, &c) = counts.iter().enumerate().max_by_key(|(_, c)| **c).unwrap();
    out.at_limit = c as f64 / traj.frames.len() as f64;
    out.at_limit_joint = traj.joint_names[d].clone();
    let rest = m.rest_poses();
    let soles = m.feet.map(|l| sole_points(&m.robot, l, &rest[l].rotation));
    let mut poses = vec![];
    for f in &traj.frames {
        // Planted at an output frame: planted on both input frames around it.
        let x = f.t_s * 20.0;
        let (i0, i1) = (
            x.floor() as usize,
            (x.ceil() as usize).min(targets.stance.len() - 1),
        );
        m.robot
            .forward_kinematics(&f.root.isometry(), &f.positions, &mut poses);
        let mut any = false;
        for side in 0..2 {
            if targets.stance[i0][side].is_none() || targets.stance[i1][side].is_none() {
                continue;
            }
            any = true;
            let pose = poses[m.feet[side]];
            let target = targets.stance[i0][side].unwrap().rotation;
            let yaw = (pose.rotation * target.inverse()).scaled_axis().z.abs();
            out.yaw_rad = out.yaw_rad.max(yaw);
            for p in &soles[side] {
                let z = (pose * nalgebra::Point3::from(*p)).z;
                out.sole_m = out.sole_m.max(z.abs());
            }
        }
        out.planted_frames += any as usize;
    }
    out.contact_frames = targets.contact.iter().filter(|c| c[0] || c[1]).count();
    let held = traj.limits.as_ref().unwrap().velocity_limited;
    out.held = held as f64 / (traj.frames.len() * dofs) as f64;
    out
}

/// Asserts issue 33's posture bounds.
fn assert_posture(p: &Posture, traj: &Trajectory, what: &str) {
    assert!(
        p.at_limit <= MAX_AT_LIMIT_FRAMES,
        "{what}: {} within 1 % of a limit on {:.1} % of frames",
        p.at_limit_joint,
        100.0 * p.at_limit
    );
    let e = &traj.fk_error;
    assert!(
        e.max_m <= MAX_BODY_ERROR_M,
        "{what}: a body {:.3} m from its target ({:?})",
        e.max_m,
        e.max_at
    );
    assert!(
        p.sole_m <= MAX_SOLE_HEIGHT_M,
        "{what}: a planted sole point {:.4} m from the ground",
        p.sole_m
    );
    assert!(
        p.yaw_rad <= MAX_STANCE_YAW_RAD,
        "{what}: a planted foot {:.1} degrees off the human's heel-toe yaw",
        p.yaw_rad.to_degrees()
    );
    assert!(
        p.held <= MAX_HELD_BACK,
        "{what}: the rate limiter held {:.2} % of joint-frames",
        100.0 * p.held
    );
}

/// Retargets at 50 Hz and checks the bounds; returns the trajectory and, for a mapped
/// robot, its posture measures.
fn check(
    target: &Target,
    joints: &ndarray::Array3<f32>,
    what: &str,
    max_mean_m: f64,
) -> (Trajectory, Option<Posture>) {
    let traj = target.retarget(joints.view(), 20.0, Some(RATE_HZ)).unwrap();
    let l = traj.limits.as_ref().unwrap();
    let e = &traj.fk_error;
    eprintln!(
        "{what}: {} frames, error mean {:.4} m max {:.4} m ({:?}), at a limit {:.1}%, max velocity \
         {:.0}% ({}), held back {}",
        traj.frames.len(),
        e.mean_m,
        e.max_m,
        e.max_at,
        100.0 * e.clamped_fraction,
        100.0 * l.max_velocity_ratio,
        l.worst_joint,
        l.velocity_limited
    );
    let mut worst = e.per_joint_mean_m.clone();
    worst.sort_by(|a, b| b.1.total_cmp(&a.1));
    eprintln!(
        "  worst bodies (mean m): {:.3?}",
        &worst[..4.min(worst.len())]
    );
    assert_eq!(traj.fps, RATE_HZ);
    assert_eq!(
        l.position_violations, 0,
        "{what}: joints outside their limits"
    );
    assert!(
        l.max_velocity_ratio <= 1.0 + 1e-9,
        "{what}: {} at {:.3} x its velocity limit",
        l.worst_joint,
        l.max_velocity_ratio
    );
    assert!(
        e.mean_m < max_mean_m,
        "{what}: mean error {:.4} m",
        e.mean_m
    );
    if let Target::Mapped(m) = target {
        let mut poses = vec![];
        let mut lowest = f64::INFINITY;
        for f in &traj.frames {
            m.robot
                .forward_kinematics(&f.root.isometry(), &f.positions, &mut poses);
            for &foot in &m.feet {
                lowest = lowest.min(lowest_point_z(&m.robot, foot, &poses[foot]));
            }
        }
        assert!(
            lowest > -MAX_FOOT_DEPTH_M,
            "{what}: a foot {lowest:.4} m deep"
        );
        let p = posture(m, joints, &traj);
        eprintln!(
            "  posture: {} at a limit on {:.1} % of frames, planted sole points within {:.4} m, \
             planted feet within {:.1} degrees of the human's heel-toe yaw ({} frames planted, {} \
             input frames in contact), held back {:.2} %",
            p.at_limit_joint,
            100.0 * p.at_limit,
            p.sole_m,
            p.yaw_rad.to_degrees(),
            p.planted_frames,
            p.contact_frames,
            100.0 * p.held
        );
        return (traj, Some(p));
    }
    (traj, None)
}

fn g1() -> Target {
    Target::Mapped(Box::new(JointMap::load(map_path("g1.yaml")).unwrap()))
}

#[test]
fn g1_follows_the_real_motion_within_its_limits() {
    let t = g1();
    let (traj, p) = check(&t, &real_or_synthetic(), "G1 012314", MAX_MEAN_ERROR_M);
    let p = p.unwrap();
    assert_planted_share(&p, "G1 012314");
    assert_posture(&p, &traj, "G1 012314");
    assert_eq!(traj.joint_names.len(), 29);
    assert_eq!(traj.joint_names[0], "left_hip_pitch_joint"); // URDF order
}

/// Per family: the G1's range of motion (waist pitch +-30 deg, ankle dorsiflexion 30 deg,
/// elbows that never straighten past 30 deg) cannot reach a pick-up's floor or a deep squat's
/// pose at the robot's limb lengths; every family stays under this, their pooled mean under 5 cm.
const MAX_FAMILY_MEAN_ERROR_M: f64 = 0.07;

#[test]
fn g1_follows_every_corpus_family() {
    let t = g1();
    let (mut sum, mut frames) = (0.0, 0usize);
    for (i, fam) in Family::ALL.into_iter().enumerate() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(100 + i as u64);
        let m = generate_family(fam, &mut rng);
        let (traj, _) = check(&t, &m.joints, fam.name(), MAX_FAMILY_MEAN_ERROR_M);
        sum += traj.fk_error.mean_m * traj.frames.len() as f64;
        frames += traj.frames.len();
    }
    let pooled = sum / frames as f64;
    eprintln!("pooled mean error {pooled:.4} m over {frames} frames");
    assert!(pooled < MAX_MEAN_ERROR_M, "pooled mean error {pooled:.4} m");
}

/// The t2m humanoid's largest FK error on 012314 at 50 Hz (issue 33: 1 cm on every frame).
const T2M_MAX_ERROR_50_HZ_M: f64 = 0.01;

#[test]
fn the_t2m_humanoid_meets_the_same_limits_at_50_hz() {
    let t = Target::load(None, None).unwrap();
    let j = real_or_synthetic();
    let (traj, _) = check(&t, &j, "t2m humanoid 012314", 0.01);
    // The analytic retarget solves at the output rate on joints resampled bone by bone
    // (`timing::resample_joints`), so every output frame is a pose with the skeleton's lengths.
    assert!(
        traj.fk_error.max_m < T2M_MAX_ERROR_50_HZ_M,
        "t2m humanoid 012314: {:.4} m at {:?}",
        traj.fk_error.max_m,
        traj.fk_error.max_at
    );
    // Resampled over the same span: (T - 1) / 20 s at 50 Hz, both ends included.
    let span_s = (j.shape()[0] - 1) as f64 / 20.0;
    assert_eq!(traj.frames.len(), (span_s * RATE_HZ).floor() as usize + 1);
}

#[test]
fn a_second_robot_needs_only_its_map() {
    let t = Target::Mapped(Box::new(JointMap::load(map_path("talos.yaml")).unwrap()));
    check(&t, &real_or_synthetic(), "Talos 012314", MAX_MEAN_ERROR_M);
}

#[test]
fn bad_maps_are_refused_with_the_names_at_fault() {
    let dir = tempfile::tempdir().unwrap();
    let good = std::fs::read_to_string(map_path("g1.yaml")).unwrap();
    let cases = [
        (
            good.replace("root_link: pelvis", "root_link: pelvis\nwings: 2"),
            "wings",
        ),
        (
            good.replace("link: left_knee_link", "link: left_kneee_link"),
            "left_kneee_link",
        ),
        (
            good.replace("  left_knee:", "  left_kneecap:"),
            "left_kneecap",
        ),
        (
            good.replace(
                "left_wrist:     {link: left_wrist_yaw_link, position: 1.0}",
                "left_wrist:     {link: left_wrist_yaw_link, position: 1.0, orientation: 1.0}",
            ),
            "orientation target",
        ),
        (
            good.replace("root_link: pelvis", "root_link: torso_link"),
            "root link",
        ),
        (
            good.replace("stance: {yaw: 0.03}", "stance: {heel: 1.0}"),
            "heel",
        ),
        (
            good.replace(
                "root_link: pelvis",
                "root_link: pelvis\nsoft_limits: {fraction: 1.5}",
            ),
            "soft_limits.fraction",
        ),
        (
            good.replace("stance: {yaw: 0.03}", "stance: {position: -1.0}"),
            "stance.position",
        ),
        (
            good.replace("stance: {yaw: 0.03}", "stance: {yaw: -0.5}"),
            "stance.yaw",
        ),
    ];
    for (text, needle) in cases {
        assert_ne!(text, good, "the case for {needle} changed nothing");
        let p = dir.path().join("bad.yaml");
        std::fs::write(&p, text).unwrap();
        let err = format!("{:#}", JointMap::load(&p).unwrap_err());
        assert!(err.contains(needle), "{needle}: {err}");
    }
}

#[test]
fn the_shipped_models_motions_retarget_within_limits() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/default");
    tch::set_num_threads(1);
    let ck = reindiffuse::model::Checkpoint::load(&dir, tch::Device::Cpu).unwrap();
    let prompts = [
        "a person walks forward",
        "a person waves with the right hand",
        "a person kicks with the left leg",
        "a person jumps in place",
        "a person runs forward",
    ];
    let frames = 4 * ck.skeleton.fps as usize;
    let motions = ck
        .sample_joints(&prompts, &[frames; 5], 11, 50, ck.guidance(None))
        .unwrap();
    let (g1, t2m) = (g1(), Target::load(None, None).unwrap());
    for (p, m) in prompts.iter().zip(&motions) {
        let what = format!("G1 `{p}`");
        let (traj, posture) = check(&g1, m, &what, MAX_MEAN_ERROR_M);
        let posture = posture.unwrap();
        if !p.contains("runs") {
            assert_planted_share(&posture, &what);
        }
        assert_posture(&posture, &traj, &what);
        check(&t2m, m, &format!("t2m humanoid `{p}`"), 0.01);
    }
}
