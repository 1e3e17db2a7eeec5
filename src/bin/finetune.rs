//! `finetune`: ReinDiffuse PPO fine-tuning of a pretrained MDM (see `finetune --help`).
fn main() -> std::process::ExitCode {
    reindiffuse::cli::finetune_main()
}
