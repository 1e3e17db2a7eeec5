//! Writes the tiny random-weight MDM checkpoint (MiniLM text encoder, unit statistics) that
//! `tests/ros_node.rs` uses, for benchmarking `motion_node` with a model (docs/ros.md):
//! `cargo run --example ros_tiny_checkpoint -- DIR`.
use reindiffuse::model::{checkpoint::save_normalizer, Config, Mdm};
use reindiffuse::motion::normalize::Normalizer;

fn main() -> anyhow::Result<()> {
    let dir = std::env::args()
        .nth(1)
        .ok_or_else(|| anyhow::anyhow!("usage: ros_tiny_checkpoint DIR"))?;
    std::fs::create_dir_all(&dir)?;
    tch::manual_seed(5);
    let cfg = Config {
        latent_dim: 32,
        ff_size: 64,
        num_layers: 1,
        diffusion_steps: 20,
        text_encoder: "minilm".into(),
        ..Config::small()
    };
    let m = Mdm::new(&cfg, tch::Device::Cpu)?;
    m.save(&dir)?;
    let f = cfg.input_feats() as usize;
    save_normalizer(
        &Normalizer::new(&vec![0.0; f], &vec![1.0; f])?,
        std::path::Path::new(&dir),
    )?;
    println!("wrote {dir} ({} parameters)", m.num_parameters());
    Ok(())
}
