//! `reindiffuse generate`: text -> motion with a pretrained checkpoint.
use crate::device::DeviceSpec;
use crate::eval::coverage::{CaptionIndex, Coverage};
use crate::eval::kinematic::{classify, kinematic_features};
use crate::model::Checkpoint;
use crate::motion::{io::write_npy, padding::MAX_FRAMES, recover::recover_from_ric};
use anyhow::Context;
use std::path::{Path, PathBuf};

/// Arguments of `reindiffuse generate`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Checkpoint folder (model.safetensors, config.json, Mean.npy, Std.npy).
    #[arg(long)]
    pub checkpoint: PathBuf,
    /// What the motion should show.
    #[arg(long)]
    pub text: String,
    /// Duration in seconds, in (0, 9.8] (HumanML3D's 196 frames at 20 fps).
    #[arg(long, default_value_t = 4.0)]
    pub seconds: f64,
    /// Number of motions to sample for the text.
    #[arg(long, default_value_t = 3)]
    pub num: usize,
    /// Seed of the sampling noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Denoising steps (the trained schedule respaced) [default: the checkpoint's
    /// `sample_steps`, 50 when its config.json has none].
    #[arg(long)]
    pub steps: Option<usize>,
    /// ancestral, ddim or dpmpp2m [default: the checkpoint's `sampler`, ancestral when its
    /// config.json has none].
    #[arg(long)]
    pub sampler: Option<crate::diffusion::Sampler>,
    /// Classifier-free guidance scale [default: the checkpoint's `guidance_param`, 2.5 when its
    /// config.json has none].
    #[arg(long)]
    pub guidance: Option<f64>,
    /// Output joints `[N, T, 22, 3]` (.npy); features go to `OUT.features.npy`, metadata to
    /// `OUT.json` (with the prompt's `coverage` when the checkpoint has a caption index).
    #[arg(short, long)]
    pub output: PathBuf,
    /// auto, cpu, cuda or cuda:N.
    #[arg(long, default_value = "auto")]
    pub device: DeviceSpec,
    /// libtorch CPU threads.
    #[command(flatten)]
    pub threads: super::ThreadsArg,
}

/// Checks the arguments before anything is loaded.
pub fn validate(args: &Args) -> anyhow::Result<()> {
    anyhow::ensure!(
        !args.text.trim().is_empty(),
        "--text is empty: say what the motion should show"
    );
    let max_s = MAX_FRAMES as f64 / crate::motion::skeleton::T2M_FPS as f64;
    anyhow::ensure!(
        args.seconds.is_finite() && args.seconds > 0.0 && args.seconds <= max_s + 1e-9,
        "--seconds {} is outside (0, {max_s}]",
        args.seconds
    );
    anyhow::ensure!(args.steps != Some(0), "--steps must be at least 1");
    anyhow::ensure!(args.num > 0, "--num must be at least 1");
    anyhow::ensure!(
        args.guidance.is_none_or(f64::is_finite),
        "--guidance must be a finite number"
    );
    Ok(())
}

fn sibling(out: &Path, suffix: &str) -> PathBuf {
    let stem = out
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "motion".into());
    out.with_file_name(format!("{stem}{suffix}"))
}

/// The prompt's coverage (`eval::coverage`) when the checkpoint ships a caption index: the
/// nearest training captions and whether the classifier finds the family they name in the
/// samples; an uncovered prompt is served with a warning saying why.
fn coverage_of(
    args: &Args,
    ck: &Checkpoint,
    joints: &tch::Tensor,
    len: usize,
) -> anyhow::Result<Option<Coverage>> {
    let Some(index) = CaptionIndex::load_beside(&args.checkpoint)? else {
        return Ok(None);
    };
    let mut classes = Vec::with_capacity(args.num);
    for i in 0..args.num as i64 {
        let j = joints
            .get(i)
            .narrow(0, 0, len as i64)
            .to_device(tch::Device::Cpu)
            .to_kind(tch::Kind::Float)
            .contiguous();
        let v: Vec<f32> = Vec::try_from(j.flatten(0, -1))?;
        let j = ndarray::Array3::from_shape_vec((len, ck.skeleton.num_joints(), 3), v)?;
        classes.push(classify(&kinematic_features(j.view(), ck.skeleton)?));
    }
    let c = index
        .prompt_coverage(&ck.text, &args.text)?
        .with_motions(&classes);
    if !c.covered {
        eprintln!("generate: warning: {:?} {}", args.text, c.reason);
    }
    Ok(Some(c))
}

/// Runs the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    validate(&args)?;
    args.threads.apply();
    let device = args.device.resolve()?;
    let ck = Checkpoint::load(&args.checkpoint, device)?;
    let fps = ck.skeleton.fps as f64;
    anyhow::ensure!(
        args.seconds * fps <= MAX_FRAMES as f64 + 1e-6,
        "--seconds {} exceeds {} frames at {fps} fps",
        args.seconds,
        MAX_FRAMES
    );
    let len = ((args.seconds * fps).round() as usize).clamp(1, MAX_FRAMES);
    let texts: Vec<&str> = vec![args.text.as_str(); args.num];
    let lengths = vec![len; args.num];
    let guidance = ck.guidance(args.guidance);
    let steps = ck.sampling_steps(args.steps);
    let method = ck.sampling_method(args.sampler);
    let bar = indicatif::ProgressBar::new(steps as u64).with_message("denoising");
    let feats = ck.sampler_with(method).sample_with_progress(
        &texts,
        &lengths,
        args.seed,
        steps,
        guidance,
        |i| bar.set_position(i as u64),
    )?;
    bar.finish_and_clear();
    let feats = ck
        .normalizer
        .denormalize(&feats.to_device(tch::Device::Cpu));
    let joints = tch::no_grad(|| recover_from_ric(&feats, ck.skeleton));
    let coverage = coverage_of(&args, &ck, &joints, len)?;
    let to_nd = |t: &tch::Tensor| -> anyhow::Result<ndarray::ArrayD<f32>> {
        let t = t.to_kind(tch::Kind::Float).contiguous();
        let shape: Vec<usize> = t.size().iter().map(|&d| d as usize).collect();
        let v: Vec<f32> = Vec::try_from(t.flatten(0, -1))?;
        Ok(ndarray::ArrayD::from_shape_vec(shape, v)?)
    };
    if let Some(parent) = args.output.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent)
            .with_context(|| format!("creating {}", parent.display()))?;
    }
    write_npy(&args.output, &to_nd(&joints)?)?;
    let fpath = sibling(&args.output, ".features.npy");
    write_npy(&fpath, &to_nd(&feats)?)?;
    let meta = serde_json::json!({
        "texts": texts,
        "lengths": lengths,
        "fps": fps,
        "seed": args.seed,
        "steps": steps,
        "sampler": method,
        "guidance": guidance,
        "checkpoint": args.checkpoint.display().to_string(),
        "joints": args.output.display().to_string(),
        "features": fpath.display().to_string(),
        "coverage": coverage,
    });
    let jpath = sibling(&args.output, ".json");
    let tmp = jpath.with_extension("json.tmp");
    std::fs::write(&tmp, serde_json::to_string_pretty(&meta)?)
        .with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, &jpath)?;
    eprintln!(
        "generate: {} motion(s) of {len} frames -> {}",
        args.num,
        args.output.display()
    );
    Ok(())
}
