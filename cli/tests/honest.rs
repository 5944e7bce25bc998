//! Nothing invented, nothing lost, every bad input refused (issue 7): every
//! output holds a sample exactly where the source had one, measures never
//! score missing data, and each kind of bad input exits 2 naming the file
//! and the place.
#![expect(
    clippy::unwrap_used,
    reason = "helpers outside #[test] fns fail loudly too"
)]

use std::process::Output;

mod common;
use common::{mokey, scratch};
use mokey_core::presence::Presence;
use mokey_core::trc;
use mokey_tests::{expected_presence, fixture, fixtures_dir, fixtures_with_gaps};
use serde_json::Value;

fn ok(out: &Output) -> Value {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap_or(Value::Null)
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Exit 2 with one line naming `file` and containing each of `parts`.
fn refused(out: &Output, file: &str, parts: &[&str]) {
    let err = stderr(out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    let line = err
        .lines()
        .find(|l| l.starts_with("mokey: error:"))
        .unwrap_or_else(|| panic!("no error line: {err}"));
    assert!(line.contains(file), "{line}");
    for p in parts {
        assert!(line.contains(p), "{p:?} not in {line}");
    }
}

fn read_trc(path: &std::path::Path) -> mokey_core::Motion {
    trc::read(&std::fs::read(path).unwrap(), &trc::ReadOptions::default())
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .motion
}

fn mask_of(motion: &mokey_core::Motion) -> Presence {
    Presence::of_positions(motion.positions(), motion.marker_count())
}

fn codes(v: &Value) -> Vec<String> {
    v["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w["code"].as_str().unwrap().to_owned())
        .collect()
}

#[test]
fn every_output_has_a_sample_exactly_where_the_source_has_one() {
    let gaps = fixtures_with_gaps();
    assert!(gaps.len() >= 8, "{gaps:?}");
    for name in &gaps {
        let source = fixtures_dir().join(name).display().to_string();
        let expected = expected_presence(name);
        let stem = name.replace('/', "_");
        let (recovered, keyframes, keys, again, converted) = (
            scratch(&format!("{stem}.recovered.trc")),
            scratch(&format!("{stem}.keyframes.trc")),
            scratch(&format!("{stem}.mkf")),
            scratch(&format!("{stem}.recover.trc")),
            scratch(&format!("{stem}.convert.trc")),
        );
        let v = ok(&mokey(&[
            "extract",
            &source,
            "--recovered-trc",
            recovered.to_str().unwrap(),
            "--keyframes-trc",
            keyframes.to_str().unwrap(),
            "-o",
            keys.to_str().unwrap(),
            "--json",
        ]));
        let samples = expected.frames() * expected.nodes();
        assert_eq!(
            v["measured_samples"],
            samples - expected.missing_count(),
            "{name}"
        );
        ok(&mokey(&[
            "recover",
            keys.to_str().unwrap(),
            "-o",
            again.to_str().unwrap(),
        ]));
        ok(&mokey(&["convert", &source, converted.to_str().unwrap()]));
        for path in [&recovered, &again, &converted] {
            assert_eq!(
                mask_of(&read_trc(path)),
                expected,
                "{name}: {}",
                path.display()
            );
        }
        // The key rows: each the source's frame with the source's blanks.
        let rows = read_trc(&keyframes);
        let loaded = mokey_core::load(
            name,
            &fixture(name),
            None,
            &mokey_core::LoadOptions::default(),
        )
        .unwrap();
        let n = rows.marker_count();
        let mut blanks = vec![mokey_core::motion::MISSING; n];
        for (k, number) in rows.frame_numbers.iter().enumerate() {
            let f = loaded
                .motion
                .frame_numbers
                .iter()
                .position(|x| x == number)
                .unwrap();
            blanks.fill(glam::DVec3::ONE);
            expected.blank_frame(f, &mut blanks);
            for (m, blank) in blanks.iter().enumerate() {
                assert_eq!(
                    rows.position(k, m).is_some(),
                    mokey_core::motion::is_present(*blank),
                    "{name}: key row {k} (frame {f}), marker {m}"
                );
            }
        }
    }
}

#[test]
fn fill_gaps_fills_every_sample_and_says_so() {
    let name = "opensim-core/dataWithBlanksForMissingMarkers.trc";
    let source = fixtures_dir().join(name).display().to_string();
    let (recovered, keys, again) = (
        scratch("filled.trc"),
        scratch("filled.mkf"),
        scratch("filled.recover.trc"),
    );
    let v = ok(&mokey(&[
        "extract",
        &source,
        "--recovered-trc",
        recovered.to_str().unwrap(),
        "-o",
        keys.to_str().unwrap(),
        "--fill-gaps",
        "--json",
    ]));
    assert!(codes(&v).contains(&"filled_gaps".to_owned()), "{v}");
    assert_eq!(read_trc(&recovered).missing_count(), 0);
    let out = mokey(&[
        "recover",
        keys.to_str().unwrap(),
        "-o",
        again.to_str().unwrap(),
        "--fill-gaps",
    ]);
    ok(&out);
    assert!(stderr(&out).contains("--fill-gaps"), "{}", stderr(&out));
    assert_eq!(read_trc(&again).missing_count(), 0);
}

/// The real `mass-snu/walk.bvh` converted to HTR by `mokey convert` (the
/// HTR fixture is an excerpt without frames), as text.
fn walk_as_htr(name: &str) -> String {
    let htr = scratch(name);
    ok(&mokey(&[
        "convert",
        &fixtures_dir()
            .join("mass-snu/walk.bvh")
            .display()
            .to_string(),
        htr.to_str().unwrap(),
    ]));
    std::fs::read_to_string(&htr).unwrap()
}

/// A TRC made by code: `rows` rows of `names`, each sample from `value`.
fn synthetic_trc(names: &[&str], rows: usize, value: impl Fn(usize, usize) -> String) -> String {
    let mut s = format!(
        "PathFileType\t4\t(X/Y/Z)\tsynthetic.trc\nDataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n100\t100\t{rows}\t{}\tmm\t100\t1\t{rows}\nFrame#\tTime",
        names.len()
    );
    for n in names {
        s.push_str(&format!("\t{n}\t\t"));
    }
    s.push_str("\n\t");
    for m in 1..=names.len() {
        s.push_str(&format!("\tX{m}\tY{m}\tZ{m}"));
    }
    s.push_str("\n\n");
    for f in 0..rows {
        s.push_str(&format!("{}\t{:.2}", f + 1, f as f64 / 100.0));
        for m in 0..names.len() {
            s.push('\t');
            s.push_str(&value(f, m));
        }
        s.push('\n');
    }
    s
}

#[test]
fn a_take_with_no_position_has_a_null_measure_and_a_warning() {
    let path = scratch("synthetic_all_blank.trc");
    std::fs::write(
        &path,
        synthetic_trc(&["A", "B", "C"], 30, |_, _| "\t\t".to_owned()),
    )
    .unwrap();
    let v = ok(&mokey(&["extract", path.to_str().unwrap(), "--json"]));
    assert_eq!(v["mean_error_mm"], Value::Null, "{v}");
    assert_eq!(v["max_error_mm"], Value::Null, "{v}");
    assert_eq!(v["measured_samples"], 0);
    assert!(codes(&v).contains(&"no_measured_sample".to_owned()), "{v}");
    // One marker never seen: its own measure is null, and said.
    let path = scratch("synthetic_one_marker_blank.trc");
    std::fs::write(
        &path,
        synthetic_trc(&["A", "B", "C"], 30, |f, m| {
            if m == 2 {
                "\t\t".to_owned()
            } else {
                format!("{}\t{}\t{}", f * 3 + m, 100 + m * 50, 900 + f)
            }
        }),
    )
    .unwrap();
    let v = ok(&mokey(&["extract", path.to_str().unwrap(), "--json"]));
    assert!(v["mean_error_mm"].is_number(), "{v}");
    assert_eq!(v["per_marker"][2]["mean_error_mm"], Value::Null, "{v}");
    assert_eq!(v["per_marker"][2]["samples"], 0);
    assert_eq!(v["per_marker"][0]["samples"], 30);
    assert!(codes(&v).contains(&"unmeasured_marker".to_owned()), "{v}");
}

/// `text` with each data row (the lines after the X/Y/Z row) given an
/// empty first column, the names row too when `names` is set.
fn with_leading_column(text: &str, names: bool) -> String {
    let lines: Vec<&str> = text.split_inclusive('\n').collect();
    let names_at = lines.iter().position(|l| l.starts_with("Frame#")).unwrap();
    let mut out = String::new();
    for (i, l) in lines.iter().enumerate() {
        if (i > names_at + 1 && !l.trim().is_empty()) || (names && i == names_at) {
            out.push('\t');
        }
        out.push_str(l);
    }
    out
}

#[test]
fn rows_with_an_empty_first_column_read_as_opensim_reads_them() {
    // Made by code (named synthetic), as OpenSim's own IK test file writes.
    let plain = synthetic_trc(&["A", "B"], 12, |f, m| {
        format!("{}\t{}\t{}", f + m, 2 * f + m, 3 * f)
    });
    // And a real fixture's rows edited so, in the test: the bytes on disk
    // stay as recorded.
    let real = String::from_utf8(fixture("opensim-core/hist_walk1.trc")).unwrap();
    for (label, text) in [("synthetic", plain), ("hist_walk1", real)] {
        let original = trc::read(text.as_bytes(), &trc::ReadOptions::default()).unwrap();
        for names in [false, true] {
            let edited = with_leading_column(&text, names);
            let read = trc::read(edited.as_bytes(), &trc::ReadOptions::default())
                .unwrap_or_else(|e| panic!("{label}: {e}"));
            assert_eq!(read.motion.marker_names, original.motion.marker_names);
            assert_eq!(read.motion.frame_numbers, original.motion.frame_numbers);
            assert_eq!(read.motion.times_secs, original.motion.times_secs);
            for (a, b) in read
                .motion
                .positions()
                .iter()
                .zip(original.motion.positions())
            {
                assert!(a == b || (a.is_nan() && b.is_nan()), "{label}");
            }
            assert!(
                read.warnings
                    .iter()
                    .any(|w| w.code == mokey_core::WarningCode::LeadingColumn),
                "{label}"
            );
            // An error's field still counts the empty column.
            let broken = edited.replacen("\t1\t0.00", "\t1\t0.0x", 1);
            if broken != edited {
                let e = trc::read(broken.as_bytes(), &trc::ReadOptions::default()).unwrap_err();
                assert!(e.to_string().contains("field 3"), "{label}: {e}");
            }
        }
        // Some rows with the column and some without: a blank frame number,
        // refused with its line.
        let edited = with_leading_column(&text, false);
        let mut lines: Vec<String> = edited.split_inclusive('\n').map(str::to_owned).collect();
        let last = lines.len() - 1;
        lines[last] = lines[last].trim_start_matches('\t').to_owned();
        let mixed = lines.concat();
        let e = trc::read(mixed.as_bytes(), &trc::ReadOptions::default()).unwrap_err();
        assert!(
            e.to_string()
                .contains(&format!("line {}, field 1", last + 1)),
            "{label}: {e}"
        );
    }
}

#[test]
fn not_a_number_is_missing_where_the_format_allows_it_and_refused_elsewhere() {
    // BVH: no missing values in the format, so `nan` is refused with its
    // line and field.
    let bvh = String::from_utf8(fixture("mass-snu/walk.bvh")).unwrap();
    let at = bvh.find("Frame Time").unwrap();
    let row_start = at + bvh[at..].find('\n').unwrap() + 1;
    let row_line = bvh[..row_start].matches('\n').count() + 1;
    for word in ["nan", "inf", "-infinity"] {
        let mut text = bvh.clone();
        let first = text[row_start..].find(|c: char| c.is_whitespace()).unwrap();
        text.replace_range(row_start..row_start + first, word);
        let path = scratch(&format!("nan_{word}.bvh"));
        std::fs::write(&path, &text).unwrap();
        refused(
            &mokey(&["extract", path.to_str().unwrap()]),
            "nan_",
            &[&format!("line {row_line}, field 1"), word],
        );
    }
    // HTR: its only missing mark is 9999999; `nan` and `inf` are refused.
    let text = walk_as_htr("walk.htr");
    let lines: Vec<&str> = text.lines().collect();
    let data = lines
        .iter()
        .position(|l| l.starts_with("#Beginning of Data"))
        .unwrap();
    let (k, row) = lines
        .iter()
        .enumerate()
        .skip(data)
        .find(|(_, l)| l.split_whitespace().count() == 8 && l.starts_with('1'))
        .unwrap();
    for word in ["nan", "inf"] {
        let mut edited: Vec<String> = lines.iter().map(|l| (*l).to_owned()).collect();
        let mut words: Vec<&str> = row.split_whitespace().collect();
        words[2] = word;
        edited[k] = words.join("\t");
        let path = scratch(&format!("nan_{word}.htr"));
        std::fs::write(&path, edited.join("\n")).unwrap();
        refused(
            &mokey(&["extract", path.to_str().unwrap()]),
            "nan_",
            &[&format!("line {}", k + 1), word],
        );
    }
    // TRC: NaN is OpenSim's missing marker, read as missing; infinity is
    // read as missing too, and said with its line.
    let trc_text = synthetic_trc(&["A", "B"], 5, |f, m| {
        if f == 2 && m == 1 {
            "1\tinf\t2".to_owned()
        } else {
            format!("{}\t{}\t{}", f + m, 1 + m, 2 + f)
        }
    });
    let read = trc::read(trc_text.as_bytes(), &trc::ReadOptions::default()).unwrap();
    assert_eq!(read.motion.missing_count(), 1);
    let w = read
        .warnings
        .iter()
        .find(|w| w.code == mokey_core::WarningCode::NonFinite)
        .unwrap();
    assert!(w.to_string().contains("line 9"), "{w}");
    // C3D: a float coordinate that is not a number is a missing sample
    // (the format has missing samples), said with its byte.
    let c3d = fixture("trc-data-reader/c3d_test_file_02.c3d");
    let clean = mokey_core::c3d::read(&c3d, &mokey_core::c3d::ReadOptions::default()).unwrap();
    assert_eq!(clean.motion.missing_count(), 0);
    let data_start = (usize::from(c3d[16]) | usize::from(c3d[17]) << 8).saturating_sub(1) * 512;
    let mut edited = c3d.clone();
    // The first marker's Y in the first frame (float, little-endian).
    edited[data_start + 4..data_start + 8].copy_from_slice(&f32::NAN.to_le_bytes());
    let read = mokey_core::c3d::read(&edited, &mokey_core::c3d::ReadOptions::default()).unwrap();
    assert_eq!(read.motion.missing_count(), 1);
    assert!(read.motion.position(0, 0).is_none());
    let w = read
        .warnings
        .iter()
        .find(|w| w.code == mokey_core::WarningCode::NonFinite)
        .unwrap();
    assert!(w.to_string().contains(&format!("byte {data_start}")), "{w}");
}

/// A key-frame file's body, DEFLATEd behind the version-4 magic.
fn keyfile(body: &[u8]) -> Vec<u8> {
    let mut out = b"MOKEYKF4".to_vec();
    out.extend_from_slice(&miniz_oxide::deflate::compress_to_vec(body, 6));
    out
}

fn uvar(out: &mut Vec<u8>, mut v: u64) {
    while v >= 0x80 {
        out.push((v as u8 & 0x7f) | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

fn string(out: &mut Vec<u8>, s: &str) {
    out.extend_from_slice(&(s.len() as u32).to_le_bytes());
    out.extend_from_slice(s.as_bytes());
}

/// A one-node body: `frames` frames from frame number `first`, two key
/// frames (the first and the last), and a presence run of `present`.
fn body(frames: u32, first: i64, nodes: u32, present: u64) -> Vec<u8> {
    let mut b = Vec::new();
    b.extend_from_slice(&frames.to_le_bytes());
    b.extend_from_slice(&100.0f64.to_le_bytes());
    b.extend_from_slice(&first.to_le_bytes());
    b.extend_from_slice(&0.0f64.to_le_bytes());
    for s in ["mm", "uniform", "linear", ""] {
        string(&mut b, s);
    }
    b.extend_from_slice(&nodes.to_le_bytes());
    b.push(0);
    string(&mut b, "A");
    b.extend_from_slice(&(-1i32).to_le_bytes());
    b.extend_from_slice(&[0; 24]);
    b.extend_from_slice(&0u32.to_le_bytes()); // centres
    b.extend_from_slice(&2u32.to_le_bytes()); // anchors
    b.extend_from_slice(&2u32.to_le_bytes()); // key anchors
    uvar(&mut b, 0);
    uvar(&mut b, u64::from(frames) - 2);
    b.extend_from_slice(&[0, 0]);
    b.extend_from_slice(&[0; 2 * 3 * 8]); // roots
    b.extend_from_slice(&[0; 2 * 4 * 8]); // the key frames' one node
    uvar(&mut b, 1);
    uvar(&mut b, present);
    b
}

#[test]
fn hostile_key_files_exit_2_before_they_allocate() {
    let out = scratch("hostile.trc");
    let cases: [(&str, Vec<u8>, &[&str]); 5] = [
        ("a small sane file", keyfile(&body(10, 1, 1, 10)), &[]),
        (
            "two billion frames",
            keyfile(&body(0x7fff_fff0, 1, 1, 0x7fff_fff0)),
            &["need about", "--max-memory"],
        ),
        (
            "a billion nodes",
            keyfile(&body(10, 1, 1_000_000_000, 10)),
            &["nodes announced"],
        ),
        (
            "frame numbers that wrap",
            keyfile(&body(10, i64::MAX - 3, 1, 10)),
            &["overflow"],
        ),
        (
            "a mask that covers too few samples",
            keyfile(&body(10, 1, 1, 9)),
            &["presence runs cover 9 samples"],
        ),
    ];
    for (what, bytes, parts) in cases {
        let path = scratch(&format!("{}.mkf", what.replace(' ', "_")));
        std::fs::write(&path, &bytes).unwrap();
        let result = mokey(&[
            "recover",
            path.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ]);
        if parts.is_empty() {
            ok(&result);
            assert_eq!(read_trc(&out).frame_count(), 10, "{what}");
        } else {
            assert!(bytes.len() < 200, "{what}: {} bytes", bytes.len());
            refused(&result, ".mkf", parts);
        }
    }
}

#[test]
fn an_oversized_optimum_is_refused_with_its_estimate() {
    // A 12 000-frame walk, tiled at test time from a real fixture.
    let text = String::from_utf8(fixture("opensim-core/test_walking.trc")).unwrap();
    let lines: Vec<&str> = text.split_inclusive('\n').collect();
    let names_at = lines.iter().position(|l| l.starts_with("Frame#")).unwrap();
    let (head, rows) = lines.split_at(names_at + 2);
    let mut long = head.concat();
    for _ in 0..15 {
        long.extend(rows.iter().copied());
    }
    let path = scratch("tiled_test_walking.trc");
    std::fs::write(&path, long).unwrap();
    let path = path.to_str().unwrap();
    refused(
        &mokey(&["extract", path, "--algorithm", "optimal", "--count", "2"]),
        "tiled_test_walking.trc",
        &[
            "optimal on 12090 frames",
            "would take about",
            "near-optimal",
        ],
    );
    refused(
        &mokey(&[
            "extract",
            path,
            "--algorithm",
            "optimal",
            "--rate",
            "0.05",
            "--max-memory",
            "1M",
        ]),
        "tiled_test_walking.trc",
        &["of memory", "--max-memory", "near-optimal"],
    );
    // The default on the same take stays within both.
    let v = ok(&mokey(&["extract", path, "--json"]));
    assert!(v["mean_error_mm"].is_number());
}

#[test]
fn knobs_out_of_range_exit_2_naming_the_flag() {
    let file = fixtures_dir()
        .join("opensim-core/test_walking.trc")
        .display()
        .to_string();
    let cases: [&[&str]; 14] = [
        &["--algorithm", "cluster3", "--threshold", "NaN"],
        &["--algorithm", "cluster3", "--threshold", "-1"],
        &["--algorithm", "cluster3", "--threshold", "0"],
        &["--rate", "0"],
        &["--rate", "1.5"],
        &["--rate", "inf"],
        &["--count", "1"],
        &["--algorithm", "cluster4", "--curvature-weight", "-2"],
        &["--algorithm", "cluster4", "--torsion-weight", "NaN"],
        &["--algorithm", "cluster3", "--level-weights", "0,0,0"],
        &["--algorithm", "cluster3", "--level-weights", "1,-1"],
        &["--algorithm", "cluster3", "--eta", "0"],
        &["--algorithm", "cluster4", "--smoothing", "125"],
        &["--max-time", "0"],
    ];
    for extra in cases {
        let mut args = vec!["extract", &file];
        args.extend_from_slice(extra);
        let out = mokey(&args);
        assert_eq!(out.status.code(), Some(2), "{extra:?}: {}", stderr(&out));
        assert!(
            stderr(&out).contains(extra[extra.len() - 2]),
            "{extra:?}: {}",
            stderr(&out)
        );
    }
}

#[test]
fn an_htr_no_data_mark_is_a_gap_in_every_output() {
    let text = walk_as_htr("nodata_source.htr");
    // Frame 10 of the first spine segment: Motion Analysis' no-data mark.
    let block = text.find("[Character1_Spine]").unwrap();
    let row = block + text[block..].find("\n10\t").unwrap() + 1;
    let end = row + text[row..].find('\n').unwrap();
    let mut words: Vec<&str> = text[row..end].split('\t').collect();
    words[1] = "9999999";
    let edited = format!("{}{}{}", &text[..row], words.join("\t"), &text[end..]);
    let path = scratch("nodata.htr");
    std::fs::write(&path, edited).unwrap();
    let recovered = scratch("nodata.recovered.trc");
    let v = ok(&mokey(&[
        "extract",
        path.to_str().unwrap(),
        "--recovered-trc",
        recovered.to_str().unwrap(),
        "--json",
    ]));
    assert_eq!(v["mode"], "skeletal");
    let file = mokey_core::htr::read(&std::fs::read(&path).unwrap()).unwrap();
    assert_eq!(file.held.len(), 1);
    let figure = file.articulated();
    let spine = figure
        .names
        .iter()
        .position(|n| n == "Character1_Spine")
        .unwrap();
    // The spine and every joint below it, in frame 10 (index 9) alone.
    let below = |mut j: usize| loop {
        if j == spine {
            return true;
        }
        match figure.parents[j] {
            Some(p) => j = p,
            None => return false,
        }
    };
    let out = read_trc(&recovered);
    let n = figure.joint_count();
    let blanked: usize = (0..n).filter(|&j| below(j)).count();
    assert!(blanked > 10, "{blanked}");
    for f in 0..out.frame_count() {
        for j in 0..n {
            assert_eq!(
                out.position(f, j).is_none(),
                f == 9 && below(j),
                "frame {f}, {}",
                figure.names[j]
            );
        }
    }
    assert_eq!(v["measured_samples"], out.frame_count() * n - blanked);
    // Converted again, the HTR keeps the mark where the gap starts, and a
    // BVH (which has no missing values) says what it holds instead.
    let again = scratch("nodata.again.htr");
    ok(&mokey(&[
        "convert",
        path.to_str().unwrap(),
        again.to_str().unwrap(),
    ]));
    let back = mokey_core::htr::read(&std::fs::read(&again).unwrap()).unwrap();
    assert_eq!(back.held, [(9, spine)]);
    let bvh = scratch("nodata.bvh");
    let out = mokey(&["convert", path.to_str().unwrap(), bvh.to_str().unwrap()]);
    ok(&out);
    assert!(
        stderr(&out).contains("BVH has no missing values"),
        "{}",
        stderr(&out)
    );
}
