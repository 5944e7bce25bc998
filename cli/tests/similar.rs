//! `mokey index` and `mokey similar` (issue 28 part 3): a folder of real
//! captures indexed by key poses, a take ranked against it, a file that
//! cannot be read listed and skipped, and a broken index refused with the
//! place.

#![expect(clippy::unwrap_used, reason = "tests")]

mod common;

use common::{mokey, scratch};
use mokey_tests::fixtures_dir;
use serde_json::Value;

fn ok(out: &std::process::Output) -> Value {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

/// A library of four real takes and one file that is not a capture.
fn library() -> std::path::PathBuf {
    let dir = scratch("library");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("gait")).unwrap();
    for (name, to) in [
        ("opensim-core/test_walking.c3d", "gait/test_walking.c3d"),
        (
            "opensim-core/dataWithBlanksForMissingMarkers.trc",
            "gait/blanks.trc",
        ),
        ("bmc/static_run.trc", "static_run.trc"),
        ("mass-snu/backflip.bvh", "backflip.bvh"),
    ] {
        std::fs::copy(fixtures_dir().join(name), dir.join(to)).unwrap();
    }
    std::fs::write(dir.join("broken.trc"), "PathFileType\t4\n").unwrap();
    dir
}

#[test]
fn a_library_is_indexed_and_a_walk_finds_the_walks_first() {
    let dir = library();
    let index = scratch("library.json");
    let summary = ok(&mokey(&[
        "index",
        dir.to_str().unwrap(),
        "-o",
        index.to_str().unwrap(),
        "--json",
    ]));
    assert_eq!(summary["takes"], 4, "{summary}");
    let failed = summary["failed"].as_array().unwrap();
    assert_eq!(failed.len(), 1, "{summary}");
    assert!(
        failed[0]["error"].as_str().unwrap().contains("broken.trc"),
        "{summary}"
    );
    let query = fixtures_dir().join("opensim-core/std_walking2_markers.trc");
    let v = ok(&mokey(&[
        "similar",
        query.to_str().unwrap(),
        "--index",
        index.to_str().unwrap(),
        "--json",
    ]));
    let results = v["results"].as_array().unwrap();
    assert_eq!(results.len(), 4, "{v}");
    for r in &results[..2] {
        let path = r["path"].as_str().unwrap();
        assert!(path.contains("gait"), "{v}");
        assert!(r["shared_bones"].as_u64().unwrap() >= 3, "{v}");
    }
    let d: Vec<f64> = results
        .iter()
        .filter_map(|r| r["distance_deg"].as_f64())
        .collect();
    assert!(d.windows(2).all(|w| w[0] <= w[1]), "{v}");
    // The backflip names its joints otherwise: not compared, said so.
    assert_eq!(v["not_comparable"], 1, "{v}");
    assert!(results[3]["path"].as_str().unwrap().contains("backflip"));
    assert!(results[3]["distance_deg"].is_null());
    // --top, and the text form.
    let top = ok(&mokey(&[
        "similar",
        query.to_str().unwrap(),
        "--index",
        index.to_str().unwrap(),
        "--top",
        "1",
        "--json",
    ]));
    assert_eq!(top["results"].as_array().unwrap().len(), 1);
    let text = mokey(&[
        "similar",
        query.to_str().unwrap(),
        "--index",
        index.to_str().unwrap(),
    ]);
    let text = String::from_utf8(text.stdout).unwrap();
    assert!(text.contains("share fewer than 3 bones by name"), "{text}");
}

#[test]
fn a_take_in_the_index_is_its_own_nearest_at_zero() {
    let dir = library();
    let index = scratch("self.json");
    ok(&mokey(&[
        "index",
        dir.to_str().unwrap(),
        "-o",
        index.to_str().unwrap(),
        "--json",
    ]));
    let flip = dir.join("backflip.bvh");
    let v = ok(&mokey(&[
        "similar",
        flip.to_str().unwrap(),
        "--index",
        index.to_str().unwrap(),
        "--json",
    ]));
    let first = &v["results"][0];
    assert!(first["path"].as_str().unwrap().ends_with("backflip.bvh"));
    // The index keeps positions to 10 µm: the distance to itself is all
    // but zero.
    assert!(first["distance_deg"].as_f64().unwrap() < 0.05, "{v}");
}

#[test]
fn a_broken_index_is_refused_with_the_place() {
    let query = fixtures_dir().join("bmc/static_run.trc");
    let bad = scratch("bad.json");
    for (text, expect) in [
        (
            "{\"format\": \"mokey-take-index\",\n \"version\": 1, \"takes\": [}",
            "line 2",
        ),
        (
            "{\"format\": \"other\", \"version\": 1, \"theta_deg\": 8, \"takes\": []}",
            "expected \"mokey-take-index\"",
        ),
        (
            "{\"format\": \"mokey-take-index\", \"version\": 1, \"theta_deg\": 8, \"takes\": [{\"path\": \"a.trc\", \"format\": \"trc\", \"mode\": \"markers\", \"frames\": 2, \"rate_hz\": 100, \"turned_from_z_up\": false, \"names\": [\"a\", \"b\"], \"bones\": [[0, 5]], \"key_frames\": [0], \"poses\": [[null, null]]}]}",
            "takes[0] (a.trc): bones[0] names node 5 of 2",
        ),
    ] {
        std::fs::write(&bad, text).unwrap();
        let out = mokey(&[
            "similar",
            query.to_str().unwrap(),
            "--index",
            bad.to_str().unwrap(),
        ]);
        assert_eq!(out.status.code(), Some(2));
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("bad.json") && err.contains(expect), "{err}");
    }
}
