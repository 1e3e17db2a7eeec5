//! A goal's candidates one after another (B = 1 each, what motion_node did) against one batch
//! (what `MdmSource::generate_batch` does now): wall time of sampling N candidates of a 4 s
//! motion, median of REPS. `cargo run --release --example bench_candidates -- [CKPT] [N] [REPS]`
//! (defaults models/default, 3, 5; 1 libtorch thread like the node's default `cpu_threads`).
use reindiffuse::model::Checkpoint;
use std::time::Instant;

fn main() -> anyhow::Result<()> {
    let a: Vec<String> = std::env::args().collect();
    let dir = a.get(1).map(String::as_str).unwrap_or("models/default");
    let n: usize = a.get(2).map(|s| s.parse()).transpose()?.unwrap_or(3);
    let reps: usize = a.get(3).map(|s| s.parse()).transpose()?.unwrap_or(5);
    tch::set_num_threads(1);
    let ck = Checkpoint::load(dir, tch::Device::Cpu)?;
    let (text, frames, g) = ("a person walks forward", 80, ck.guidance(None));
    let sampler = ck.sampler();
    let _ = sampler.sample(&[text], &[frames], 0, 50, g)?; // warm-up (and the text cache)
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (mut one_by_one, mut batched) = (Vec::new(), Vec::new());
    for r in 0..reps {
        let t = Instant::now();
        for k in 0..n {
            let _ = sampler.sample(&[text], &[frames], (r * n + k) as u64, 50, g)?;
        }
        one_by_one.push(t.elapsed().as_secs_f64());
        let t = Instant::now();
        let _ = sampler.sample(&vec![text; n], &vec![frames; n], r as u64, 50, g)?;
        batched.push(t.elapsed().as_secs_f64());
    }
    let (s, b) = (median(one_by_one), median(batched));
    println!("{n} candidates, 4 s, 50 steps, guidance {g}: one after another {s:.3} s, one batch {b:.3} s ({:.2}x)", s / b);
    Ok(())
}
