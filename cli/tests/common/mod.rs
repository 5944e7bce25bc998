//! What the command-line tests share: running the binary, its JSON, an
//! export of a fixture, and a scratch folder per test file. (Each test
//! file compiles this module on its own and uses some of it.)

#![allow(dead_code, reason = "each test file uses only some of these")]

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

/// A run's `--json` output, the run required to succeed.
///
/// # Panics
/// If the run failed or its output is not JSON.
pub fn json_of(out: &Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("JSON")
}

/// `mokey export --json` of fixture `name` into `out` (in the scratch
/// folder) with `flags`: the report, and the file's bytes.
///
/// # Panics
/// If the export fails.
pub fn export_fixture(name: &str, out: &str, flags: &[&str]) -> (serde_json::Value, Vec<u8>) {
    let out = scratch(out);
    let path = mokey_tests::fixtures_dir().join(name);
    let mut args = vec![
        "export",
        "--json",
        path.to_str().expect("a UTF-8 path"),
        out.to_str().expect("a UTF-8 path"),
    ];
    args.extend_from_slice(flags);
    let report = json_of(&mokey(&args));
    (report, std::fs::read(&out).expect("the exported file"))
}
