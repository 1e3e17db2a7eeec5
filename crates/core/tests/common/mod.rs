//! Support shared by the core crate's integration tests (`mod common;` in each that needs it).
#![allow(dead_code)]
pub mod faults;
pub mod shared;

// Each test crate uses some of them.
#[allow(unused_imports)]
pub use shared::{repo, shared, shared_root};

use std::process::Command;

/// The crate's `reindiffuse-core` binary (built by cargo for the integration tests).
pub fn reindiffuse() -> Command {
    Command::new(env!("CARGO_BIN_EXE_reindiffuse-core"))
}
