//! `reindiffuse demo`: the main job. Text prompts -> motions (the default model, or a given
//! checkpoint) -> joint-based physical metrics + rapier ground check -> retargeting to the humanoid
//! URDF, and to the Unitree G1 (`urdf/g1.yaml`, at 50 Hz, checked on its own collision geometry)
//! -> files under `--out` and a summary table.
//!
//! Without a model (no `models/default` and no `--checkpoint`, or `--procedural`), the motions come from the procedural
//! corpus generator (`src/synth`), one per prompt's family, and every output says so.
use crate::device::DeviceSpec;
use crate::eval::kinematic::classify_joints;
use crate::eval::physical::{physical_metrics, PhysicalMetrics};
use crate::model::Checkpoint;
use crate::motion::io::{write_atomic, write_npy};
use crate::motion::skeleton::T2M;
use crate::physics::ContactReport;
use crate::physics::{GroundParams, GroundScene};
use crate::pipeline::{CandidateChoice, CheckReport, Gate, DEFAULT_NUM_CANDIDATES};
use crate::render::figure::{render_figure_gif, Figure};
use crate::render::{render_gif, RenderOptions};
use crate::robot::balance::{BalanceFilter, BalanceParams};
use crate::robot::export::{csv_rate_note, write_csv, write_gmr_pickle, write_npz};
use crate::robot::{retarget, Humanoid, LimitReport, Target};
use crate::synth::{families::Family, generate_family};
use anyhow::Context;
use rand::SeedableRng;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The prompts of the demo, with the corpus family that stands in for each without a model.
pub const DEFAULT_PROMPTS: [(&str, Family); 4] = [
    ("a person walks forward", Family::Walk),
    ("someone jumps in place", Family::JumpInPlace),
    ("a person waves with the right hand", Family::Wave),
    ("a man kicks with his left leg", Family::Kick),
];

/// Arguments of `reindiffuse demo`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Output folder (created; files in it are replaced).
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
    /// Model checkpoint folder (default: `models/default` when it exists).
    #[arg(long)]
    pub checkpoint: Option<PathBuf>,
    /// Use the procedural generator even when a model exists.
    #[arg(long)]
    pub procedural: bool,
    /// Prompts (default: four covering walking, jumping, waving, kicking).
    #[arg(long = "prompt")]
    pub prompts: Vec<String>,
    /// Motion length, seconds.
    #[arg(long, default_value_t = 4.0)]
    pub seconds: f64,
    /// Seed of the first candidate's sampling noise (the next ones count up).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Denoising steps [default: the model's `sample_steps`].
    #[arg(long)]
    pub steps: Option<usize>,
    /// ancestral, ddim or dpmpp2m [default: the model's `sampler`].
    #[arg(long)]
    pub sampler: Option<crate::diffusion::Sampler>,
    /// Classifier-free guidance scale [default: the model's `guidance_param`].
    #[arg(long)]
    pub guidance: Option<f64>,
    /// Candidates sampled per prompt as one batch, as motion_node does for a goal; the demo
    /// shows the one the node would publish: the first that passes its default gate, else the
    /// best by reward [default: the node's `num_candidates`].
    #[arg(long)]
    pub candidates: Option<usize>,
    /// auto, cpu, cuda or cuda:N.
    #[arg(long, default_value = "auto")]
    pub device: DeviceSpec,
    /// libtorch CPU threads.
    #[command(flatten)]
    pub threads: super::ThreadsArg,
}

/// The G1's joint map, relative to the crate root.
pub const G1_MAP: &str = "urdf/g1.yaml";
/// The G1 trajectories' rate, Hz.
pub const G1_RATE_HZ: f64 = 50.0;

/// The default model shipped in the repository (`models/README.md`).
pub fn default_model_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("models/default")
}

struct Row {
    name: String,
    text: String,
    frames: usize,
    kind: String,
    gen_s: f64,
    metrics: PhysicalMetrics,
    ground_pen_max_m: f32,
    foot_foot_max_m: f32,
    self_frames: usize,
    agreement: f64,
    fk_mean_m: f64,
    /// Whether motion_node's default physics gate ([`Gate::DEFAULT`]) passes it.
    gate_passed: bool,
    /// Which candidate this is (1-based) and how many were sampled.
    candidate: (usize, usize),
    g1: G1Row,
}

/// The G1's numbers of one motion.
struct G1Row {
    ik_mean_m: f64,
    limits: LimitReport,
    ground_pen_frames: usize,
    self_frames: usize,
    /// Share of contact frames with the ZMP within 2 cm of the support: the kinematic retarget,
    /// then the balance-filtered trajectory the demo writes.
    zmp_balanced: [f64; 2],
    /// The dynamics check's verdict on the written trajectory, and its largest torque / effort.
    feasible: bool,
    max_effort_ratio: f64,
}

/// Runs the demo.
// Over 120 lines: the demo's script (prompts, candidates, gate, G1 retarget, files, summary)
// in the order it prints; the decisions it makes are the pipeline's (`Gate`, `CandidateChoice`).
pub fn run(args: Args) -> anyhow::Result<()> {
    anyhow::ensure!(
        args.seconds > 0.0 && args.seconds <= 9.8,
        "--seconds must be in (0, 9.8], got {}",
        args.seconds
    );
    let t_start = Instant::now();
    args.threads.apply();
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let prompts: Vec<(String, Option<Family>)> = if args.prompts.is_empty() {
        DEFAULT_PROMPTS
            .iter()
            .map(|(t, f)| (t.to_string(), Some(*f)))
            .collect()
    } else {
        args.prompts.iter().map(|t| (t.clone(), None)).collect()
    };
    anyhow::ensure!(
        prompts.iter().all(|p| !p.0.trim().is_empty()),
        "empty --prompt"
    );
    let fps = T2M.fps as f64;
    let frames = ((args.seconds * fps).round() as usize).max(1);

    let model_dir = args
        .checkpoint
        .clone()
        .or_else(|| Some(default_model_dir()).filter(|d| d.join("model.safetensors").exists()));
    let (source, motions) = match model_dir.filter(|_| !args.procedural) {
        Some(dir) => {
            let device = args.device.resolve()?;
            let ck = Checkpoint::load(&dir, device)?;
            let guidance = ck.guidance(args.guidance);
            anyhow::ensure!(guidance.is_finite(), "--guidance must be a finite number");
            anyhow::ensure!(args.steps != Some(0), "--steps must be at least 1");
            let steps = ck.sampling_steps(args.steps);
            let method = ck.sampling_method(args.sampler);
            let n = args.candidates.unwrap_or(DEFAULT_NUM_CANDIDATES);
            anyhow::ensure!(
                (1..=64).contains(&n),
                "--candidates must be in 1..=64, got {n}"
            );
            let mut out = Vec::new();
            let bar = indicatif::ProgressBar::new(prompts.len() as u64).with_message("generating");
            for (i, (text, _)) in prompts.iter().enumerate() {
                let t0 = Instant::now();
                // One batch of `n`, as `pipeline::mdm::MdmSource::generate_batch` samples a goal.
                let cands = ck.sample_joints_with(
                    method,
                    &vec![text.as_str(); n],
                    &vec![frames; n],
                    args.seed + i as u64,
                    steps,
                    guidance,
                )?;
                out.push((text.clone(), cands, t0.elapsed().as_secs_f64()));
                bar.inc(1);
            }
            bar.finish_and_clear();
            (
                format!(
                    "model {} (guidance {guidance}, {method} sampler, {steps} steps, {n} candidates per prompt)",
                    dir.display(),
                ),
                out,
            )
        }
        None => {
            eprintln!(
                "demo: no model (none at models/default and no --checkpoint DIR, or --procedural): motions come from the \
                 procedural corpus generator, one per prompt's family"
            );
            let mut out = Vec::new();
            for (i, (text, fam)) in prompts.iter().enumerate() {
                let fam = fam.with_context(|| {
                    format!(
                        "prompt {text:?}: without a model only the default prompts have a family"
                    )
                })?;
                let t0 = Instant::now();
                let mut rng = rand::rngs::StdRng::seed_from_u64(args.seed + i as u64);
                let m = generate_family(fam, &mut rng);
                // The generator's own caption says what this motion does (side, speed, direction).
                let caption = m
                    .captions
                    .first()
                    .map(|c| c.text.clone())
                    .unwrap_or_else(|| text.clone());
                out.push((
                    format!("[{}] {caption}", fam.name()),
                    vec![m.joints],
                    t0.elapsed().as_secs_f64(),
                ));
            }
            (
                "procedural generator (src/synth), no model".to_string(),
                out,
            )
        }
    };

    let humanoid = Humanoid::t2m();
    let mut scene = GroundScene::new(GroundParams::default());
    let g1 = Target::load(
        None,
        Some(&Path::new(env!("CARGO_MANIFEST_DIR")).join(G1_MAP)),
    )
    .and_then(BalanceFilter::new)
    .with_context(|| format!("loading the G1 ({G1_MAP})"))?;
    let mut g1_scene = GroundScene::new(GroundParams::default());
    let gate = Gate::DEFAULT;
    let mut rows = Vec::new();
    let mut chosen = Vec::new();
    let bar = indicatif::ProgressBar::new(motions.len() as u64)
        .with_message("checking, retargeting, rendering");
    for (i, (text, cands, gen_s)) in motions.iter().enumerate() {
        let name = format!("{:02}_{}", i, slug(text));
        let path = |ext: &str| args.out.join(format!("{name}{ext}"));
        let pick = pick_candidate(cands, &humanoid, &mut scene, &gate, fps)
            .with_context(|| format!("checking {name}"))?;
        let (metrics, report) = (pick.metrics, pick.report);
        let joints = &cands[pick.index];
        write_npy(path(".npy"), &joints.clone().into_dyn())?;
        write_atomic(
            path(".physics.json"),
            serde_json::to_string_pretty(&serde_json::json!({
                "text": text, "source": source, "metrics": metrics, "rapier": report,
            }))?
            .as_bytes(),
        )?;
        let traj = retarget(&humanoid, joints.view(), fps)
            .with_context(|| format!("retargeting {name}"))?;
        write_atomic(path(".traj.json"), serde_json::to_string(&traj)?.as_bytes())?;
        render_gif(joints.view(), &path(".gif"), &RenderOptions::default())?;
        let g1 = retarget_g1(&g1, &mut g1_scene, joints.view(), fps, &|ext| path(ext))
            .with_context(|| format!("retargeting {name} to the G1"))?;
        rows.push(Row {
            name,
            text: text.clone(),
            frames: joints.shape()[0],
            kind: classify_joints(joints.view(), &T2M)
                .map_or_else(|e| format!("? ({e})"), |c| c.to_string()),
            gen_s: *gen_s,
            metrics,
            ground_pen_max_m: report.ground_penetration_max_m,
            foot_foot_max_m: report.foot_foot_penetration_max_m,
            self_frames: report.self_intersection_frames,
            agreement: report.agreement.overall as f64,
            fk_mean_m: traj.fk_error.mean_m,
            gate_passed: pick.passed,
            candidate: (pick.index + 1, cands.len()),
            g1,
        });
        chosen.push((text.clone(), joints.clone(), *gen_s));
        bar.inc(1);
    }
    bar.finish_and_clear();
    write_results(&args.out, &chosen)?;

    let table = summary(&rows, &source);
    println!("{table}");
    write_atomic(args.out.join("summary.md"), table.as_bytes())?;
    println!("demo: {} motions in {:.1} s -> {}/ (per motion: joints .npy, .traj.json, .physics.json, .gif; the G1's _g1.json, _g1.csv + _g1.csv.json, _g1.pkl (GMR), _g1.npz (the project's), _g1.physics.json, _g1.gif; all: results.npy + results.json in MDM's layout, summary.md)", rows.len(), t_start.elapsed().as_secs_f64(), args.out.display());
    println!(
        "demo: the G1's files are at {} (BeyondMimic); _g1.pkl has fps {G1_RATE_HZ} (GMR)",
        csv_rate_note(G1_RATE_HZ).0
    );
    println!(
        "demo: to serve robots, run the ROS 2 node: `cargo run --release --bin motion_node -- --ros-args --params-file params/motion_node.yaml` \
         and send `ros2 topic pub --once /motion_goal std_msgs/msg/String \"data: 'a person walks forward'\"` (or `reindiffuse goal \"...\" --wait`)"
    );
    Ok(())
}

/// The candidate motion_node publishes, with its checks.
struct Pick {
    index: usize,
    metrics: PhysicalMetrics,
    report: ContactReport,
    passed: bool,
}

/// motion_node's choice among a goal's candidates (the pipeline's [`CandidateChoice`], as
/// `ros::service::MotionService::process_with` makes it): checked in order, the first that passes
/// `gate`, else the one with the highest reward.
fn pick_candidate(
    cands: &[ndarray::Array3<f32>],
    humanoid: &Humanoid,
    scene: &mut GroundScene,
    gate: &Gate,
    fps: f64,
) -> anyhow::Result<Pick> {
    let mut choice = CandidateChoice::default();
    for (index, joints) in cands.iter().enumerate() {
        let metrics = physical_metrics(joints.view(), &T2M);
        let report = scene.check_joints(humanoid, joints.view(), fps)?;
        let check = CheckReport::from_checks(&metrics, &report);
        let passed = gate.passes(&check);
        let pick = Pick {
            index,
            metrics,
            report,
            passed,
        };
        if choice.offer(pick, check.reward, passed) {
            break;
        }
    }
    choice.into_chosen().map(|c| c.0).context("no candidate")
}

/// Retargets one motion onto the G1 at [`G1_RATE_HZ`] through the balance filter (as the node
/// publishes it), checks it in the rapier scene on the G1's own collision geometry and with its
/// dynamics, and writes `_g1.json` (the [`crate::robot::Trajectory`]), `_g1.csv` (BeyondMimic,
/// headerless, with its sidecar `_g1.csv.json`), `_g1.pkl` (GMR's pickle), `_g1.npz` (the
/// project's NPZ), `_g1.physics.json` (the [`ContactReport`]) and `_g1.gif` (every link).
fn retarget_g1(
    filter: &BalanceFilter,
    scene: &mut GroundScene,
    joints: ndarray::ArrayView3<f32>,
    fps: f64,
    path: &dyn Fn(&str) -> PathBuf,
) -> anyhow::Result<G1Row> {
    let g1 = filter.target();
    let Target::Mapped(map) = g1 else {
        anyhow::bail!("{G1_MAP} is not a joint map");
    };
    let (traj, balance) = filter.retarget(joints, fps, G1_RATE_HZ, &BalanceParams::default())?;
    let dynamics = balance
        .dynamics
        .as_ref()
        .context("the balance filter reports the dynamics check")?;
    write_atomic(path("_g1.json"), serde_json::to_string(&traj)?.as_bytes())?;
    // BeyondMimic's headerless CSV (+ its `.csv.json` sidecar with the rate), GMR's pickle, the
    // project's NPZ.
    write_csv(&traj, &path("_g1.csv"), false)?;
    write_gmr_pickle(&traj, &path("_g1.pkl"))?;
    write_npz(&traj, &path("_g1.npz"))?;
    let report: ContactReport = scene.check_mapped(map, &traj)?;
    write_atomic(
        path("_g1.physics.json"),
        serde_json::to_string_pretty(&report)?.as_bytes(),
    )?;
    // Every 5th frame at 50 Hz: the humanoid GIFs' 10 frames per second.
    let opts = RenderOptions {
        frame_step: 5,
        ..RenderOptions::default()
    };
    let fig = Figure::from_robot(g1.robot(), &traj, "Unitree G1")?;
    render_figure_gif(&fig, &path("_g1.gif"), &opts)?;
    Ok(G1Row {
        ik_mean_m: traj.fk_error.mean_m,
        limits: traj.limits.clone().unwrap_or_default(),
        ground_pen_frames: report.ground_penetration_frames,
        self_frames: report.self_intersection_frames,
        zmp_balanced: [
            balance.before.zmp_balanced_fraction,
            balance.after.zmp_balanced_fraction,
        ],
        feasible: dynamics.feasible(),
        max_effort_ratio: dynamics.summary.max_effort_ratio,
    })
}

/// All motions in the array layout of MDM's `results.npy` (`motion` `[N, J, 3, T]`, padded with
/// zeros past each length, as `sample/generate.py` saves it) plus `results.json` with the rest of
/// that dictionary (`text`, `lengths`, `num_samples`, `num_repetitions`): a pickle-free equivalent
/// that MDM's visualisation and evaluation scripts can be pointed at with two lines of NumPy.
fn write_results(
    out: &Path,
    motions: &[(String, ndarray::Array3<f32>, f64)],
) -> anyhow::Result<()> {
    let t_max = motions.iter().map(|m| m.1.shape()[0]).max().unwrap_or(0);
    let j = T2M.num_joints();
    let mut all = ndarray::Array4::<f32>::zeros((motions.len(), j, 3, t_max));
    for (n, (_, m, _)) in motions.iter().enumerate() {
        // [T, J, 3] -> [J, 3, T]
        all.slice_mut(ndarray::s![n, .., .., ..m.shape()[0]])
            .assign(&m.view().permuted_axes([1, 2, 0]));
    }
    write_npy(out.join("results.npy"), &all.into_dyn())?;
    let meta = serde_json::json!({
        "layout": "results.npy holds MDM's results['motion']: joints [N, J, 3, T], metres, y up, zero past each length",
        "text": motions.iter().map(|m| m.0.clone()).collect::<Vec<_>>(),
        "lengths": motions.iter().map(|m| m.1.shape()[0]).collect::<Vec<_>>(),
        "num_samples": motions.len(),
        "num_repetitions": 1,
        "fps": T2M.fps,
    });
    write_atomic(
        out.join("results.json"),
        serde_json::to_string_pretty(&meta)?.as_bytes(),
    )?;
    Ok(())
}

fn slug(text: &str) -> String {
    let s: String = text
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '_'
            }
        })
        .collect();
    let s = s
        .split('_')
        .filter(|w| !w.is_empty())
        .take(6)
        .collect::<Vec<_>>()
        .join("_");
    if s.is_empty() {
        "motion".into()
    } else {
        s
    }
}

fn summary(rows: &[Row], source: &str) -> String {
    let mut t = String::new();
    let _ = writeln!(t, "Motions from: {source}\n");
    let _ = writeln!(
        t,
        "Robots: the t2m humanoid (urdf/humanoid.urdf, 20 fps) and the Unitree G1 ({G1_MAP}, {G1_RATE_HZ} Hz; \
         IK error of the mapped links, joint velocity / limit, position-limit violations, rapier frames on its \
         collision geometry; balance filter: contact frames with the ZMP within 2 cm of the support before -> \
         after, the dynamics check's verdict and largest torque / effort limit)\n"
    );
    let _ = writeln!(t, "| motion | text | frames | kind (kinematic) | gen (s) | skate ratio | float (m) | penetrate (m) | clip (m) | rapier ground pen. max (m) | foot-foot max (m) | self-int. frames | rapier/joint agreement | FK err (m) | node gate (candidate) | G1 IK err (m) | G1 max vel. ratio | G1 limit viol. | G1 ground pen. frames | G1 self-int. frames | G1 ZMP in support (%) | G1 dynamics (torque/effort) |");
    let _ = writeln!(
        t,
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for r in rows {
        let m = &r.metrics;
        let _ = writeln!(
            t,
            "| {} | {} | {} | {} | {:.2} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {} | {:.2} | {:.4} | {} ({} of {}) | {:.4} | {:.2} | {} | {} | {} | {:.0} -> {:.0} | {} ({:.2}) |",
            r.name, r.text, r.frames, r.kind, r.gen_s, m.skate_ratio, m.float_m, m.penetrate_m, m.clip_m,
            r.ground_pen_max_m, r.foot_foot_max_m, r.self_frames, r.agreement, r.fk_mean_m,
            if r.gate_passed { "pass" } else { "FAIL" }, r.candidate.0, r.candidate.1, r.g1.ik_mean_m, r.g1.limits.max_velocity_ratio, r.g1.limits.position_violations,
            r.g1.ground_pen_frames, r.g1.self_frames, 100.0 * r.g1.zmp_balanced[0], 100.0 * r.g1.zmp_balanced[1],
            if r.g1.feasible { "feasible" } else { "infeasible" }, r.g1.max_effort_ratio
        );
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A corpus walk (it passes the node's default gate) and copies of it sunk into the ground.
    fn walk_and_sunk(depths_m: &[f32]) -> (ndarray::Array3<f32>, Vec<ndarray::Array3<f32>>) {
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        let walk = generate_family(Family::Walk, &mut rng).joints;
        let sunk = depths_m
            .iter()
            .map(|d| {
                let mut j = walk.clone();
                j.slice_mut(ndarray::s![.., .., 1]).mapv_inplace(|y| y - d);
                j
            })
            .collect();
        (walk, sunk)
    }

    #[test]
    fn the_demo_picks_what_the_node_publishes() {
        let humanoid = Humanoid::t2m();
        let mut scene = GroundScene::new(GroundParams::default());
        let gate = Gate::DEFAULT;
        let fps = T2M.fps as f64;
        let (walk, sunk) = walk_and_sunk(&[0.2, 0.1]);
        // Checked in order, it stops at the first that passes.
        let cands = vec![sunk[0].clone(), walk.clone(), walk.clone()];
        let p = pick_candidate(&cands, &humanoid, &mut scene, &gate, fps).unwrap();
        assert!(p.passed);
        assert_eq!(p.index, 1);
        // None passes: the highest reward (the shallower one), reported as failing.
        let p = pick_candidate(&sunk, &humanoid, &mut scene, &gate, fps).unwrap();
        assert!(!p.passed);
        assert_eq!(p.index, 1);
        assert!(p.metrics.penetrate_m > 0.0);
    }
}
