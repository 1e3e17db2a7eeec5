//! Generates TRIES motions per prompt (one batch, seed 7, 4 s, as tests/default_model.rs does)
//! and prints their kinematic class and features. Guidance: `$G`, else the model's own; length:
//! `$SECONDS` (default 4).
//! `cargo run --release --example classify_prompts -- CKPT TRIES "prompt" ...`, or with a
//! `prompt<TAB>family[<TAB>check]` file (tests/data/heldout_sides.tsv, paraphrases.tsv,
//! heldout_added.tsv for a default retrained on the added families) in place of the prompts:
//! then each motion is judged (`eval::kinematic::Expectation`) and the right ones counted.
//! `VERBOSE=1` prints each motion's features too.
use reindiffuse::eval::kinematic::{classify, kinematic_features, read_prompt_list, Expectation};
use reindiffuse::model::Checkpoint;

fn main() -> anyhow::Result<()> {
    let a: Vec<String> = std::env::args().collect();
    anyhow::ensure!(
        a.len() >= 4,
        "usage: classify_prompts CKPT TRIES (PROMPT... | FILE.tsv)"
    );
    tch::set_num_threads(1);
    let ck = Checkpoint::load(&a[1], tch::Device::Cpu)?;
    let tries: usize = a[2].parse()?;
    let guidance = ck.guidance(std::env::var("G").ok().map(|g| g.parse()).transpose()?);
    let prompts: Vec<(String, Option<Expectation>)> = if a.len() == 4 && a[3].ends_with(".tsv") {
        read_prompt_list(&a[3])?
            .into_iter()
            .map(|(p, e)| (p, Some(e)))
            .collect()
    } else {
        a[3..].iter().map(|p| (p.clone(), None)).collect()
    };
    let texts: Vec<&str> = prompts
        .iter()
        .flat_map(|(p, _)| std::iter::repeat_n(p.as_str(), tries))
        .collect();
    let seconds: f32 = std::env::var("SECONDS").map_or(Ok(4.0), |s| s.parse())?;
    let frames = (seconds * ck.skeleton.fps).round() as usize;
    let joints = ck.sample_joints(&texts, &vec![frames; texts.len()], 7, 50, guidance)?;
    println!("guidance {guidance}");
    let mut right = 0;
    for (k, (p, want)) in prompts.iter().enumerate() {
        let f = joints[k * tries..(k + 1) * tries]
            .iter()
            .map(|j| kinematic_features(j.view(), ck.skeleton))
            .collect::<anyhow::Result<Vec<_>>>()?;
        let c: Vec<String> = f
            .iter()
            .map(|x| {
                let c = classify(x);
                let ok = want.as_ref().map(|w| w.is_met(c, x));
                right += usize::from(ok == Some(true));
                format!(
                    "{}{c} turn {:.0} deg, fwd {:.2} m, left {:.2} m",
                    match ok {
                        Some(true) => "ok ",
                        Some(false) => "NO ",
                        None => "",
                    },
                    x.heading_change_rad.to_degrees(),
                    x.forward_m,
                    x.leftward_m
                )
            })
            .collect();
        println!("{p:?}: {c:?}");
        if std::env::var_os("VERBOSE").is_some() {
            for x in &f {
                println!("    {x:?}");
            }
        }
    }
    if prompts.iter().any(|(_, w)| w.is_some()) {
        println!("right: {right} of {}", prompts.len() * tries);
    }
    Ok(())
}
