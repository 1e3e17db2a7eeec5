//! `reindiffuse caption-index`: the training captions' embeddings beside a checkpoint, for the
//! prompt coverage score (`eval::coverage`).
use crate::eval::coverage::{sentence_embedding, CaptionIndex};
use crate::model::Checkpoint;
use crate::motion::dataset::read_captions;
use crate::synth::corpus::Manifest;
use crate::synth::Family;
use anyhow::Context;
use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;

/// Captions encoded per text-encoder call.
const CHUNK: usize = 256;

/// Arguments of `reindiffuse caption-index`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The corpus the checkpoint was trained on (a `reindiffuse synth` folder with manifest.json;
    /// models/README.md "Data" regenerates the default's).
    #[arg(long)]
    pub corpus: PathBuf,
    /// The split whose captions are indexed (`train`: what the model learned).
    #[arg(long, default_value = "train")]
    pub split: String,
    /// Checkpoint folder: its text encoder embeds the captions, and the index is written there
    /// (`captions.json`, `captions.npy`).
    #[arg(long)]
    pub checkpoint: PathBuf,
    /// libtorch CPU threads.
    #[command(flatten)]
    pub threads: super::ThreadsArg,
}

/// Runs the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    args.threads.apply();
    let mpath = args.corpus.join("manifest.json");
    let manifest: Manifest = serde_json::from_str(
        &std::fs::read_to_string(&mpath).with_context(|| format!("reading {}", mpath.display()))?,
    )
    .with_context(|| format!("parsing {}", mpath.display()))?;
    let split = args.corpus.join(format!("{}.txt", args.split));
    let names = std::fs::read_to_string(&split)
        .with_context(|| format!("reading the split {}", split.display()))?;
    // One row per distinct caption (as the model reads it, case kept), its motion's family.
    let mut captions: BTreeMap<String, String> = BTreeMap::new();
    for name in names.lines().map(str::trim).filter(|n| !n.is_empty()) {
        let family = manifest
            .families
            .get(name)
            .with_context(|| format!("{}: no family for motion {name}", mpath.display()))?;
        let tpath = args.corpus.join("texts").join(format!("{name}.txt"));
        for c in read_captions(&tpath)? {
            captions.entry(c.text).or_insert_with(|| family.clone());
        }
    }
    anyhow::ensure!(!captions.is_empty(), "{}: no captions", split.display());
    let ck = Checkpoint::load(&args.checkpoint, tch::Device::Cpu)?;
    let encoder = ck.model.config().text_encoder.clone();
    let rows: Vec<(String, String)> = captions.into_iter().collect();
    let bar = indicatif::ProgressBar::new(rows.len() as u64).with_message("embedding captions");
    let mut emb = Vec::with_capacity(rows.len());
    for chunk in rows.chunks(CHUNK) {
        let texts: Vec<&str> = chunk.iter().map(|(t, _)| t.as_str()).collect();
        let e = crate::text::TextEncoder::encode(&ck.text, &texts)?;
        let e = tensor_to_array2(&e)?;
        emb.push(sentence_embedding(&encoder, e.view())?);
        ck.text.clear();
        bar.inc(chunk.len() as u64);
    }
    bar.finish_and_clear();
    let views: Vec<_> = emb.iter().map(|a| a.view()).collect();
    let all = ndarray::concatenate(ndarray::Axis(0), &views)?;
    let used: BTreeSet<&str> = rows.iter().map(|(_, f)| f.as_str()).collect();
    let kinematic = Family::EXTENDED
        .iter()
        .filter(|f| used.contains(f.name()) && !f.kinematic_classes().is_empty())
        .map(|f| {
            (
                f.name().to_string(),
                f.kinematic_classes()
                    .iter()
                    .map(|c| c.to_string())
                    .collect(),
            )
        })
        .collect();
    // The corpus by what makes it (not the folder it happens to be in): `synth --seed S` with
    // its count and paraphrases, the split.
    let source = format!(
        "synth --seed {} ({} motions, generator {}, {} paraphrase(s) per caption), {} split",
        manifest.seed, manifest.count, manifest.generator, manifest.paraphrases, args.split
    );
    let n = rows.len();
    let index = CaptionIndex::build(&encoder, &source, rows, all.view(), kinematic)?;
    index.save(&args.checkpoint)?;
    eprintln!(
        "caption-index: {n} captions of {source} -> {}/captions.{{json,npy}}",
        args.checkpoint.display()
    );
    Ok(())
}

/// A `[B, D]` float tensor as an ndarray on the CPU.
pub fn tensor_to_array2(t: &tch::Tensor) -> anyhow::Result<ndarray::Array2<f32>> {
    let t = t
        .to_device(tch::Device::Cpu)
        .to_kind(tch::Kind::Float)
        .contiguous();
    let (b, d) = t.size2()?;
    let v: Vec<f32> = Vec::try_from(t.flatten(0, -1))?;
    Ok(ndarray::Array2::from_shape_vec(
        (b as usize, d as usize),
        v,
    )?)
}
