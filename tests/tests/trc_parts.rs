//! Reading the data rows in parts (what `mokey` does on two threads for a
//! long take) gives exactly what reading them in one go gives: the same
//! motion bit for bit, the same warnings with the same line numbers, the
//! same first error. Checked on every TRC fixture at many cut points and on
//! every input of the fuzz corpus.
#![expect(clippy::unwrap_used, reason = "tests")]

use mokey_core::trc::{self, Parser, ReadOptions, TrcFile};
use mokey_core::{Motion, ParseError};
use mokey_tests::{fixture, trc_fixtures};

/// Feeds the header line by line until the parser is in the data; returns
/// the parser and how many bytes it took, or `None` if it never gets there.
fn through_header(bytes: &[u8], options: ReadOptions) -> Option<(Parser, usize)> {
    let mut parser = Parser::new(options, Some(bytes.len()));
    let mut at = 0;
    while !parser.in_data() {
        let end = memchr_nl(&bytes[at..])? + at + 1;
        parser.feed(&bytes[at..end]).ok()?;
        at = end;
    }
    Some((parser, at))
}

fn memchr_nl(b: &[u8]) -> Option<usize> {
    b.iter().position(|&c| c == b'\n')
}

/// Reads `bytes` with the data after the header cut at `cuts` (offsets into
/// the data, each at a line start), every part fed separately.
fn read_in_parts(
    bytes: &[u8],
    options: ReadOptions,
    cuts: &[usize],
) -> Option<Result<TrcFile, ParseError>> {
    let (mut main, start) = through_header(bytes, options)?;
    let data = &bytes[start..];
    let mut bounds = vec![0];
    bounds.extend_from_slice(cuts);
    bounds.push(data.len());
    if let Err(e) = main.feed(&data[bounds[0]..bounds[1]]) {
        return Some(Err(e));
    }
    for w in bounds[1..].windows(2) {
        let mut part = main.part(Some(w[1] - w[0])).unwrap();
        // Feed each part in two chunks, cut anywhere, and hand the first
        // chunk's complete lines over before the second (as a worker thread
        // passes its rows on in batches), so carried lines are exercised.
        let mid = w[0] + (w[1] - w[0]) / 2;
        if let Err(e) = part.feed(&data[w[0]..mid]) {
            return Some(Err(main.part_error(e)));
        }
        let done = part.take_part(None).unwrap();
        if let Err(e) = main.append(done) {
            return Some(Err(e));
        }
        if let Err(e) = part.feed(&data[mid..w[1]]) {
            return Some(Err(main.part_error(e)));
        }
        if let Err(e) = main.append(part) {
            return Some(Err(e));
        }
    }
    Some(main.finish())
}

fn same(label: &str, a: &Result<TrcFile, ParseError>, b: &Result<TrcFile, ParseError>) {
    match (a, b) {
        (Ok(a), Ok(b)) => {
            let (ma, mb) = (&a.motion, &b.motion);
            assert_eq!(ma.marker_names, mb.marker_names, "{label}");
            assert_eq!(ma.frame_numbers, mb.frame_numbers, "{label}");
            assert_eq!(
                format!("{:?}", a.warnings),
                format!("{:?}", b.warnings),
                "{label}"
            );
            assert_eq!(
                format!("{:?}", a.hierarchy),
                format!("{:?}", b.hierarchy),
                "{label}"
            );
            assert_eq!(
                ma.frame_rate_hz.to_bits(),
                mb.frame_rate_hz.to_bits(),
                "{label}"
            );
            assert_eq!(
                format!("{:?}", ma.units),
                format!("{:?}", mb.units),
                "{label}"
            );
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&ma.times_secs), bits(&mb.times_secs), "{label}");
            let pa: Vec<[u64; 3]> = ma
                .positions()
                .iter()
                .map(|p| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()])
                .collect();
            let pb: Vec<[u64; 3]> = mb
                .positions()
                .iter()
                .map(|p| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()])
                .collect();
            assert!(pa == pb, "{label}: positions differ");
            // The counts the reader kept as it went are the counts.
            for m in [ma, mb] {
                let recount = Motion::new(
                    m.marker_names.clone(),
                    m.frame_rate_hz,
                    m.units.clone(),
                    m.frame_numbers.clone(),
                    m.times_secs.clone(),
                    m.positions().to_vec(),
                );
                assert_eq!(
                    m.missing_per_marker(),
                    recount.missing_per_marker(),
                    "{label}"
                );
            }
        }
        (Err(a), Err(b)) => assert_eq!(a, b, "{label}"),
        (a, b) => panic!(
            "{label}: one read succeeded and the other failed: {:?} / {:?}",
            a.as_ref().err(),
            b.as_ref().err()
        ),
    }
}

/// Line starts in the data after the header.
fn line_starts(bytes: &[u8], options: ReadOptions) -> Option<(usize, Vec<usize>)> {
    let (_, start) = through_header(bytes, options)?;
    let data = &bytes[start..];
    let starts = data
        .iter()
        .enumerate()
        .filter(|(_, c)| **c == b'\n')
        .map(|(i, _)| i + 1)
        .filter(|&i| i < data.len())
        .collect();
    Some((start, starts))
}

#[test]
fn every_fixture_reads_the_same_in_parts() {
    let options = ReadOptions::default();
    let mut checked = 0;
    for name in trc_fixtures() {
        let bytes = fixture(&name);
        let whole = trc::read(&bytes, &options);
        let Some((_, starts)) = line_starts(&bytes, options) else {
            continue;
        };
        if starts.is_empty() {
            continue;
        }
        // Up to 25 cuts spread over the data, plus every cut next to a
        // blank line (where runs of blank lines must join across parts).
        let step = (starts.len() / 25).max(1);
        let mut cuts: Vec<usize> = starts.iter().step_by(step).copied().collect();
        let (_, start) = through_header(&bytes, options).unwrap();
        let data = &bytes[start..];
        for (k, &s) in starts.iter().enumerate() {
            let next = starts.get(k + 1).copied().unwrap_or(data.len());
            let blank = data[s..next].iter().all(u8::is_ascii_whitespace);
            if blank {
                cuts.push(s);
                cuts.push(next.min(starts.last().copied().unwrap_or(s)));
            }
        }
        cuts.sort_unstable();
        cuts.dedup();
        for &cut in &cuts {
            let parts = read_in_parts(&bytes, options, &[cut]).unwrap();
            same(&format!("{name} cut at {cut}"), &whole, &parts);
        }
        // Three parts: first, middle and last cut.
        if cuts.len() >= 2 {
            let two = [cuts[0], cuts[cuts.len() / 2].max(cuts[0])];
            let mut two = two.to_vec();
            two.dedup();
            let parts = read_in_parts(&bytes, options, &two).unwrap();
            same(&format!("{name} cut at {two:?}"), &whole, &parts);
        }
        checked += 1;
    }
    assert!(checked >= 15, "only {checked} fixtures checked");
}

#[test]
fn blank_line_runs_and_errors_keep_their_lines_across_parts() {
    let text = "PathFileType\t4\t(X/Y/Z)\tt.trc\n\
DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\n\
100\t100\t4\t1\tmm\n\
Frame#\tTime\tA\n\
\t\tX1\tY1\tZ1\n\
1\t0.00\t1\t2\t3\n\
\n\
\n\
2\t0.01\t1\t2\t3\n\
\n\
3\t0.02\t1\t2\t3\n\
4\t0.03\t1\tx\t3\n";
    let options = ReadOptions::default();
    let whole = trc::read(text.as_bytes(), &options);
    let err = whole.as_ref().unwrap_err();
    assert!(err.to_string().contains("line 12"), "{err}");
    let (_, starts) = line_starts(text.as_bytes(), options).unwrap();
    for a in 0..starts.len() {
        for b in a + 1..starts.len() {
            let parts = read_in_parts(text.as_bytes(), options, &[starts[a], starts[b]]).unwrap();
            same(&format!("cuts {a} {b}"), &whole, &parts);
        }
    }
    // Without the bad row: two runs of blank lines, at lines 7 and 10.
    let good = text.replace("4\t0.03\t1\tx\t3\n", "4\t0.03\t1\t2\t3\n");
    let whole = trc::read(good.as_bytes(), &options);
    let warnings = format!("{:?}", whole.as_ref().unwrap().warnings);
    assert!(warnings.contains("lines 7, 10"), "{warnings}");
    let (_, starts) = line_starts(good.as_bytes(), options).unwrap();
    for a in 0..starts.len() {
        for b in a + 1..starts.len() {
            let parts = read_in_parts(good.as_bytes(), options, &[starts[a], starts[b]]).unwrap();
            same(&format!("good cuts {a} {b}"), &whole, &parts);
        }
    }
}

#[test]
fn the_fuzz_corpus_reads_the_same_in_parts() {
    let mut checked = 0;
    for (path, bytes) in mokey_tests::fuzz_corpus("trc") {
        let options = ReadOptions {
            zeros_are_missing: bytes.first().is_some_and(|b| b & 1 == 1),
        };
        let Some((_, starts)) = line_starts(&bytes, options) else {
            continue;
        };
        let whole = trc::read(&bytes, &options);
        let label = path.display().to_string();
        for cut in [starts.first(), starts.get(starts.len() / 2), starts.last()]
            .into_iter()
            .flatten()
        {
            let parts = read_in_parts(&bytes, options, &[*cut]).unwrap();
            same(&format!("{label} cut at {cut}"), &whole, &parts);
        }
        checked += 1;
    }
    assert!(
        checked >= 100,
        "only {checked} corpus inputs reach the data"
    );
}
