//! The command line as scripts use it (SPEC §11): JSON fields, exit codes,
//! one-line errors naming the file and the place.
#![expect(
    clippy::unwrap_used,
    reason = "helpers outside #[test] fns fail loudly too"
)]

use std::path::PathBuf;
use std::process::{Command, Output};

use mokey_tests::{fixture, fixtures_dir};
use serde_json::Value;

fn mokey(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mokey"))
        .args(args)
        .output()
        .expect("mokey runs")
}

fn fixture_path(name: &str) -> String {
    fixtures_dir().join(name).display().to_string()
}

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("cli");
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn info_json(path: &str, extra: &[&str]) -> Value {
    let mut args = vec!["info", path, "--json"];
    args.extend_from_slice(extra);
    let out = mokey(&args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("one JSON object")
}

#[test]
fn info_json_has_the_contract_fields_in_order() {
    let v = info_json(&fixture_path("bmc/walk.trc"), &[]);
    let keys: Vec<&str> = v.as_object().unwrap().keys().map(String::as_str).collect();
    assert_eq!(
        keys,
        [
            "format", "frames", "markers", "rate", "units", "missing", "root", "parents",
            "warnings"
        ]
    );
    assert_eq!(v["format"], "trc");
    assert_eq!(v["frames"], 184);
    assert_eq!(v["markers"], 55);
    assert_eq!(v["rate"], 150.0);
    assert_eq!(v["units"], "mm");
    assert_eq!(v["missing"], 4968);
    let root = v["root"].as_str().unwrap();
    assert_eq!(v["parents"][root], Value::Null);
    assert_eq!(v["parents"].as_object().unwrap().len(), 55);
    let codes: Vec<&str> = v["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w["code"].as_str().unwrap())
        .collect();
    assert!(codes.contains(&"header_marker_count"), "{codes:?}");
    assert!(codes.contains(&"duplicate_name"), "{codes:?}");
    let dup = v["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .find(|w| w["code"] == "duplicate_name")
        .unwrap();
    assert_eq!(dup["line"], 4);
}

#[test]
fn info_counts_zeros_as_missing_only_when_asked() {
    let path = fixture_path("opensim-core/test_walking.trc");
    assert_eq!(info_json(&path, &[])["missing"], 0);
    assert_eq!(info_json(&path, &["--zeros-missing"])["missing"], 10455);
}

#[test]
fn bad_input_is_one_line_with_file_and_place_and_exit_2() {
    let text = String::from_utf8(fixture("opensim-core/exampleFormat.trc")).unwrap();
    let bad = scratch("bad.trc");
    std::fs::write(&bad, text.replacen("0.0745", "0.07x45", 1)).unwrap();
    let out = mokey(&["info", bad.to_str().unwrap(), "--json"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(out.stdout.is_empty());
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("bad.trc: line 7, field 4: expected a number for marker marker1 Y"),
        "{err}"
    );

    let out = mokey(&["info", "/nonexistent/walk.trc"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/walk.trc"));
}

#[test]
fn convert_writes_a_trc_that_reads_back_the_same() {
    let out_path = scratch("walk_free.trc");
    let out = mokey(&[
        "convert",
        &fixture_path("opensim-core/walk_free_01.trc"),
        out_path.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let a = info_json(&fixture_path("opensim-core/walk_free_01.trc"), &[]);
    let b = info_json(out_path.to_str().unwrap(), &[]);
    for k in [
        "frames", "markers", "rate", "units", "missing", "root", "parents",
    ] {
        assert_eq!(a[k], b[k], "{k}");
    }
    // The header's wrong NumFrames is fixed in what we write.
    assert!(
        a["warnings"]
            .as_array()
            .unwrap()
            .iter()
            .any(|w| w["code"] == "header_frame_count")
    );
    assert!(
        !b["warnings"]
            .as_array()
            .unwrap()
            .iter()
            .any(|w| w["code"] == "header_frame_count")
    );
}

#[test]
fn a_sidecar_hierarchy_is_read_and_carried_by_convert() {
    let dir = scratch("sidecar");
    std::fs::create_dir_all(&dir).unwrap();
    let trc = dir.join("example.trc");
    std::fs::write(&trc, fixture("opensim-core/exampleFormat.trc")).unwrap();
    std::fs::write(
        dir.join("example.trc.hierarchy"),
        "marker3 Global\nmarker2 marker3\nmarker1 marker2\n",
    )
    .unwrap();
    let v = info_json(trc.to_str().unwrap(), &[]);
    assert_eq!(v["root"], "marker3");
    assert_eq!(v["parents"]["marker1"], "marker2");
    let out_path = dir.join("out.trc");
    assert!(
        mokey(&["convert", trc.to_str().unwrap(), out_path.to_str().unwrap()])
            .status
            .success()
    );
    let carried = std::fs::read_to_string(dir.join("out.trc.hierarchy")).unwrap();
    assert_eq!(
        carried,
        "marker3\tGlobal\nmarker2\tmarker3\nmarker1\tmarker2\n"
    );
}

#[test]
fn usage_errors_exit_2() {
    let out = mokey(&["info"]);
    assert_eq!(out.status.code(), Some(2));
}
