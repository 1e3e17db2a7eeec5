//! The corpus captions MiniLM puts nearest to each prompt (cosine of the L2-normalised
//! embeddings): tells a text-encoder miss from a model miss when a paraphrase goes wrong.
//! `cargo run --release --example nearest_captions -- CORPUS "prompt" ...`
use reindiffuse::motion::dataset::read_captions;
use reindiffuse::text::load_encoder;
use std::collections::BTreeSet;

const SHOWN: i64 = 10;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    anyhow::ensure!(args.len() >= 3, "usage: nearest_captions CORPUS PROMPT...");
    let dir = std::path::Path::new(&args[1]);
    let mut caps = BTreeSet::new();
    for e in std::fs::read_dir(dir.join("texts"))? {
        caps.extend(read_captions(&e?.path())?.into_iter().map(|c| c.text));
    }
    let caps: Vec<String> = caps.into_iter().collect();
    let enc = load_encoder("minilm", tch::Device::Cpu)?;
    let chunks = caps
        .chunks(256)
        .map(|ch| enc.encode(&ch.iter().map(String::as_str).collect::<Vec<_>>()))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let all = tch::Tensor::cat(&chunks, 0);
    for p in &args[2..] {
        let q = enc.encode(&[p.as_str()])?;
        let (v, i) = all.matmul(&q.transpose(0, 1)).squeeze_dim(1).topk(
            SHOWN.min(caps.len() as i64),
            0,
            true,
            true,
        );
        println!("== {p}");
        for k in 0..v.size()[0] {
            println!(
                "  {:.3} {}",
                v.double_value(&[k]),
                caps[i.int64_value(&[k]) as usize]
            );
        }
    }
    Ok(())
}
