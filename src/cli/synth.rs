//! `reindiffuse synth`: write a procedural text-annotated motion corpus in HumanML3D layout.
use crate::synth::corpus::{parse_families, write_corpus, CorpusOptions, HoldOut, HoldOutMatch};
use anyhow::Result;
use std::path::PathBuf;

/// Generate a procedural motion corpus (HumanML3D layout).
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Output directory (must be absent or empty unless --force).
    #[arg(long)]
    pub out: PathBuf,
    /// Number of motions.
    #[arg(long, default_value_t = 1000)]
    pub count: usize,
    /// Corpus seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Comma-separated families, or `default` (the 19 of the shipped default's corpus, also what
    /// no --families gives) or `extended` (those and the 13 robot users asked for: the retrained
    /// default's corpus, scripts/train-default-model.sh FAMILIES=extended).
    #[arg(long)]
    pub families: Option<String>,
    /// Replace an existing non-empty output directory.
    #[arg(long)]
    pub force: bool,
    /// Also write each motion's mirrored twin `M<name>` (the other side, same split): HumanML3D's
    /// mirror augmentation, so every sided caption comes with its counterpart.
    #[arg(long)]
    pub mirror: bool,
    /// Paraphrases added per caption of the train and val splits (a synonym grammar over the
    /// captions, `synth::paraphrase`; the motions are the same with any value). 0: none.
    #[arg(long, default_value_t = 0)]
    pub paraphrases: usize,
    /// Prompt lists (`prompt<TAB>family[<TAB>check]`, tests/data/heldout_sides.tsv) whose
    /// prompts no paraphrase may be: the held-out tests stay held out. Repeatable.
    #[arg(long = "hold-out")]
    pub hold_out: Vec<PathBuf>,
    /// How a paraphrase is told to repeat a held-out prompt: `normalised` (case, punctuation,
    /// subject, possessives and the grammar's synonyms, containment included) or `exact` (the
    /// sentence up to case and final period: the shipped default's corpus).
    #[arg(long, value_enum, default_value_t = HoldOutMatch::Normalised)]
    pub hold_out_match: HoldOutMatch,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
}

/// Runs `synth`.
pub fn run(args: Args) -> Result<()> {
    let families = parse_families(args.families.as_deref())?;
    let mut prompts = Vec::new();
    for f in &args.hold_out {
        prompts.extend(
            crate::eval::kinematic::read_prompt_list(f)?
                .into_iter()
                .map(|(p, _)| p),
        );
    }
    let hold_out = HoldOut::new(&prompts, args.hold_out_match);
    let opts = CorpusOptions {
        out: args.out.clone(),
        count: args.count,
        seed: args.seed,
        families,
        force: args.force,
        progress: true,
        mirror: args.mirror,
        paraphrases: args.paraphrases,
        hold_out,
    };
    let t0 = std::time::Instant::now();
    let manifest = match args.threads {
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n.max(1))
            .build()?
            .install(|| write_corpus(&opts))?,
        None => write_corpus(&opts)?,
    };
    let q = &manifest.quality;
    eprintln!(
        "wrote {} motions ({} frames) to {} in {:.1} s; skate {:.4}, penetrate {:.4} m, clip {:.4} m, max speed {:.2} m/s",
        manifest.count,
        manifest.total_frames,
        args.out.display(),
        t0.elapsed().as_secs_f64(),
        q.physical_mean.skate_ratio,
        q.penetrate_total_m,
        q.clip_total_m,
        q.max_joint_speed_m_s
    );
    Ok(())
}
