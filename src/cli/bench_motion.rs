//! `reindiffuse bench-motion`: times features -> joints (`recover_from_ric`, tch) and the four
//! physical metrics for a batch (default 32 x 196 frames) against NumPy/SciPy implementations of
//! the same formulas (`tools/bench_motion_numpy.py`, run on the same batch in the same run).
//! Results: `docs/benchmarks-motion.md`. Build with `--release` for meaningful numbers.
use crate::device::DeviceSpec;
use crate::eval::physical::{physical_metrics, PhysicalMetrics};
use crate::motion::recover::{recover_from_ric, recover_from_ric_array};
use crate::motion::{io::read_npy, io::write_npy, skeleton::T2M};
use anyhow::{ensure, Context, Result};
use ndarray::{Array4, ArrayD, Axis, Ix2, Ix3};
use std::path::PathBuf;
use std::time::Instant;
use tch::{Kind, Tensor};

const NUMPY_SCRIPT: &str = include_str!("../../tools/bench_motion_numpy.py");
const DEFAULT_FEATURES: &str = "../shared/reference/humanml3d/new_joint_vecs/012314.npy";

/// Arguments of `reindiffuse bench-motion`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// t2m features [T, 263] tiled (cyclically, shifted per batch row) into the batch; default
    /// the shared HumanML3D sample, else seeded random features.
    #[arg(long)]
    pub features: Option<PathBuf>,
    /// Motions per batch.
    #[arg(long, default_value_t = 32)]
    pub batch: usize,
    /// Frames per motion.
    #[arg(long, default_value_t = 196)]
    pub frames: usize,
    /// Timed repetitions (the median is reported).
    #[arg(long, default_value_t = 30)]
    pub iters: usize,
    /// Python with numpy and scipy for the side-by-side run; empty to skip it.
    #[arg(long, default_value = "python3")]
    pub python: String,
    /// Where recover_from_ric runs (the metrics run on the CPU).
    #[arg(long, default_value = "cpu")]
    pub device: DeviceSpec,
}

fn median_s<T>(iters: usize, mut f: impl FnMut() -> T) -> (f64, T) {
    let mut out = f(); // warm-up
    let mut times: Vec<f64> = (0..iters)
        .map(|_| {
            let t0 = Instant::now();
            out = f();
            t0.elapsed().as_secs_f64()
        })
        .collect();
    times.sort_by(f64::total_cmp);
    (times[times.len() / 2], out)
}

/// Runs the subcommand.
// Over 120 lines: a benchmark script timing each stage on the same inputs, printed as one
// table.
pub fn run(args: Args) -> Result<()> {
    ensure!(
        args.batch > 0 && args.frames > 1 && args.iters > 0,
        "batch, frames and iters must be positive"
    );
    let device = args.device.resolve()?;
    let source = args.features.clone().or_else(|| {
        let p = PathBuf::from(DEFAULT_FEATURES);
        p.exists().then_some(p)
    });
    let (b, t, f) = (
        args.batch as i64,
        args.frames as i64,
        T2M.feature_dim() as i64,
    );
    let batch = match &source {
        Some(p) => {
            let src = read_npy(p)?
                .into_dimensionality::<Ix2>()
                .with_context(|| format!("{}: expected [T, 263]", p.display()))?;
            ensure!(
                src.ncols() == f as usize && src.nrows() > 0,
                "{}: expected t2m features [T, 263]",
                p.display()
            );
            let n = src.nrows();
            ArrayD::from_shape_fn(
                ndarray::IxDyn(&[b as usize, t as usize, f as usize]),
                |ix| src[[(ix[0] + ix[1]) % n, ix[2]]],
            )
        }
        None => {
            tch::manual_seed(0);
            let x = Tensor::randn([b, t, f], (Kind::Float, tch::Device::Cpu)) * 0.05;
            (&x).try_into()?
        }
    };
    let source_name = source
        .as_ref()
        .map_or("seeded random features".into(), |p| p.display().to_string());
    println!(
        "batch {b} x {t} frames of {source_name}; {} iterations, median",
        args.iters
    );
    println!(
        "tch {} threads, recover on {}",
        tch::get_num_threads(),
        crate::device::describe(device)
    );

    let feats = Tensor::try_from(&batch)?.to_device(device);
    let (tch_s, _) = median_s(args.iters, || {
        let j = tch::no_grad(|| recover_from_ric(&feats, &T2M)).to_device(tch::Device::Cpu);
        let j: ArrayD<f32> = (&j).try_into().expect("joints to ndarray");
        j
    });
    let batch3 = batch.view().into_dimensionality::<Ix3>()?;
    let (rec_s, joints) = median_s(args.iters, || {
        let mut out = Array4::<f32>::zeros((b as usize, t as usize, T2M.num_joints(), 3));
        for (m, mut o) in batch3.axis_iter(Axis(0)).zip(out.axis_iter_mut(Axis(0))) {
            o.assign(&recover_from_ric_array(m, &T2M));
        }
        out
    });
    let (met_s, metrics) = median_s(args.iters, || {
        joints
            .axis_iter(Axis(0))
            .map(|m| physical_metrics(m, &T2M))
            .collect::<Vec<_>>()
    });
    let ours = PhysicalMetrics::mean(&metrics);

    println!(
        "{:<34} {:>12} {:>12} {:>9}",
        "step", "ours (ms)", "numpy (ms)", "speed-up"
    );
    let numpy = if args.python.is_empty() {
        None
    } else {
        run_numpy(&args.python, &batch, args.iters)?
    };
    let cell = |ours: f64, key: &str| match &numpy {
        Some(v) => {
            let np = v[key].as_f64().unwrap_or(f64::NAN);
            format!(
                "{:>12.3} {:>12.3} {:>8.1}x",
                ours * 1e3,
                np * 1e3,
                np / ours
            )
        }
        None => format!("{:>12.3} {:>12} {:>9}", ours * 1e3, "-", "-"),
    };
    println!(
        "{:<34} {}",
        "features -> joints, fused loop",
        cell(rec_s, "recover_s")
    );
    println!(
        "{:<34} {}",
        "features -> joints, tch tensors",
        cell(tch_s, "recover_s")
    );
    println!(
        "{:<34} {}",
        "four physical metrics",
        cell(met_s, "metrics_s")
    );
    if let Some(v) = &numpy {
        let total_np = v["recover_s"].as_f64().unwrap_or(f64::NAN)
            + v["metrics_s"].as_f64().unwrap_or(f64::NAN);
        let total = rec_s + met_s;
        println!(
            "{:<34} {:>12.3} {:>12.3} {:>8.1}x",
            "total (fused + metrics)",
            total * 1e3,
            total_np * 1e3,
            total_np / total
        );
        // Same formulas, same numbers: a cross-check that both sides computed the same thing.
        let m = &v["mean"];
        let diff = [
            (ours.skate_ratio, "skate_ratio"),
            (ours.float_m, "float_m"),
            (ours.penetrate_m, "penetrate_m"),
            (ours.clip_m, "clip_m"),
        ]
        .iter()
        .map(|(o, k)| (o - m[k].as_f64().unwrap_or(f64::NAN)).abs())
        .fold(0.0, f64::max);
        println!(
            "mean metrics: ours {ours:?}; max |ours - numpy| = {diff:.2e} (numpy {})",
            v["numpy"]
        );
    }
    Ok(())
}

/// Runs the NumPy script on the same batch; `None` (with a note) when Python is not usable.
fn run_numpy(python: &str, batch: &ArrayD<f32>, iters: usize) -> Result<Option<serde_json::Value>> {
    let dir = tempfile::tempdir()?;
    let (script, data) = (
        dir.path().join("bench_motion_numpy.py"),
        dir.path().join("batch.npy"),
    );
    std::fs::write(&script, NUMPY_SCRIPT)?;
    write_npy(&data, batch)?;
    let out = std::process::Command::new(python)
        .arg(&script)
        .arg(&data)
        .arg(iters.to_string())
        .output();
    match out {
        Ok(o) if o.status.success() => Ok(Some(
            serde_json::from_slice(&o.stdout).context("numpy script output")?,
        )),
        Ok(o) => {
            eprintln!(
                "note: numpy side failed: {}",
                String::from_utf8_lossy(&o.stderr).trim()
            );
            Ok(None)
        }
        Err(e) => {
            eprintln!("note: cannot run {python}: {e}");
            Ok(None)
        }
    }
}
