//! Helpers for the tests on the real fixtures: where they are and what is
//! known about each (`fixtures/expectations.json`, written by an independent
//! Python reading of the files: `scripts/fixture-expectations.py`).

use std::path::{Path, PathBuf};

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
    let loaded = loaded(name);
    let poses = mokey_core::pose::Poses::from_markers(&loaded.motion, &loaded.skeleton);
    (loaded, poses)
}

/// A fixture as the loader reads it, with the default options.
///
/// # Panics
/// If the fixture does not load.
#[must_use]
pub fn loaded(name: &str) -> mokey_core::Loaded {
    mokey_core::load(
        name,
        &fixture(name),
        None,
        &mokey_core::LoadOptions::default(),
    )
    .unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// A rotation fixture (BVH, HTR) and its pose sequence in the skeletal
/// mode (each joint's local rotation).
///
/// # Panics
/// If the fixture does not load or has no joints' rotations.
#[must_use]
pub fn skeletal(name: &str) -> (mokey_core::Loaded, mokey_core::pose::Poses) {
    let loaded = loaded(name);
    let figure = loaded
        .figure
        .as_ref()
        .unwrap_or_else(|| panic!("{name}: no joints' rotations"));
    let poses =
        mokey_core::pose::Poses::from_articulated(figure).unwrap_or_else(|e| panic!("{name}: {e}"));
    (loaded, poses)
}

/// Frames `from .. from + frames` of a fixture, as markers: a short real
/// excerpt for exhaustive checks.
///
/// # Panics
/// If the fixture does not load or is shorter.
#[must_use]
pub fn excerpt(name: &str, from: usize, frames: usize) -> mokey_core::pose::Poses {
    let (loaded, _) = poses(name);
    let cut = excerpt_motion(&loaded.motion, from, frames);
    mokey_core::pose::Poses::from_markers(&cut, &loaded.skeleton)
}

/// Frames `from .. from + frames` of a motion.
///
/// # Panics
/// If the motion is shorter.
#[must_use]
pub fn excerpt_motion(m: &mokey_core::Motion, from: usize, frames: usize) -> mokey_core::Motion {
    let n = m.marker_count();
    mokey_core::Motion::new(
        m.marker_names.clone(),
        m.frame_rate_hz,
        m.units.clone(),
        m.frame_numbers[from..from + frames].to_vec(),
        m.times_secs[from..from + frames].to_vec(),
        m.positions()[from * n..(from + frames) * n].to_vec(),
    )
}

/// The walking fixtures (the foot-contact and skate checks).
pub const WALKS: [&str; 7] = [
    "opensim-core/walk_free_01.trc",
    "bmc/walk.trc",
    "opensim-core/test_walking.trc",
    "bmc/Gait.c3d",
    "mass-snu/walk.bvh",
    "pybvh/cmu_12_01_walk.bvh",
    "opensim-core/hist_walk1.trc",
];

/// A long motion made at test time from a real fixture (no big file is
/// committed): the fixture repeated end to end until it has at least
/// `min_frames` frames, frame numbers and times continuing across the
/// copies.
///
/// # Panics
/// If the fixture does not read: the caller cannot run without it.
#[must_use]
pub fn tiled_motion(fixture: &str, min_frames: usize) -> mokey_core::Motion {
    tiled_motion_with(fixture, min_frames, mokey_core::trc::ReadOptions::default())
}

/// [`tiled_motion`] with read options (zeros as gaps, say).
///
/// # Panics
/// If the fixture does not read.
#[must_use]
pub fn tiled_motion_with(
    fixture: &str,
    min_frames: usize,
    options: mokey_core::trc::ReadOptions,
) -> mokey_core::Motion {
    let bytes = self::fixture(fixture);
    let m = mokey_core::trc::read(&bytes, &options)
        .unwrap_or_else(|e| panic!("{fixture}: {e}"))
        .motion;
    let copies = min_frames.div_ceil(m.frame_count().max(1));
    let frames = copies * m.frame_count();
    let dt = 1.0 / m.frame_rate_hz;
    let frame_numbers = (0..frames as i64).map(|k| k + 1).collect();
    let times = (0..frames).map(|k| k as f64 * dt).collect();
    let mut positions = Vec::with_capacity(frames * m.marker_count());
    for _ in 0..copies {
        positions.extend_from_slice(m.positions());
    }
    let mut tiled = mokey_core::Motion::new(
        m.marker_names.clone(),
        m.frame_rate_hz,
        m.units.clone(),
        frame_numbers,
        times,
        positions,
    );
    tiled.trc_header = m.trc_header;
    tiled.trc_header.orig_num_frames = None;
    tiled
}

/// The tolerances (mm) the window's search settles on for 5 % and 20 % of
/// the frames: where some frame sits right at the tolerance, the hardest
/// place for a bound that skips measuring it.
#[must_use]
pub fn searched_window_tolerances(
    p: &mokey_core::pose::Poses,
    mode: mokey_core::recover::Recovery,
) -> [f64; 2] {
    [0.05, 0.2].map(|rate| {
        let target = mokey_core::pipeline::Target::Rate(rate)
            .count(p.frame_count())
            .unwrap_or(2);
        mokey_core::search::window_to_count(p, mode, target).0
    })
}

/// Asserts that the window at `tolerance` keeps the key frames measuring
/// every frame at every end keeps (`what` names the case).
///
/// # Panics
/// Where they differ.
pub fn assert_window_exact(
    p: &mokey_core::pose::Poses,
    mode: mokey_core::recover::Recovery,
    tolerance: f64,
    what: &str,
) {
    assert_eq!(
        mokey_core::window::window(p, mode, tolerance).keyframes(),
        mokey_core::window::window_exhaustive(p, mode, tolerance).keyframes(),
        "{what} {mode:?} at {tolerance} mm"
    );
}

/// Every input of the fuzz corpus `fuzz/corpus/TARGET`, with its path.
///
/// # Panics
/// If the corpus is missing: the tests that use it cannot run without it.
#[must_use]
pub fn fuzz_corpus(target: &str) -> Vec<(PathBuf, Vec<u8>)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../fuzz/corpus")
        .join(target);
    let mut inputs: Vec<(PathBuf, Vec<u8>)> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .flatten()
        .map(|entry| {
            let path = entry.path();
            let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            (path, bytes)
        })
        .collect();
    inputs.sort();
    inputs
}

/// The presence mask of a TRC or C3D fixture as the independent readings
/// give it (`missing_runs` in `expectations.json`, written by
/// `scripts/fixture-expectations.py`, or in `c3d_expectations.json`, by
/// ezc3d through `scripts/c3d-expectations.py`).
///
/// # Panics
/// If the fixture has no such entry.
#[must_use]
pub fn expected_presence(name: &str) -> mokey_core::presence::Presence {
    let file = if name.ends_with(".c3d") {
        "c3d_expectations.json"
    } else {
        "expectations.json"
    };
    let e = &json(file)[name];
    let count = |key: &str| {
        e[key]
            .as_u64()
            .unwrap_or_else(|| panic!("{name}: no {key} in {file}")) as usize
    };
    let runs = e["missing_runs"]
        .as_array()
        .unwrap_or_else(|| panic!("{name}: no missing_runs in {file}"))
        .iter()
        .map(|r| r.as_u64().unwrap_or_default() as usize)
        .collect();
    mokey_core::presence::Presence::from_runs(count("frames"), count("markers"), runs)
        .unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// Every TRC and C3D fixture the independent readings say has gaps.
#[must_use]
pub fn fixtures_with_gaps() -> Vec<String> {
    let mut out = Vec::new();
    for file in ["expectations.json", "c3d_expectations.json"] {
        if let Some(map) = json(file).as_object() {
            for (name, e) in map {
                if e["missing"].as_u64().is_some_and(|m| m > 0) {
                    out.push(name.clone());
                }
            }
        }
    }
    out.sort();
    out
}

/// The two recoveries, for tests that try both.
pub const RECOVERIES: [mokey_core::recover::Recovery; 3] = [
    mokey_core::recover::Recovery::Linear,
    mokey_core::recover::Recovery::Slerp,
    mokey_core::recover::Recovery::Cubic,
];

/// The thesis' four clusterings.
pub const CLUSTERINGS: [mokey_core::extract::Algorithm; 4] = [
    mokey_core::extract::Algorithm::Cluster1,
    mokey_core::extract::Algorithm::Cluster2,
    mokey_core::extract::Algorithm::Cluster3,
    mokey_core::extract::Algorithm::Cluster4,
];

/// Fixtures small enough for the optimum in a debug test run.
pub const SMALL_FIXTURES: [&str; 6] = [
    "opensim-core/walk_free_01.trc",
    "opensim-core/init100.trc",
    "opensim-core/hist_walk1.trc",
    "pose2sim/S00_P00_T01_BalancingTrial_0-100.trc",
    "opensim-core/std_walking2_markers.trc",
    "trc-data-reader/test_file_03.trc",
];

/// The measures of recovering `selection` through its key-frame file.
#[must_use]
pub fn recover_selection(
    poses: &mokey_core::pose::Poses,
    selection: &mokey_core::extract::Selection,
    recovery: mokey_core::recover::Recovery,
) -> mokey_core::measure::Measures {
    let file =
        mokey_core::keyfile::KeyFile::new(poses, selection, 1, 0.0, "mm", "test", recovery, "");
    mokey_core::measure::measure(
        poses,
        &file.recover(),
        selection.keyframe_count(),
        selection.reference_count(),
    )
}

/// The total error (mm, summed over frames) of that recovery: what the
/// optimum minimises.
#[must_use]
pub fn total_error(
    poses: &mokey_core::pose::Poses,
    selection: &mokey_core::extract::Selection,
    recovery: mokey_core::recover::Recovery,
) -> f64 {
    recover_selection(poses, selection, recovery).total_error_mm
}

/// A synthetic take (mm, 100 Hz, frames numbered from 1): the markers
/// `names` and, frame by frame, their positions.
///
/// # Panics
/// If the positions are not whole frames of the markers.
#[must_use]
pub fn synthetic_motion(names: &[&str], positions: Vec<glam::DVec3>) -> mokey_core::Motion {
    assert!(!names.is_empty() && positions.len().is_multiple_of(names.len()));
    let frames = positions.len() / names.len();
    mokey_core::Motion::new(
        names.iter().map(|&n| n.to_owned()).collect(),
        100.0,
        mokey_core::Units::new("mm"),
        (1..=frames as i64).collect(),
        (0..frames).map(|f| f as f64 / 100.0).collect(),
        positions,
    )
}

/// Synthetic (by code): marker "still" stands, marker "swing" goes round a
/// circle of 100 mm, `frames` frames.
#[must_use]
pub fn still_and_swinging(frames: usize) -> mokey_core::Motion {
    let mut positions = Vec::new();
    for f in 0..frames {
        let t = f as f64 / 10.0;
        positions.push(glam::DVec3::new(1.0, 2.0, 3.0));
        positions.push(glam::DVec3::new(t.cos(), 1.0, t.sin()) * 100.0);
    }
    synthetic_motion(&["still", "swing"], positions)
}
