//! `mokey batch` over a folder of real captures and one broken file: a row
//! per file in path order, each row what `extract` says of that file, the
//! broken file's error in its row without stopping the run, the key-frame
//! files `extract -o` writes, and the same table on one thread or two.
#![expect(clippy::unwrap_used, reason = "tests")]

mod common;

use common::{mokey, scratch};
use serde_json::Value;

const FILES: [&str; 3] = [
    "opensim-core/hist_walk1.trc",
    "mass-snu/walk.bvh",
    "kineticstoolkit/kinematics_tennis_serve.c3d",
];

fn fixture_path(name: &str) -> std::path::PathBuf {
    mokey_tests::fixtures_dir().join(name)
}

/// A library: three real captures in sub-folders, a broken TRC, and a
/// file that is not a capture (skipped: not one of the four extensions).
fn library(name: &str) -> std::path::PathBuf {
    let dir = scratch(name);
    let _ = std::fs::remove_dir_all(&dir);
    for f in FILES {
        let to = dir.join(f);
        std::fs::create_dir_all(to.parent().unwrap()).unwrap();
        std::fs::copy(fixture_path(f), &to).unwrap();
    }
    std::fs::write(
        dir.join("broken.trc"),
        "PathFileType\t4\t(X/Y/Z)\tb.trc\nnot a header\n",
    )
    .unwrap();
    std::fs::write(dir.join("notes.txt"), "not a capture").unwrap();
    dir
}

/// The CSV's rows as (file, fields by column name).
fn rows(csv: &str) -> Vec<std::collections::HashMap<String, String>> {
    let mut lines = csv.lines();
    let head: Vec<String> = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_owned)
        .collect();
    lines
        .map(|line| {
            // The fields before `warnings` never hold a comma.
            let fields: Vec<&str> = line.splitn(head.len() - 1, ',').collect();
            head.iter()
                .zip(fields)
                .map(|(h, f)| (h.clone(), f.to_owned()))
                .collect()
        })
        .collect()
}

#[test]
fn a_library_gives_a_row_per_file_and_a_bad_file_does_not_stop_it() {
    let dir = library("library");
    let csv = scratch("library.csv");
    let keys = scratch("library-keys");
    let _ = std::fs::remove_dir_all(&keys);
    let out = mokey(&[
        "batch",
        dir.to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
        "--out-dir",
        keys.to_str().unwrap(),
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(summary["files"], 4);
    assert_eq!(summary["failed"], 1);
    let table = std::fs::read_to_string(&csv).unwrap();
    let rows = rows(&table);
    let files: Vec<&str> = rows
        .iter()
        .map(|r| r["file"].rsplit('/').next().unwrap())
        .collect();
    assert_eq!(
        files,
        [
            "broken.trc",
            "kinematics_tennis_serve.c3d",
            "walk.bvh",
            "hist_walk1.trc"
        ]
    );
    let broken = &table.lines().nth(1).unwrap();
    assert!(
        broken.contains("broken.trc: line 2"),
        "the error names the file and the line: {broken}"
    );
    for f in FILES {
        let path = dir.join(f);
        let row = rows
            .iter()
            .find(|r| r["file"] == path.to_str().unwrap())
            .unwrap();
        let mkf = scratch("one.keys");
        let one = mokey(&[
            "extract",
            path.to_str().unwrap(),
            "--json",
            "-o",
            mkf.to_str().unwrap(),
        ]);
        assert!(one.status.success(), "{f}");
        let e: Value = serde_json::from_slice(&one.stdout).unwrap();
        assert_eq!(row["frames"], e["frames"].to_string(), "{f}");
        assert_eq!(
            row["keyframes"],
            e["keyframes"].as_array().unwrap().len().to_string(),
            "{f}"
        );
        assert_eq!(row["payload_bytes"], e["payload_bytes"].to_string(), "{f}");
        let mean: f64 = row["mean_error_mm"].parse().unwrap();
        assert!(
            (mean - e["mean_error_mm"].as_f64().unwrap()).abs() < 1e-6,
            "{f}"
        );
        assert_eq!(row["mode"], e["mode"].as_str().unwrap(), "{f}");
        let written = std::fs::read(keys.join(format!("{f}.keys"))).unwrap();
        assert_eq!(
            written,
            std::fs::read(&mkf).unwrap(),
            "{f}: the key-frame file"
        );
    }
}

#[test]
fn one_thread_or_two_give_the_same_table() {
    let dir = library("library-jobs");
    let mut tables = Vec::new();
    for jobs in ["1", "2"] {
        let csv = scratch(&format!("jobs{jobs}.csv"));
        let out = mokey(&[
            "batch",
            dir.to_str().unwrap(),
            "--csv",
            csv.to_str().unwrap(),
            "--jobs",
            jobs,
            "--algorithm",
            "cluster4",
            "--rate",
            "0.1",
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        // Every column but the time.
        let table: Vec<Vec<String>> = rows(&std::fs::read_to_string(&csv).unwrap())
            .into_iter()
            .map(|r| {
                let mut v: Vec<_> = r
                    .into_iter()
                    .filter(|(k, _)| k != "elapsed_ms")
                    .map(|(k, v)| format!("{k}={v}"))
                    .collect();
                v.sort();
                v
            })
            .collect();
        tables.push(table);
    }
    assert_eq!(tables[0], tables[1]);
}

#[test]
fn two_files_that_would_write_one_key_file_are_refused() {
    let a = fixture_path("bmc/walk.trc");
    let b = scratch("walk.trc");
    std::fs::copy(&a, &b).unwrap();
    let out = mokey(&[
        "batch",
        a.to_str().unwrap(),
        b.to_str().unwrap(),
        "--csv",
        scratch("clash.csv").to_str().unwrap(),
        "--out-dir",
        scratch("clash").to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("would both write walk.trc.keys"), "{err}");
}
