//! `reindiffuse`: the general CLI (see `reindiffuse --help`).
fn main() -> std::process::ExitCode {
    reindiffuse::cli::main()
}
