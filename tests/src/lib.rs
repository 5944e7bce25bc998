//! Helpers for the tests on the real fixtures: where they are and what is
//! known about each (`fixtures/expectations.json`, written by an independent
//! Python reading of the files: `scripts/fixture-expectations.py`).

use std::path::PathBuf;

/// `tests/fixtures`.
#[must_use]
pub fn fixtures_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fixtures")
}

/// The bytes of a fixture, by its path under `tests/fixtures`.
///
/// # Panics
/// If the fixture is not there: the test cannot run without it.
#[must_use]
pub fn fixture(relative: &str) -> Vec<u8> {
    let path = fixtures_dir().join(relative);
    std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// A JSON data file under `tests/fixtures`.
///
/// # Panics
/// If it is missing or not JSON.
#[must_use]
pub fn json(relative: &str) -> serde_json::Value {
    let bytes = fixture(relative);
    serde_json::from_slice(&bytes).unwrap_or_else(|e| panic!("{relative}: {e}"))
}

/// Every TRC fixture, as paths relative to `tests/fixtures`, sorted.
#[must_use]
pub fn trc_fixtures() -> Vec<String> {
    let mut out = Vec::new();
    let root = fixtures_dir();
    for dir in std::fs::read_dir(&root).into_iter().flatten().flatten() {
        if !dir.path().is_dir() {
            continue;
        }
        for file in std::fs::read_dir(dir.path())
            .into_iter()
            .flatten()
            .flatten()
        {
            let p = file.path();
            if p.extension().is_some_and(|e| e.eq_ignore_ascii_case("trc"))
                && let Ok(rel) = p.strip_prefix(&root)
            {
                out.push(rel.to_string_lossy().replace('\\', "/"));
            }
        }
    }
    out.sort();
    out
}

pub mod motions;

/// A loaded fixture and its pose sequence.
///
/// # Panics
/// If the fixture does not load.
#[must_use]
pub fn poses(name: &str) -> (mokey_core::Loaded, mokey_core::pose::Poses) {
    let loaded = mokey_core::load(
        name,
        &fixture(name),
        None,
        &mokey_core::LoadOptions::default(),
    )
    .unwrap_or_else(|e| panic!("{name}: {e}"));
    let poses = mokey_core::pose::Poses::from_markers(&loaded.motion, &loaded.skeleton);
    (loaded, poses)
}
