//! The TRC reader and writer on every real fixture, checked against an
//! independent reading of the same text (`fixtures/expectations.json`).

use mokey_core::trc::{self, ReadOptions, WriteOptions};
use mokey_core::{Location, Motion, WarningCode};
use mokey_tests::{fixture, json, trc_fixtures};
use serde_json::Value;

fn read(name: &str, zeros_are_missing: bool) -> trc::TrcFile {
    trc::read(&fixture(name), &ReadOptions { zeros_are_missing })
        .unwrap_or_else(|e| panic!("{name}: {e}"))
}

#[test]
fn every_trc_fixture_has_expectations() {
    let expectations = json("expectations.json");
    let files = trc_fixtures();
    assert!(
        files.len() >= 20,
        "expected the 20 TRC fixtures, found {}",
        files.len()
    );
    for name in &files {
        assert!(
            expectations.get(name).is_some(),
            "{name}: not in expectations.json (run scripts/fixture-expectations.py)"
        );
    }
}

#[test]
fn counts_names_rate_units_and_times_match_the_text() {
    let expectations = json("expectations.json");
    for name in trc_fixtures() {
        let e = &expectations[&name];
        let file = read(&name, false);
        let m = &file.motion;
        let n = |k: &str| e[k].as_u64().unwrap_or_else(|| panic!("{name}: {k}")) as usize;
        assert_eq!(m.frame_count(), n("frames"), "{name}: frames");
        assert_eq!(m.marker_count(), n("markers"), "{name}: markers");
        assert_eq!(m.missing_count(), n("missing"), "{name}: missing");
        assert_eq!(
            m.marker_names.first().map(String::as_str),
            e["names_first"].as_str(),
            "{name}: first name"
        );
        assert_eq!(m.frame_rate_hz, e["rate"].as_f64().unwrap(), "{name}: rate");
        assert_eq!(m.units.name, e["units"].as_str().unwrap(), "{name}: units");
        assert_eq!(
            m.frame_numbers[0],
            e["first_frame_number"].as_i64().unwrap(),
            "{name}: first frame number"
        );
        assert_eq!(
            m.times_secs[0],
            e["first_time"].as_f64().unwrap(),
            "{name}: first time"
        );
        assert_eq!(
            *m.times_secs.last().unwrap(),
            e["last_time"].as_f64().unwrap(),
            "{name}: last time"
        );
        assert!(
            m.units.metres_per_unit().is_some(),
            "{name}: units {} not understood",
            m.units.name
        );
    }
}

#[test]
fn positions_match_the_text_by_value() {
    let expectations = json("expectations.json");
    let mut checked = 0;
    for name in trc_fixtures() {
        let m = read(&name, false).motion;
        for s in expectations[&name]["samples"].as_array().unwrap() {
            let frame = s["frame"].as_u64().unwrap() as usize;
            let marker = m.marker_index(s["marker"].as_str().unwrap()).unwrap();
            let text: Vec<f64> = s["text"]
                .as_array()
                .unwrap()
                .iter()
                .map(|t: &Value| t.as_str().unwrap().trim().parse::<f64>().unwrap())
                .collect();
            let p = m.position(frame, marker).unwrap_or_else(|| {
                panic!(
                    "{name}: frame {frame} marker {marker} should be present (line {})",
                    s["line"]
                )
            });
            assert_eq!(
                [p.x, p.y, p.z],
                [text[0], text[1], text[2]],
                "{name}: line {}",
                s["line"]
            );
            checked += 1;
        }
    }
    assert!(checked >= 55, "only {checked} positions checked");
}

#[test]
fn zeros_become_missing_only_when_asked() {
    let expectations = json("expectations.json");
    for name in [
        "opensim-core/test_walking.trc",
        "trc-data-reader/test_file_06_2tab_one_space.trc",
    ] {
        let e = &expectations[name];
        let zeros = e["zero_samples"].as_u64().unwrap() as usize;
        assert!(zeros > 0, "{name}: the fixture has zero samples");
        let kept = read(name, false);
        let dropped = read(name, true);
        assert_eq!(
            kept.motion.missing_count(),
            e["missing"].as_u64().unwrap() as usize
        );
        assert_eq!(
            dropped.motion.missing_count(),
            kept.motion.missing_count() + zeros,
            "{name}"
        );
        assert!(
            kept.warnings
                .iter()
                .any(|w| w.code == WarningCode::ZeroSamples)
        );
    }
}

#[test]
fn quirks_are_reported_as_warnings() {
    let expected = json("warnings.json");
    for (name, codes) in expected.as_object().unwrap() {
        if name.starts_with('_') {
            continue;
        }
        let file = read(name, false);
        let got: Vec<&str> = file.warnings.iter().map(|w| w.code.as_str()).collect();
        for code in codes.as_array().unwrap() {
            let code = code.as_str().unwrap();
            assert!(
                got.contains(&code),
                "{name}: expected warning {code}, got {got:?}"
            );
        }
    }
}

#[test]
fn warnings_name_the_line_where_they_have_one() {
    let file = read("opensim-core/walk_free_01.trc", false);
    let w = file
        .warnings
        .iter()
        .find(|w| w.code == WarningCode::HeaderFrameCount)
        .unwrap();
    assert_eq!(
        w.location,
        Some(Location::Line {
            line: 3,
            field: None
        })
    );
    assert!(
        w.message.contains("900") && w.message.contains("73"),
        "{}",
        w.message
    );

    let file = read("trc-data-reader/test_file_03.trc", false);
    let w = file
        .warnings
        .iter()
        .find(|w| w.code == WarningCode::ExtraColumns)
        .unwrap();
    assert_eq!(
        w.location,
        Some(Location::Line {
            line: 8,
            field: None
        }),
        "{w}"
    );
}

#[test]
fn duplicate_names_are_made_unique() {
    let m = read("bmc/walk.trc", false).motion;
    let mut names = m.marker_names.clone();
    names.sort();
    names.dedup();
    assert_eq!(names.len(), m.marker_count());
    assert!(m.marker_index("V_R.TT").is_some() && m.marker_index("V_R.TT_2").is_some());
}

#[test]
fn nan_in_every_spelling_is_missing() {
    // Line 8 of this file spells NaN five ways; "thigh" is never present.
    let m = read("opensim-core/dataWithNaNsOfDifferentCases.trc", false).motion;
    let thigh = m.marker_index("thigh").unwrap();
    assert!((0..m.frame_count()).all(|f| m.position(f, thigh).is_none()));
    assert_eq!(m.missing_count(), 5);
}

fn assert_same(a: &Motion, b: &Motion, name: &str) {
    assert_eq!(a.marker_names, b.marker_names, "{name}: names");
    assert_eq!(a.frame_rate_hz, b.frame_rate_hz, "{name}: rate");
    assert_eq!(a.units, b.units, "{name}: units");
    assert_eq!(a.frame_numbers, b.frame_numbers, "{name}: frame numbers");
    assert_eq!(a.times_secs, b.times_secs, "{name}: times");
    for (i, (p, q)) in a.positions().iter().zip(b.positions()).enumerate() {
        let same = (p.is_nan() && q.is_nan()) || p == q;
        assert!(same, "{name}: sample {i}: {p} vs {q}");
    }
}

#[test]
fn write_then_read_is_the_identity_on_every_fixture() {
    for name in trc_fixtures() {
        let original = read(&name, false).motion;
        let text = trc::write(&original, &WriteOptions::default());
        let back = trc::read(text.as_bytes(), &ReadOptions::default())
            .unwrap_or_else(|e| panic!("{name}: written file does not read: {e}"));
        assert_same(&original, &back.motion, &name);
        // What we write is tidy: no warnings about its shape.
        let shape: Vec<_> = back
            .warnings
            .iter()
            .filter(|w| {
                !matches!(
                    w.code,
                    WarningCode::MissingSamples
                        | WarningCode::EmptyMarker
                        | WarningCode::TimeSteps
                        | WarningCode::FrameNumbers
                        | WarningCode::ZeroSamples
                )
            })
            .collect();
        assert!(shape.is_empty(), "{name}: {shape:?}");
    }
}

#[test]
fn written_files_have_the_opensim_layout() {
    let m = read("opensim-core/exampleFormat.trc", false).motion;
    let text = trc::write(&m, &WriteOptions::default());
    let lines: Vec<&str> = text.split('\n').collect();
    assert_eq!(lines[0], "PathFileType\t4\t(X/Y/Z)\texample.trc");
    assert_eq!(
        lines[1],
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames"
    );
    assert_eq!(lines[2], "100\t100\t5\t3\tm\t100\t1\t5");
    assert_eq!(
        lines[3],
        "Frame#\tTime\tmarker1\t\t\tmarker2\t\t\tmarker3\t\t"
    );
    assert_eq!(lines[4], "\t\tX1\tY1\tZ1\tX2\tY2\tZ2\tX3\tY3\tZ3");
    assert_eq!(lines[5], "");
    // Frame 1 has marker1 blank in the original: blank fields, not NaN.
    assert_eq!(
        lines[6],
        "1\t0.01\t\t\t\t-0.152\t0.245\t-1.71\t-0.0517\t0.305\t-1.7"
    );
    assert!(!text.contains('\r'));
}

#[test]
fn fixed_decimals_round_to_the_written_precision() {
    let original = read("opensim-core/test_walking.trc", false).motion;
    let text = trc::write(
        &original,
        &WriteOptions {
            decimals: Some(3),
            ..WriteOptions::default()
        },
    );
    let back = trc::read(text.as_bytes(), &ReadOptions::default())
        .unwrap()
        .motion;
    for (p, q) in original.positions().iter().zip(back.positions()) {
        assert!((*p - *q).abs().max_element() <= 0.0005 + 1e-9, "{p} vs {q}");
    }
}
