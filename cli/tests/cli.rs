//! The command line as scripts use it (SPEC §11): JSON fields, exit codes,
//! one-line errors naming the file and the place.
#![expect(
    clippy::unwrap_used,
    reason = "helpers outside #[test] fns fail loudly too"
)]

mod common;
use common::{mokey, scratch};
use mokey_tests::{fixture, fixtures_dir};
use serde_json::Value;

fn fixture_path(name: &str) -> String {
    fixtures_dir().join(name).display().to_string()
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

#[test]
fn extract_json_has_the_contract_fields_and_writes_a_key_frame_file() {
    let keys = scratch("walk.keys");
    let recovered = scratch("walk_recovered.trc");
    let out = mokey(&[
        "extract",
        &fixture_path("opensim-core/walk_free_01.trc"),
        "--algorithm",
        "cluster3",
        "--rate",
        "0.1",
        "--recovery",
        "slerp",
        "-o",
        keys.to_str().unwrap(),
        "--recovered-trc",
        recovered.to_str().unwrap(),
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let keys_in_order: Vec<&str> = v
        .as_object()
        .unwrap()
        .keys()
        .map(String::as_str)
        .take(8)
        .collect();
    assert_eq!(
        keys_in_order,
        [
            "frames",
            "keyframes",
            "reference_frames",
            "keyframe_rate",
            "mean_error_mm",
            "max_error_mm",
            "payload_bytes",
            "elapsed_ms"
        ]
    );
    assert_eq!(v["frames"], 73);
    let kf: Vec<u64> = v["keyframes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|k| k.as_u64().unwrap())
        .collect();
    assert_eq!(kf.first(), Some(&0));
    assert_eq!(kf.last(), Some(&72));
    assert!(kf.len().abs_diff(7) <= 1, "{kf:?}");
    assert!(v["mean_error_mm"].as_f64().unwrap() > 0.0);
    assert!(v["max_error_mm"].as_f64().unwrap() >= v["mean_error_mm"].as_f64().unwrap());
    assert_eq!(
        v["payload_bytes"].as_u64().unwrap(),
        std::fs::metadata(&keys).unwrap().len()
    );

    // Recovery from the file alone gives the same TRC as extract wrote.
    let again = scratch("walk_again.trc");
    let out = mokey(&[
        "recover",
        keys.to_str().unwrap(),
        "-o",
        again.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let a = mokey_core::trc::read(&std::fs::read(&recovered).unwrap(), &Default::default())
        .unwrap()
        .motion;
    let b = mokey_core::trc::read(&std::fs::read(&again).unwrap(), &Default::default())
        .unwrap()
        .motion;
    assert_eq!(a.positions(), b.positions());
    assert_eq!(a.frame_numbers, b.frame_numbers);
    assert_eq!(a.marker_names, b.marker_names);
}

#[test]
fn extract_defaults_and_bad_knobs() {
    let out = mokey(&[
        "extract",
        &fixture_path("opensim-core/init100.trc"),
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(
        v["algorithm"],
        mokey_core::pipeline::DEFAULT_ALGORITHM.as_str()
    );
    let out = mokey(&[
        "extract",
        &fixture_path("opensim-core/init100.trc"),
        "--algorithm",
        "kmeans",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--algorithm"));
    let out = mokey(&[
        "extract",
        &fixture_path("opensim-core/init100.trc"),
        "--algorithm",
        "uniform",
        "--threshold",
        "5",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let bad = scratch("bad.keys");
    std::fs::write(&bad, b"MOKEYKF1 not deflate").unwrap();
    let out = mokey(&[
        "recover",
        bad.to_str().unwrap(),
        "-o",
        scratch("x.trc").to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("bad.keys: byte 8"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn sweep_writes_csv_and_svg_with_a_line_per_algorithm() {
    let csv = scratch("sweep.csv");
    let svg = scratch("sweep.svg");
    let out = mokey(&[
        "sweep",
        &fixture_path("opensim-core/init100.trc"),
        "--algorithms",
        "cluster3,uniform,optimal",
        "--rates",
        "0.05,0.1,0.2",
        "--csv",
        csv.to_str().unwrap(),
        "--svg",
        svg.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let table = std::fs::read_to_string(&csv).unwrap();
    let lines: Vec<&str> = table.lines().collect();
    assert!(lines[0].starts_with("algorithm,recovery,target_rate,keyframes"));
    assert_eq!(lines.len(), 1 + 3 * 3);
    let picture = std::fs::read_to_string(&svg).unwrap();
    assert!(picture.starts_with("<svg"));
    assert_eq!(picture.matches("<polyline").count(), 3);
    // Optimal is never above uniform at the same count (the default
    // recovery, cubic).
    let mean = |alg: &str, rate: &str| -> f64 {
        let row = lines
            .iter()
            .find(|l| l.starts_with(&format!("{alg},cubic,{rate},")))
            .unwrap();
        row.split(',').nth(6).unwrap().parse().unwrap()
    };
    for rate in ["0.05", "0.1", "0.2"] {
        assert!(mean("optimal", rate) <= mean("uniform", rate) + 1e-9);
    }
}

/// A long take (over the size read on several threads) tiled from the rows
/// of a real fixture, with blank lines and gaps kept as written.
fn long_take(name: &str, copies: usize) -> String {
    let text = String::from_utf8(fixture(name)).unwrap();
    let lines: Vec<&str> = text.split_inclusive('\n').collect();
    let names_at = lines.iter().position(|l| l.starts_with("Frame#")).unwrap();
    let (head, rows) = lines.split_at(names_at + 2);
    let mut out: String = head.concat();
    for _ in 0..copies {
        out.extend(rows.iter().copied());
    }
    out
}

#[test]
fn a_long_take_read_on_threads_gives_what_one_pass_gives() {
    // 30 copies of a take with NaN gaps: about 18 MB, several batches.
    let text = long_take("opensim-core/dataWithNaNsWithSpaces.trc", 30);
    assert!(text.len() > 16 << 20, "{} bytes", text.len());
    let path = scratch("long_take.trc");
    std::fs::write(&path, &text).unwrap();
    let v = info_json(&path.display().to_string(), &[]);
    // However many threads read it, the motion is the same: `convert`
    // loads it whole (`info` keeps no positions, on one thread).
    let mut written = Vec::new();
    for threads in ["1", "3"] {
        let out_path = scratch(&format!("long_take_{threads}.trc"));
        let out = mokey(&[
            "convert",
            &path.display().to_string(),
            &out_path.display().to_string(),
            "--threads",
            threads,
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        written.push(std::fs::read(&out_path).unwrap());
        let w = info_json(&path.display().to_string(), &["--threads", threads]);
        assert_eq!(v, w, "--threads {threads}");
    }
    assert!(
        written[0] == written[1],
        "converted on 1 and 3 threads differ"
    );
    let one =
        mokey_core::trc::read(text.as_bytes(), &mokey_core::trc::ReadOptions::default()).unwrap();
    assert_eq!(v["frames"], one.motion.frame_count());
    assert_eq!(v["missing"], one.motion.missing_count());
    let messages: Vec<&str> = v["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w["message"].as_str().unwrap())
        .collect();
    let expected: Vec<&str> = one.warnings.iter().map(|w| w.message.as_str()).collect();
    // The CLI adds the skeleton's own warnings after the reader's.
    assert_eq!(&messages[..expected.len()], &expected[..]);

    // A bad value near the end is reported at its own line of the file.
    let lines: Vec<&str> = text.split_inclusive('\n').collect();
    let bad_line = lines.len() - 3;
    let mut broken: String = lines[..bad_line - 1].concat();
    let row = lines[bad_line - 1];
    let second_tab = row.match_indices('\t').nth(1).unwrap().0;
    let row = format!("{}x{}", &row[..=second_tab], &row[second_tab + 1..]);
    broken.push_str(&row);
    broken.push_str(&lines[bad_line..].concat());
    let bad = scratch("long_take_bad.trc");
    std::fs::write(&bad, &broken).unwrap();
    let one = mokey_core::trc::read(broken.as_bytes(), &mokey_core::trc::ReadOptions::default())
        .unwrap_err();
    let converted = scratch("long_take_bad_out.trc").display().to_string();
    for args in [
        vec!["info", &bad.to_str().unwrap(), "--json"],
        vec![
            "convert",
            &bad.to_str().unwrap(),
            &converted,
            "--threads",
            "3",
        ],
    ] {
        let out = mokey(&args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains(&format!("line {bad_line}, field 3")) && err.contains(&one.to_string()),
            "{args:?}: {err}"
        );
    }
}

#[cfg(unix)]
#[test]
fn info_reads_a_pipe_as_it_reads_the_file() {
    // A pipe cannot be read twice (info re-reads the rows tree inference
    // samples from a file): it is loaded whole, to the same answer.
    use std::io::Write as _;
    let text = long_take("opensim-core/test_walking.trc", 3);
    let path = scratch("pipe_take.trc");
    std::fs::write(&path, &text).unwrap();
    let from_file = info_json(&path.display().to_string(), &[]);
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_mokey"))
        .args(["info", "/dev/stdin", "--json"])
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdin = child.stdin.take().unwrap();
    let writer = std::thread::spawn(move || stdin.write_all(text.as_bytes()));
    let out = child.wait_with_output().unwrap();
    writer.join().unwrap().unwrap();
    assert!(out.status.success());
    let from_pipe: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(from_pipe, from_file);
}

#[test]
fn c3d_info_and_a_broken_c3d() {
    let v = info_json(&fixture_path("opensim-core/test_walking.c3d"), &[]);
    assert_eq!(v["format"], "c3d");
    assert_eq!(v["frames"], 806);
    assert_eq!(v["markers"], 40);
    assert_eq!(v["rate"], 250.0);
    assert_eq!(v["missing"], 10_455);
    let codes: Vec<&str> = v["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w["code"].as_str().unwrap())
        .collect();
    assert!(codes.contains(&"analog_skipped"), "{codes:?}");
    // The processor byte of the parameter section made a lie.
    let mut bytes = fixture("opensim-core/test_walking.c3d");
    bytes[512 + 3] = 7;
    let bad = scratch("broken.c3d");
    std::fs::write(&bad, &bytes).unwrap();
    let out = mokey(&["info", &bad.display().to_string()]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("broken.c3d: byte 515: expected the processor type"),
        "{err}"
    );
}

#[test]
fn bvh_and_htr_convert_to_each_other_and_extract_in_both_modes() {
    let bvh = fixture_path("mass-snu/walk.bvh");
    let htr = scratch("walk.htr");
    let htr_s = htr.display().to_string();
    let out = mokey(&["convert", &bvh, &htr_s]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let back = scratch("walk_back.bvh");
    let out = mokey(&["convert", &htr_s, &back.display().to_string()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // The three hold the same joints and frames.
    let a = info_json(&bvh, &[]);
    let b = info_json(&htr_s, &[]);
    let c = info_json(&back.display().to_string(), &[]);
    assert_eq!(b["format"], "htr");
    for v in [&b, &c] {
        assert_eq!(v["frames"], a["frames"]);
        assert_eq!(v["markers"], a["markers"]);
        assert_eq!(v["parents"], a["parents"]);
    }
    // HTR → TRC writes the file's tree beside it.
    let trc = scratch("walk_from_htr.trc");
    let out = mokey(&["convert", &htr_s, &trc.display().to_string()]);
    assert!(out.status.success());
    assert!(scratch("walk_from_htr.trc.hierarchy").exists());
    // Extract: skeletal by default for rotation data, markers on request.
    let run = |extra: &[&str]| {
        let mut args = vec!["extract", htr_s.as_str(), "--json", "--recovery", "slerp"];
        args.extend_from_slice(extra);
        let out = mokey(&args);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        serde_json::from_slice::<Value>(&out.stdout).unwrap()
    };
    let skeletal = run(&[]);
    assert_eq!(skeletal["mode"], "skeletal");
    let markers = run(&["--mode", "markers"]);
    assert_eq!(markers["mode"], "markers");
    assert_ne!(skeletal["mean_error_mm"], markers["mean_error_mm"]);
    // A TRC has no rotations: skeletal is refused, with exit status 2, and
    // a TRC cannot become a BVH.
    let trc_fixture = fixture_path("opensim-core/walk_free_01.trc");
    let out = mokey(&["extract", &trc_fixture, "--mode", "skeletal"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("needs joint rotations"));
    let out = mokey(&[
        "convert",
        &trc_fixture,
        &scratch("x.bvh").display().to_string(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    let out = mokey(&["extract", &bvh, "--mode", "bones"]);
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn max_error_gives_a_recovery_within_it_and_says_so() {
    let path = fixture_path("kineticstoolkit/kinematics_tennis_serve.c3d");
    for (norm, field) in [("worst", "worst_sample"), ("mean", "max_error_mm")] {
        let out = mokey(&[
            "extract",
            &path,
            "--max-error",
            "3",
            "--norm",
            norm,
            "--json",
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(v["tolerance_mm"], 3.0);
        assert_eq!(v["norm"], norm);
        let e = if field == "worst_sample" {
            v[field]["error_mm"].as_f64().unwrap()
        } else {
            v[field].as_f64().unwrap()
        };
        assert!(e <= 3.0, "{norm}: {e}");
    }
    // A clustering, refinement, or a tolerance of 0 are refused, exit 2.
    for extra in [
        &["--algorithm", "cluster4"][..],
        &["--refine"][..],
        &["--algorithm", "uniform"][..],
    ] {
        let mut args = vec!["extract", path.as_str(), "--max-error", "3"];
        args.extend_from_slice(extra);
        let out = mokey(&args);
        assert_eq!(out.status.code(), Some(2), "{extra:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains("max-error") || err.contains("--refine"),
            "{err}"
        );
    }
    let out = mokey(&["extract", &path, "--max-error", "0"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--max-error"));
}
