//! What the command-line tests share: running the binary, and a scratch
//! folder per test file.

use std::path::PathBuf;
use std::process::{Command, Output};

/// Runs `mokey` with `args`.
///
/// # Panics
/// If the binary does not start.
pub fn mokey(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mokey"))
        .args(args)
        .output()
        .expect("mokey runs")
}

/// A path in this test file's own scratch folder (created if needed), so
/// that test files running at once never share a name.
///
/// # Panics
/// If the folder cannot be made.
pub fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(env!("CARGO_CRATE_NAME"));
    std::fs::create_dir_all(&dir).expect("the scratch folder");
    dir.join(name)
}
