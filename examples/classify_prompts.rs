//! Generates TRIES motions per prompt (one batch, seed 7, 4 s, as tests/default_model.rs does)
//! and prints their kinematic class and features. Guidance: `$G`, else the model's own.
//! `cargo run --release --example classify_prompts -- CKPT TRIES "prompt" ...`
use reindiffuse::eval::kinematic::{classify, kinematic_features};
use reindiffuse::model::Checkpoint;

fn main() -> anyhow::Result<()> {
    let a: Vec<String> = std::env::args().collect();
    anyhow::ensure!(a.len() >= 4, "usage: classify_prompts CKPT TRIES PROMPT...");
    tch::set_num_threads(1);
    let ck = Checkpoint::load(&a[1], tch::Device::Cpu)?;
    let tries: usize = a[2].parse()?;
    let guidance = ck.guidance(std::env::var("G").ok().map(|g| g.parse()).transpose()?);
    let prompts = &a[3..];
    let texts: Vec<&str> = prompts.iter().flat_map(|p| std::iter::repeat_n(p.as_str(), tries)).collect();
    let frames = (4.0 * ck.skeleton.fps).round() as usize;
    let joints = ck.sample_joints(&texts, &vec![frames; texts.len()], 7, 50, guidance)?;
    println!("guidance {guidance}");
    for (k, p) in prompts.iter().enumerate() {
        let f = joints[k * tries..(k + 1) * tries]
            .iter()
            .map(|j| kinematic_features(j.view(), ck.skeleton))
            .collect::<anyhow::Result<Vec<_>>>()?;
        let c: Vec<String> = f.iter().map(|x| classify(x).to_string()).collect();
        println!("{p:?}: {c:?}");
        for x in &f {
            println!("    {x:?}");
        }
    }
    Ok(())
}
