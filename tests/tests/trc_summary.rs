//! `mokey info` reads a TRC without keeping its positions (`SummaryParser`:
//! rows of plain decimals checked on byte masks, every other row as the
//! reader reads it) and reads again only the rows tree inference samples.
//! Its answer must be the full read's: the same counts, missing samples per
//! marker, frame and time columns, warnings with their lines, first error,
//! and tree. Checked on every TRC fixture (as written, with zeros as gaps,
//! and tiled past the 1 000 frames inference samples), on every input of
//! the fuzz corpus, and on generated rows mixing every kind of field.
#![expect(clippy::unwrap_used, reason = "tests")]

use mokey_core::load::{Info, LoadOptions};
use mokey_core::trc::{self, ReadOptions};
use mokey_tests::{fixture, trc_fixtures};
use proptest::prelude::*;

/// The summary against the full read, field by field; `Err` with the first
/// difference.
fn compare(bytes: &[u8], options: ReadOptions) -> Result<(), String> {
    let full = trc::read(bytes, &options);
    let summary = trc::summarize(bytes, &options);
    let (full, summary) = match (full, summary) {
        (Ok(f), Ok(s)) => (f, s),
        (Err(a), Err(b)) if a == b => return Ok(()),
        (a, b) => {
            return Err(format!(
                "the full read gives {:?}, the summary {:?}",
                a.err(),
                b.err()
            ));
        }
    };
    let m = &full.motion;
    let check = |what: &str, a: String, b: String| {
        if a == b {
            Ok(())
        } else {
            Err(format!("{what}: full {a} / summary {b}"))
        }
    };
    check(
        "names",
        format!("{:?}", m.marker_names),
        format!("{:?}", summary.marker_names),
    )?;
    check(
        "frames",
        format!("{:?}", m.frame_numbers),
        format!("{:?}", summary.frame_numbers),
    )?;
    let bits = |v: &[f64]| format!("{:?}", v.iter().map(|x| x.to_bits()).collect::<Vec<_>>());
    check("times", bits(&m.times_secs), bits(&summary.times_secs))?;
    check(
        "rate",
        m.frame_rate_hz.to_bits().to_string(),
        summary.frame_rate_hz.to_bits().to_string(),
    )?;
    check(
        "units",
        format!("{:?}", m.units),
        format!("{:?}", summary.units),
    )?;
    check(
        "missing",
        format!("{:?}", m.missing_per_marker()),
        format!("{:?}", summary.missing_per_marker),
    )?;
    check(
        "header",
        format!("{:?}", m.trc_header),
        format!("{:?}", summary.trc_header),
    )?;
    check(
        "hierarchy",
        format!("{:?}", full.hierarchy),
        format!("{:?}", summary.hierarchy),
    )?;
    check(
        "warnings",
        format!("{:?}", full.warnings),
        format!("{:?}", summary.warnings),
    )?;
    // Each offset is a line's start, in order, and that line is not blank.
    let mut last = None;
    for (k, &o) in summary.row_offsets.iter().enumerate() {
        let o = usize::try_from(o).unwrap();
        let at_start = o == 0 || bytes.get(o - 1) == Some(&b'\n');
        let blank = bytes[o..]
            .iter()
            .take_while(|&&c| c != b'\n')
            .all(u8::is_ascii_whitespace);
        if !at_start || blank || last.is_some_and(|l| l >= o) {
            return Err(format!("row {k}'s offset {o} is not its line's start"));
        }
        last = Some(o);
    }
    if summary.row_offsets.len() != summary.frame_count() {
        return Err("an offset per row".to_owned());
    }
    // And the info, tree included, is the loaded file's.
    let loaded = mokey_core::load("x.trc", bytes, None, &LoadOptions { trc: options });
    let lines = summary.row_lines(bytes, &summary.sampled_rows());
    let info = Info::of_summary(summary, &lines, None);
    match (loaded, info) {
        (Ok(l), Ok(i)) => {
            let a = Info::of(&l);
            check("info", format!("{a:?}"), format!("{i:?}"))
        }
        (Err(a), Err(b)) => check("load error", a.to_string(), b.to_string()),
        (a, b) => Err(format!(
            "load gives {:?}, the summary's info {:?}",
            a.err(),
            b.err()
        )),
    }
}

/// The fixture's data rows repeated until there are `frames`, frame numbers
/// and times rewritten, text otherwise as written (what bench-peers does).
fn tiled_text(bytes: &[u8], frames: usize) -> Vec<u8> {
    let text = String::from_utf8_lossy(bytes);
    let lines: Vec<&str> = text.split('\n').collect();
    let names_at = lines.iter().position(|l| l.starts_with("Frame#")).unwrap();
    let head = &lines[..names_at + 2];
    let rows: Vec<&str> = lines[names_at + 2..]
        .iter()
        .copied()
        .filter(|l| !l.trim().is_empty())
        .collect();
    let mut out = head.join("\n");
    out.push('\n');
    let mut frame = 0;
    while frame < frames {
        for r in &rows {
            let mut fields: Vec<String> = r.split('\t').map(str::to_owned).collect();
            if fields.len() < 2 {
                continue;
            }
            fields[0] = (frame + 1).to_string();
            fields[1] = format!("{:.6}", frame as f64 / 100.0);
            out.push_str(&fields.join("\t"));
            out.push('\n');
            frame += 1;
        }
    }
    out.into_bytes()
}

#[test]
fn every_fixture_summarises_as_it_reads() {
    let mut checked = 0;
    for name in trc_fixtures() {
        let bytes = fixture(&name);
        for zeros_are_missing in [false, true] {
            let options = ReadOptions { zeros_are_missing };
            compare(&bytes, options).unwrap_or_else(|e| panic!("{name} {options:?}: {e}"));
        }
        checked += 1;
    }
    assert!(checked >= 18, "only {checked} fixtures");
}

#[test]
fn long_takes_summarise_as_they_read() {
    // Past 1 000 frames inference samples rows: those rows must be read
    // again from their offsets and give the full read's tree.
    for name in [
        "opensim-core/test_walking.trc",
        "opensim-core/dataWithNaNsWithSpaces.trc",
        "bmc/static_run.trc",
        "opensim-core/gait10dof18musc_walk_CRLF_line_ending.trc",
        "trc-data-reader/test_file_06_2tab_one_space.trc",
    ] {
        let bytes = tiled_text(&fixture(name), 2_500);
        for zeros_are_missing in [false, true] {
            let options = ReadOptions { zeros_are_missing };
            compare(&bytes, options).unwrap_or_else(|e| panic!("{name} tiled {options:?}: {e}"));
        }
        let summary = trc::summarize(&bytes, &ReadOptions::default()).unwrap();
        assert!(summary.frame_count() >= 2_500, "{name}");
        assert_eq!(summary.sampled_rows().len(), 1000, "{name}");
    }
}

#[test]
fn the_fuzz_corpus_summarises_as_it_reads() {
    let mut checked = 0;
    for (path, bytes) in mokey_tests::fuzz_corpus("trc") {
        let options = ReadOptions {
            zeros_are_missing: bytes.first().is_some_and(|b| b & 1 == 1),
        };
        compare(&bytes, options).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        checked += 1;
    }
    assert!(checked >= 100, "only {checked} corpus inputs");
}

/// One field of a generated row: every kind the scan takes and every kind
/// it must leave to the reader.
fn field() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => (-99_999i64..99_999, 0u32..6).prop_map(|(v, d)| {
            if d == 0 { v.to_string() } else { format!("{:.*}", d as usize, v as f64 / 10f64.powi(d as i32)) }
        }),
        2 => Just("0".to_owned()),
        1 => prop::sample::select(vec!["0.000", "-0", "-0.0", "00", ".0", "0.", "-.0", "000.000"]).prop_map(str::to_owned),
        2 => Just(String::new()),
        1 => prop::sample::select(vec![
            "1.5e3", "NaN", "nan", " 12.5", "12.5 ", "-", ".", "-.", "1.2.3", "--1", "1-2", "+3",
            "12345678901234567890", "1234567890123456789012", "0.000000000000000000001",
            "-1234567.12345678901", "inf", "1,5", "x",
        ]).prop_map(str::to_owned),
        // Past an f64's range: infinite, and a non-zero digit that rounds to 0.
        1 => prop::sample::select(vec![0usize, 1]).prop_map(|k| {
            if k == 0 { "9".repeat(400) } else { format!("0.{}1", "0".repeat(400)) }
        }),
    ]
}

fn rows_text() -> impl Strategy<Value = (usize, Vec<Vec<String>>)> {
    (1usize..6).prop_flat_map(|markers| {
        let row =
            proptest::collection::vec(field(), (3 * markers).saturating_sub(2)..3 * markers + 3);
        (Just(markers), proptest::collection::vec(row, 1..12))
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2048))]

    #[test]
    fn generated_rows_summarise_as_they_read((markers, rows) in rows_text(), zeros in any::<bool>()) {
        let names: Vec<String> = (0..markers).map(|m| format!("M{m}")).collect();
        let mut text = format!(
            "PathFileType\t4\t(X/Y/Z)\tg.trc\nDataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\n100\t100\t{}\t{markers}\tmm\nFrame#\tTime\t{}\n\t\t{}\n",
            rows.len(),
            names.join("\t\t\t"),
            (1..=markers).map(|k| format!("X{k}\tY{k}\tZ{k}")).collect::<Vec<_>>().join("\t"),
        );
        for (k, row) in rows.iter().enumerate() {
            text.push_str(&format!("{}\t{:.2}\t{}\n", k + 1, k as f64 / 100.0, row.join("\t")));
        }
        let options = ReadOptions { zeros_are_missing: zeros };
        if let Err(e) = compare(text.as_bytes(), options) {
            prop_assert!(false, "{}\n{}", e, text);
        }
    }
}
