//! Bad input: a clear error naming the line and the field, never a panic.
//! The bad files are real fixtures with one thing broken on purpose.
#![expect(
    clippy::unwrap_used,
    reason = "helpers outside #[test] fns fail loudly too"
)]

use mokey_core::Location;
use mokey_core::trc::{self, ReadOptions};
use mokey_tests::fixture;

fn text(name: &str) -> String {
    String::from_utf8(fixture(name)).unwrap()
}

fn read_str(s: &str) -> Result<trc::TrcFile, mokey_core::ParseError> {
    trc::read(s.as_bytes(), &ReadOptions::default())
}

#[test]
fn a_bad_number_names_line_field_and_marker() {
    let original = text("opensim-core/exampleFormat.trc");
    let broken = original.replacen("0.0745", "0.07x45", 1);
    let err = read_str(&broken).unwrap_err();
    // Line 7 is frame 2; field 4 is marker1's Y.
    assert_eq!(
        err.location,
        Location::Line {
            line: 7,
            field: Some(4)
        }
    );
    assert_eq!(
        err.to_string(),
        "line 7, field 4: expected a number for marker marker1 Y, found \"0.07x45\""
    );
}

#[test]
fn a_bad_frame_number_or_time_is_named() {
    let original = text("opensim-core/exampleFormat.trc");
    let err = read_str(&original.replacen("\n3\t0.03", "\nthree\t0.03", 1)).unwrap_err();
    assert_eq!(
        err.location,
        Location::Line {
            line: 8,
            field: Some(1)
        }
    );
    assert!(err.message.contains("frame number"), "{err}");
    let err = read_str(&original.replacen("\n3\t0.03", "\n3\tsoon", 1)).unwrap_err();
    assert_eq!(
        err.location,
        Location::Line {
            line: 8,
            field: Some(2)
        }
    );
    assert!(err.message.contains("time"), "{err}");
}

#[test]
fn not_a_trc_file() {
    let err = read_str("").unwrap_err();
    assert_eq!(err.location, Location::File);
    let err = read_str("HIERARCHY\nROOT Hips\n").unwrap_err();
    assert_eq!(
        err.location,
        Location::Line {
            line: 1,
            field: None
        }
    );
    assert!(err.message.contains("PathFileType"), "{err}");
}

#[test]
fn a_header_cut_short_says_what_was_expected() {
    let original = text("opensim-core/exampleFormat.trc");
    let lines: Vec<&str> = original.lines().collect();
    for keep in 1..4 {
        let cut = lines[..keep].join("\n");
        let err = read_str(&cut).unwrap_err();
        assert!(err.message.contains("expected"), "kept {keep} lines: {err}");
    }
}

#[test]
fn no_data_rate_anywhere_is_an_error() {
    let original = text("opensim-core/exampleFormat.trc");
    let broken = original.replacen("100\t100\t5", "fast\t100\t5", 1);
    // The time column still gives the rate: a warning, not an error.
    let file = read_str(&broken).unwrap();
    assert!((file.motion.frame_rate_hz - 100.0).abs() < 1e-6);
    // One frame has no steps to take the rate from.
    let one_frame: String = broken.lines().take(6).collect::<Vec<_>>().join("\n");
    let err = read_str(&one_frame).unwrap_err();
    assert_eq!(
        err.location,
        Location::Line {
            line: 3,
            field: None
        }
    );
}

#[test]
fn every_prefix_of_a_real_file_reads_or_errs_without_panicking() {
    let bytes = fixture("trc-data-reader/test_file_05.trc");
    for end in 0..bytes.len() {
        let _ = trc::read(&bytes[..end], &ReadOptions::default());
    }
}

#[test]
fn a_row_read_twice_counts_its_zero_samples_once() {
    // Row 1 has a (0, 0, 0) sample and then a partial one, so the fast path
    // gives up on it after counting the zeros and the general path reads it
    // again: the zeros must be counted once, in both option settings.
    let text = "PathFileType\t4\t(X/Y/Z)\tz.trc\n\
DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\n\
100\t100\t2\t2\tmm\n\
Frame#\tTime\tA\t\t\tB\n\
\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n\
1\t0\t0\t0\t0\t1\t\t3\n\
2\t0.01\t0\t0\t0\t1\t2\t3\n";
    for zeros_are_missing in [false, true] {
        let file = trc::read(text.as_bytes(), &ReadOptions { zeros_are_missing }).unwrap();
        let zeros = file
            .warnings
            .iter()
            .find(|w| w.code == mokey_core::WarningCode::ZeroSamples)
            .unwrap();
        assert!(zeros.message.starts_with("2 samples"), "{}", zeros.message);
        let expected: &[usize] = if zeros_are_missing { &[2, 1] } else { &[0, 1] };
        assert_eq!(file.motion.missing_per_marker(), expected);
    }
}
