//! The TRC reader.

use glam::DVec3;

use crate::motion::{MISSING, Motion, TrcHeaderInfo, Units};
use crate::report::{LineTally, ParseError, Warning, WarningCode};
use crate::skeleton::HierarchyEntry;

/// Choices the file cannot settle by itself.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ReadOptions {
    /// Treat a sample written as exactly (0, 0, 0) as missing. Some exporters
    /// (MATLAB scripts, old Vicon tools) write zeros for gaps; a real marker
    /// can sit at the origin too, so this is the user's call.
    pub zeros_are_missing: bool,
}

/// A read TRC file: the motion, the thesis' hierarchy extension when the
/// header had one, and everything odd that was noticed.
#[derive(Clone, Debug)]
pub struct TrcFile {
    pub motion: Motion,
    /// `Child Parent` lines found in the header (thesis §8.1); empty if none.
    pub hierarchy: Vec<HierarchyEntry>,
    pub warnings: Vec<Warning>,
}

/// Reads a TRC file from its bytes.
///
/// # Errors
/// A [`ParseError`] naming the line (and field) where the file stops making
/// sense, and what was expected there.
pub fn read(bytes: &[u8], options: &ReadOptions) -> Result<TrcFile, ParseError> {
    Reader::new(bytes, *options).read()
}

/// Lines with their 1-based numbers, `\r` stripped from the end.
struct Lines<'a> {
    bytes: &'a [u8],
    pos: usize,
    number: usize,
}

impl<'a> Lines<'a> {
    fn next_line(&mut self) -> Option<(usize, &'a [u8])> {
        if self.pos >= self.bytes.len() {
            return None;
        }
        let rest = &self.bytes[self.pos..];
        let (line, advance) = match memchr::memchr(b'\n', rest) {
            Some(i) => (&rest[..i], i + 1),
            None => (rest, rest.len()),
        };
        self.pos += advance;
        self.number += 1;
        let mut end = line.len();
        while end > 0 && line[end - 1] == b'\r' {
            end -= 1;
        }
        Some((self.number, &line[..end]))
    }

    fn peek_line(&self) -> Option<(usize, &'a [u8])> {
        let mut copy = Lines {
            bytes: self.bytes,
            pos: self.pos,
            number: self.number,
        };
        copy.next_line()
    }

    fn remaining(&self) -> usize {
        self.bytes.len() - self.pos
    }
}

fn is_blank(line: &[u8]) -> bool {
    line.iter().all(u8::is_ascii_whitespace)
}

fn trim_spaces(mut s: &[u8]) -> &[u8] {
    while let [b' ' | b'\r' | b'\x0b' | b'\x0c', rest @ ..] = s {
        s = rest;
    }
    while let [rest @ .., b' ' | b'\r' | b'\x0b' | b'\x0c'] = s {
        s = rest;
    }
    s
}

/// Splits a line into fields: at tabs when it has any (so blank fields mean
/// something), otherwise at runs of whitespace. Fields are trimmed of spaces.
fn split_fields(line: &[u8]) -> Vec<&[u8]> {
    if memchr::memchr(b'\t', line).is_some() {
        line.split(|&b| b == b'\t').map(trim_spaces).collect()
    } else {
        line.split(u8::is_ascii_whitespace)
            .filter(|f| !f.is_empty())
            .collect()
    }
}

/// Header text as a string: UTF-8 if it is, else Latin-1 (reported once).
fn text(bytes: &[u8], latin1_seen: &mut bool) -> String {
    match std::str::from_utf8(bytes) {
        Ok(s) => s.to_owned(),
        Err(_) => {
            *latin1_seen = true;
            bytes.iter().map(|&b| char::from(b)).collect()
        }
    }
}

fn shown(field: &[u8]) -> String {
    const MAX: usize = 40;
    let s = String::from_utf8_lossy(field);
    if s.chars().count() > MAX {
        format!("\"{}…\"", s.chars().take(MAX).collect::<String>())
    } else {
        format!("\"{s}\"")
    }
}

/// One value field of a data row.
enum Value {
    Number(f64),
    /// Blank, or NaN in any spelling.
    Missing,
    /// `inf` and the like.
    Infinite,
}

fn parse_value(field: &[u8]) -> Option<Value> {
    if field.is_empty() {
        return Some(Value::Missing);
    }
    match fast_float2::parse::<f64, _>(field) {
        Ok(v) if v.is_finite() => Some(Value::Number(v)),
        Ok(v) if v.is_nan() => Some(Value::Missing),
        Ok(_) => Some(Value::Infinite),
        Err(_) => {
            // MSVC's spellings of NaN, as old Windows exporters write them.
            let lower = field.to_ascii_lowercase();
            let unsigned = lower.strip_prefix(b"-").unwrap_or(&lower);
            matches!(
                unsigned,
                b"1.#qnan" | b"1.#snan" | b"1.#ind" | b"nan(ind)" | b"-nan(ind)" | b"1.#inf"
            )
            .then_some(Value::Missing)
        }
    }
}

fn parse_integer(field: &[u8]) -> Option<i64> {
    if let Ok(s) = std::str::from_utf8(field) {
        if let Ok(v) = s.parse::<i64>() {
            return Some(v);
        }
    }
    match fast_float2::parse::<f64, _>(field) {
        Ok(v) if v.is_finite() && v.fract() == 0.0 && v.abs() < 9.0e15 =>
        {
            #[expect(
                clippy::cast_possible_truncation,
                reason = "checked integral and in range"
            )]
            Some(v as i64)
        }
        _ => None,
    }
}

const COORDS: [&str; 3] = ["X", "Y", "Z"];

/// Header keys and their values as written.
struct HeaderValues {
    pairs: Vec<(String, String)>,
}

impl HeaderValues {
    fn get(&self, key: &str) -> Option<&str> {
        self.pairs
            .iter()
            .find(|(k, _)| k.eq_ignore_ascii_case(key))
            .map(|(_, v)| v.as_str())
            .filter(|v| !v.is_empty())
    }
}

struct Reader<'a> {
    lines: Lines<'a>,
    options: ReadOptions,
    warnings: Vec<Warning>,
    latin1_seen: bool,
}

impl<'a> Reader<'a> {
    fn new(bytes: &'a [u8], options: ReadOptions) -> Self {
        let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
        Self {
            lines: Lines {
                bytes,
                pos: 0,
                number: 0,
            },
            options,
            warnings: Vec::new(),
            latin1_seen: false,
        }
    }

    fn warn(&mut self, code: WarningCode, line: Option<usize>, message: String) {
        self.warnings.push(match line {
            Some(line) => Warning::at_line(code, line, message),
            None => Warning::new(code, message),
        });
    }

    fn read(mut self) -> Result<TrcFile, ParseError> {
        let mut header = self.first_line()?;
        let values = self.header_values()?;
        let hierarchy = self.hierarchy_until_names()?;
        let names = self.names_row()?;
        self.coordinate_row(names.len());

        let header_rate = values.get("DataRate").and_then(|v| v.parse::<f64>().ok());
        header.camera_rate_hz = values.get("CameraRate").and_then(|v| v.parse().ok());
        header.orig_data_rate_hz = values.get("OrigDataRate").and_then(|v| v.parse().ok());
        header.orig_data_start_frame = values
            .get("OrigDataStartFrame")
            .and_then(|v| parse_integer(v.as_bytes()));
        header.orig_num_frames = values
            .get("OrigNumFrames")
            .and_then(|v| parse_integer(v.as_bytes()));

        let rows = self.data_rows(&names)?;

        let frame_rate_hz = self.frame_rate(header_rate, values.get("DataRate"), &rows.times)?;
        let units = match values.get("Units") {
            Some(u) => Units::new(u),
            None => {
                self.warn(
                    WarningCode::UnknownUnits,
                    Some(3),
                    "the header gives no Units; positions are kept as written and taken as mm"
                        .to_owned(),
                );
                Units::new("mm")
            }
        };
        if units.metres_per_unit().is_none() {
            self.warn(
                WarningCode::UnknownUnits,
                Some(3),
                format!(
                    "units \"{}\" are not recognised (expected mm, cm, m, in, …); positions are kept as written",
                    units.name
                ),
            );
        }

        self.check_counts(&values, rows.frames.len(), names.len());
        let mut motion = Motion::new(
            names,
            frame_rate_hz,
            units,
            rows.frames,
            rows.times,
            rows.positions,
        );
        motion.trc_header = header;
        self.check_timing(&motion, &rows.lines);
        self.summarise_missing(&motion);
        if self.latin1_seen {
            self.warn(
                WarningCode::Encoding,
                None,
                "the header is not UTF-8; it was read as Latin-1".to_owned(),
            );
        }
        Ok(TrcFile {
            motion,
            hierarchy,
            warnings: self.warnings,
        })
    }

    fn first_line(&mut self) -> Result<TrcHeaderInfo, ParseError> {
        let Some((n, line)) = self.lines.next_line() else {
            return Err(ParseError::in_file(
                "the file is empty; expected a TRC header starting with `PathFileType`",
            ));
        };
        let line = text(line, &mut self.latin1_seen);
        let mut tokens = line.split_whitespace();
        match tokens.next() {
            Some(t) if t.eq_ignore_ascii_case("PathFileType") => {}
            other => {
                return Err(ParseError::at_line(
                    n,
                    format!(
                        "expected a TRC header starting with `PathFileType`, found {}",
                        other.map_or_else(|| "an empty line".to_owned(), |t| shown(t.as_bytes()))
                    ),
                ));
            }
        }
        let version = tokens.next().unwrap_or("4").to_owned();
        // Whatever follows `(X/Y/Z)` is the file name, spaces and all.
        let source_name = line
            .find("(X/Y/Z)")
            .map(|i| line[i + "(X/Y/Z)".len()..].trim().to_owned())
            .unwrap_or_default();
        Ok(TrcHeaderInfo {
            path_file_type: version,
            source_name,
            ..TrcHeaderInfo::default()
        })
    }

    fn header_values(&mut self) -> Result<HeaderValues, ParseError> {
        let Some((keys_line, keys)) = self.lines.next_line() else {
            return Err(ParseError::at_line(
                2,
                "the file ends after line 1; expected the header keys (DataRate CameraRate NumFrames …)",
            ));
        };
        let keys = text(keys, &mut self.latin1_seen);
        let keys: Vec<String> = keys.split_whitespace().map(str::to_owned).collect();
        if !keys.iter().any(|k| k.eq_ignore_ascii_case("DataRate")) {
            return Err(ParseError::at_line(
                keys_line,
                format!(
                    "expected the header keys (DataRate CameraRate NumFrames NumMarkers Units …), found {}",
                    shown(keys.join(" ").as_bytes())
                ),
            ));
        }
        let Some((values_line, values)) = self.lines.next_line() else {
            return Err(ParseError::at_line(
                keys_line + 1,
                "the file ends after the header keys; expected their values",
            ));
        };
        let mut values: Vec<String> = split_fields(values)
            .into_iter()
            .map(|f| text(f, &mut self.latin1_seen))
            .collect();
        while values.last().is_some_and(String::is_empty) {
            values.pop();
        }
        if values.len() != keys.len() {
            self.warn(
                WarningCode::HeaderShape,
                Some(values_line),
                format!(
                    "the header has {} keys but {} values; they are paired in order",
                    keys.len(),
                    values.len()
                ),
            );
        }
        let pairs = keys
            .into_iter()
            .enumerate()
            .map(|(i, k)| (k, values.get(i).cloned().unwrap_or_default()))
            .collect();
        Ok(HeaderValues { pairs })
    }

    /// Lines between the header values and the `Frame#` row: the thesis'
    /// `Child Parent` hierarchy extension, or nothing.
    fn hierarchy_until_names(&mut self) -> Result<Vec<HierarchyEntry>, ParseError> {
        let mut entries = Vec::new();
        loop {
            let Some((n, line)) = self.lines.peek_line() else {
                return Err(ParseError::at_line(
                    self.lines.number + 1,
                    "the file ends in the header; expected the marker-names row starting with `Frame#`",
                ));
            };
            if is_blank(line) {
                self.lines.next_line();
                continue;
            }
            let fields: Vec<&[u8]> = split_fields(line)
                .into_iter()
                .filter(|f| !f.is_empty())
                .collect();
            if fields
                .first()
                .is_some_and(|f| f.eq_ignore_ascii_case(b"Frame#"))
            {
                return Ok(entries);
            }
            self.lines.next_line();
            if let [child, parent] = fields[..] {
                let child = text(child, &mut self.latin1_seen);
                let parent = text(parent, &mut self.latin1_seen);
                entries.push(HierarchyEntry::new(child, &parent, Some(n)));
            } else {
                self.warn(
                    WarningCode::IgnoredLine,
                    Some(n),
                    format!(
                        "header line not understood and skipped (expected `Child Parent` or the `Frame#` row): {}",
                        shown(line)
                    ),
                );
            }
        }
    }

    fn names_row(&mut self) -> Result<Vec<String>, ParseError> {
        let Some((n, line)) = self.lines.next_line() else {
            return Err(ParseError::in_file("expected the marker-names row"));
        };
        let fields = split_fields(line);
        if fields
            .get(1)
            .is_none_or(|f| !f.eq_ignore_ascii_case(b"Time"))
        {
            self.warn(
                WarningCode::IgnoredLine,
                Some(n),
                "the second column of the names row is not `Time`; it is read as the time column all the same"
                    .to_owned(),
            );
        }
        let mut names = Vec::new();
        let mut misplaced = false;
        for (i, field) in fields.iter().enumerate().skip(2) {
            if field.is_empty() {
                continue;
            }
            if i != 2 + 3 * names.len() {
                misplaced = true;
            }
            names.push(text(field, &mut self.latin1_seen));
        }
        if misplaced {
            self.warn(
                WarningCode::NameSpacing,
                Some(n),
                "marker names are not one per X/Y/Z triple of columns; they are assigned to the triples in order"
                    .to_owned(),
            );
        }
        self.make_unique(&mut names, n);
        Ok(names)
    }

    fn make_unique(&mut self, names: &mut [String], line: usize) {
        let mut seen = std::collections::HashSet::new();
        let mut renamed = Vec::new();
        for i in 0..names.len() {
            if seen.insert(names[i].clone()) {
                continue;
            }
            let mut k = 2;
            let fresh = loop {
                let candidate = format!("{}_{k}", names[i]);
                if !names.contains(&candidate) && !seen.contains(&candidate) {
                    break candidate;
                }
                k += 1;
            };
            renamed.push(format!("{} (marker {}) → {fresh}", names[i], i + 1));
            seen.insert(fresh.clone());
            names[i] = fresh;
        }
        if !renamed.is_empty() {
            self.warn(
                WarningCode::DuplicateName,
                Some(line),
                format!("duplicate marker names renamed: {}", renamed.join(", ")),
            );
        }
    }

    /// The `X1 Y1 Z1 …` row, checked against the names; a missing one is
    /// reported and the line is left for the data.
    fn coordinate_row(&mut self, marker_count: usize) {
        let Some((n, line)) = self.lines.peek_line() else {
            return;
        };
        let fields = split_fields(line);
        let labels: Vec<(usize, &[u8])> = fields
            .iter()
            .enumerate()
            .filter(|(_, f)| !f.is_empty())
            .map(|(i, f)| (i, *f))
            .collect();
        let is_label = |f: &[u8]| {
            f.len() >= 2
                && matches!(f[0].to_ascii_uppercase(), b'X' | b'Y' | b'Z')
                && f[1..].iter().all(u8::is_ascii_digit)
        };
        if labels.is_empty() || !labels.iter().all(|(_, f)| is_label(f)) {
            self.warn(
                WarningCode::CoordinateRow,
                Some(n),
                "no `X1 Y1 Z1 …` row after the marker names; the data is taken to start here"
                    .to_owned(),
            );
            return;
        }
        self.lines.next_line();
        if labels.len() != 3 * marker_count {
            self.warn(
                WarningCode::CoordinateRow,
                Some(n),
                format!(
                    "the X/Y/Z row has {} labels for {marker_count} markers; columns are taken as three per named marker",
                    labels.len()
                ),
            );
        } else if labels[0].0 != 2 {
            self.warn(
                WarningCode::CoordinateRow,
                Some(n),
                format!(
                    "the X/Y/Z row starts at column {} instead of 3; the data rows are read from column 3 as usual",
                    labels[0].0 + 1
                ),
            );
        } else {
            let mislabelled = labels.iter().enumerate().any(|(k, (_, f))| {
                let expected = format!("{}{}", COORDS[k % 3], k / 3 + 1);
                !f.eq_ignore_ascii_case(expected.as_bytes())
            });
            if mislabelled {
                self.warn(
                    WarningCode::CoordinateRow,
                    Some(n),
                    "the X/Y/Z labels are not in X1 Y1 Z1 X2 … order; columns are taken in order"
                        .to_owned(),
                );
            }
        }
    }

    fn data_rows(&mut self, names: &[String]) -> Result<Rows, ParseError> {
        let markers = names.len();
        let needed = 2 + 3 * markers;
        // Reserve from the size of what is left, assuming ~8 bytes a value.
        let estimate = self.lines.remaining() / (8 * needed).max(16);
        let mut rows = Rows {
            frames: Vec::with_capacity(estimate),
            times: Vec::with_capacity(estimate),
            positions: Vec::with_capacity(estimate * markers),
            lines: Vec::with_capacity(estimate),
        };
        let mut tallies = Tallies::default();
        let mut pending_blank: Option<usize> = None;
        let mut values: Vec<Value> = Vec::with_capacity(3 * markers);
        while let Some((n, line)) = self.lines.next_line() {
            if is_blank(line) {
                if !rows.frames.is_empty() && pending_blank.is_none() {
                    pending_blank = Some(n);
                }
                continue;
            }
            if let Some(blank) = pending_blank.take() {
                tallies.blank.add(blank);
            }
            values.clear();
            let mut frame = None;
            let mut time = None;
            let mut field_count = 0usize;
            let mut extra_values = 0usize;
            let mut each_field = |index: usize, field: &[u8]| -> Result<(), ParseError> {
                field_count = index + 1;
                match index {
                    0 => {
                        frame = Some(parse_integer(field).ok_or_else(|| {
                            ParseError::at_field(
                                n,
                                1,
                                format!("expected a frame number, found {}", shown(field)),
                            )
                        })?);
                    }
                    1 => match parse_value(field) {
                        Some(Value::Number(t)) => time = Some(t),
                        _ => {
                            return Err(ParseError::at_field(
                                n,
                                2,
                                format!("expected a time in seconds, found {}", shown(field)),
                            ));
                        }
                    },
                    i if i < needed => {
                        let value = parse_value(field).ok_or_else(|| {
                            let m = (i - 2) / 3;
                            ParseError::at_field(
                                n,
                                i + 1,
                                format!(
                                    "expected a number for marker {} {}, found {}",
                                    names[m],
                                    COORDS[(i - 2) % 3],
                                    shown(field)
                                ),
                            )
                        })?;
                        values.push(value);
                    }
                    _ => {
                        if !field.is_empty() {
                            extra_values += 1;
                        }
                    }
                }
                Ok(())
            };
            if memchr::memchr(b'\t', line).is_some() {
                for (i, field) in line.split(|&b| b == b'\t').enumerate() {
                    each_field(i, trim_spaces(field))?;
                }
            } else {
                for (i, field) in line
                    .split(u8::is_ascii_whitespace)
                    .filter(|f| !f.is_empty())
                    .enumerate()
                {
                    each_field(i, field)?;
                }
            }
            let (Some(frame), Some(time)) = (frame, time) else {
                return Err(ParseError::at_field(
                    n,
                    field_count + 1,
                    "the row ends before its time column; expected `Frame# Time X1 Y1 Z1 …`",
                ));
            };
            if field_count < needed {
                tallies.short.add(n);
            }
            if extra_values > 0 {
                tallies.extra.add(n);
                tallies.extra_values += extra_values;
            }
            rows.frames.push(frame);
            rows.times.push(time);
            rows.lines.push(n);
            let options = self.options;
            for m in 0..markers {
                let triple = [
                    values.get(3 * m),
                    values.get(3 * m + 1),
                    values.get(3 * m + 2),
                ];
                rows.positions
                    .push(sample(triple, options, n, &mut tallies));
            }
        }
        self.report_tallies(&tallies, markers);
        Ok(rows)
    }

    fn report_tallies(&mut self, t: &Tallies, markers: usize) {
        if t.short.count > 0 {
            self.warn(
                WarningCode::ShortRows,
                t.short.first(),
                format!(
                    "{} rows have fewer fields than {markers} markers need; their remaining markers are missing ({})",
                    t.short.count,
                    t.short.describe()
                ),
            );
        }
        if t.extra.count > 0 {
            self.warn(
                WarningCode::ExtraColumns,
                t.extra.first(),
                format!(
                    "{} rows hold {} values past the last named marker; columns without a name are not loaded ({})",
                    t.extra.count,
                    t.extra_values,
                    t.extra.describe()
                ),
            );
        }
        if t.partial.count > 0 {
            self.warn(
                WarningCode::PartialSample,
                t.partial.first(),
                format!(
                    "{} samples have only one or two of their X/Y/Z values; they are read as missing ({})",
                    t.partial.count,
                    t.partial.describe()
                ),
            );
        }
        if t.infinite.count > 0 {
            self.warn(
                WarningCode::NonFinite,
                t.infinite.first(),
                format!(
                    "{} samples hold an infinite value; they are read as missing ({})",
                    t.infinite.count,
                    t.infinite.describe()
                ),
            );
        }
        if t.zeros.count > 0 {
            let message = if self.options.zeros_are_missing {
                format!(
                    "{} samples written as (0, 0, 0) are read as missing, as asked ({})",
                    t.zeros.count,
                    t.zeros.describe()
                )
            } else {
                format!(
                    "{} samples are exactly (0, 0, 0), which some exporters write for a missing marker; they are kept as positions (ask for zeros as missing if they are gaps) ({})",
                    t.zeros.count,
                    t.zeros.describe()
                )
            };
            self.warn(WarningCode::ZeroSamples, t.zeros.first(), message);
        }
        if t.blank.count > 0 {
            self.warn(
                WarningCode::BlankLines,
                t.blank.first(),
                format!(
                    "{} runs of blank lines between data rows were skipped ({})",
                    t.blank.count,
                    t.blank.describe()
                ),
            );
        }
    }

    fn frame_rate(
        &mut self,
        header_rate: Option<f64>,
        written: Option<&str>,
        times: &[f64],
    ) -> Result<f64, ParseError> {
        if let Some(rate) = header_rate.filter(|r| r.is_finite() && *r > 0.0) {
            return Ok(rate);
        }
        let mut steps: Vec<f64> = times
            .windows(2)
            .map(|w| w[1] - w[0])
            .filter(|d| d.is_finite() && *d > 0.0)
            .collect();
        if steps.is_empty() {
            return Err(ParseError::at_line(
                3,
                format!(
                    "expected a positive DataRate, found {}, and the time column gives no rate either",
                    written.map_or_else(|| "none".to_owned(), |w| shown(w.as_bytes()))
                ),
            ));
        }
        steps.sort_by(f64::total_cmp);
        let rate = 1.0 / steps[steps.len() / 2];
        self.warn(
            WarningCode::HeaderValue,
            Some(3),
            format!(
                "DataRate {} is not a positive number; {rate:.6} Hz was taken from the time column",
                written.map_or_else(|| "(none)".to_owned(), |w| shown(w.as_bytes()))
            ),
        );
        Ok(rate)
    }

    fn check_counts(&mut self, values: &HeaderValues, frames: usize, markers: usize) {
        let count = |key: &str| values.get(key).and_then(|v| parse_integer(v.as_bytes()));
        match count("NumFrames") {
            Some(n) if usize::try_from(n).ok() != Some(frames) => self.warn(
                WarningCode::HeaderFrameCount,
                Some(3),
                format!("the header says NumFrames {n} but the file has {frames} data rows; all rows are read"),
            ),
            None => self.warn(
                WarningCode::HeaderValue,
                Some(3),
                format!("the header gives no readable NumFrames; the file has {frames} data rows"),
            ),
            Some(_) => {}
        }
        match count("NumMarkers") {
            Some(n) if usize::try_from(n).ok() != Some(markers) => self.warn(
                WarningCode::HeaderMarkerCount,
                Some(3),
                format!("the header says NumMarkers {n} but {markers} marker names are given; all named markers are read"),
            ),
            None => self.warn(
                WarningCode::HeaderValue,
                Some(3),
                format!("the header gives no readable NumMarkers; {markers} marker names are given"),
            ),
            Some(_) => {}
        }
    }

    fn check_timing(&mut self, motion: &Motion, lines: &[usize]) {
        let mut breaks = LineTally::default();
        for (k, w) in motion.frame_numbers.windows(2).enumerate() {
            if w[1] != w[0].wrapping_add(1) {
                breaks.add(lines[k + 1]);
            }
        }
        if breaks.count > 0 {
            self.warn(
                WarningCode::FrameNumbers,
                breaks.first(),
                format!(
                    "frame numbers do not increase by one at {} rows ({}); rows are kept in file order",
                    breaks.count,
                    breaks.describe()
                ),
            );
        }
        let dt = 1.0 / motion.frame_rate_hz;
        // Times are often written with few decimals (0.008, 0.009 for 120 Hz):
        // a step may be off by one unit of the last written digit.
        let tolerance = 0.05 * dt + time_resolution(&motion.times_secs);
        let mut off = LineTally::default();
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for (k, w) in motion.times_secs.windows(2).enumerate() {
            let step = w[1] - w[0];
            if (step - dt).abs() > tolerance {
                off.add(lines[k + 1]);
                lo = lo.min(step);
                hi = hi.max(step);
            }
        }
        if off.count > 0 {
            self.warn(
                WarningCode::TimeSteps,
                off.first(),
                format!(
                    "{} time steps deviate by more than 5% from 1/DataRate = {dt:.6} s (those steps range {lo:.6} to {hi:.6} s; {}); the rate is used for timing",
                    off.count,
                    off.describe()
                ),
            );
        }
    }

    fn summarise_missing(&mut self, motion: &Motion) {
        let markers = motion.marker_count();
        let frames = motion.frame_count();
        if markers == 0 || frames == 0 {
            return;
        }
        let mut per_marker = vec![0usize; markers];
        for f in 0..frames {
            for (m, p) in motion.frame(f).iter().enumerate() {
                if !crate::motion::is_present(*p) {
                    per_marker[m] += 1;
                }
            }
        }
        let total: usize = per_marker.iter().sum();
        if total == 0 {
            return;
        }
        let empty: Vec<&str> = per_marker
            .iter()
            .enumerate()
            .filter(|(_, c)| **c == frames)
            .map(|(m, _)| motion.marker_names[m].as_str())
            .collect();
        let mut worst: Vec<(usize, usize)> = per_marker
            .iter()
            .copied()
            .enumerate()
            .filter(|(_, c)| *c > 0)
            .collect();
        worst.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
        let listed: Vec<String> = worst
            .iter()
            .take(5)
            .map(|(m, c)| {
                format!(
                    "{} {:.1}%",
                    motion.marker_names[*m],
                    100.0 * *c as f64 / frames as f64
                )
            })
            .collect();
        self.warn(
            WarningCode::MissingSamples,
            None,
            format!(
                "{total} of {} samples ({:.1}%) have no position, in {} of {markers} markers; most gaps: {}",
                frames * markers,
                100.0 * total as f64 / (frames * markers) as f64,
                worst.len(),
                listed.join(", ")
            ),
        );
        if !empty.is_empty() {
            self.warn(
                WarningCode::EmptyMarker,
                None,
                format!(
                    "{} markers have no position in any frame: {}",
                    empty.len(),
                    empty.join(", ")
                ),
            );
        }
    }
}

/// The smallest power of ten (10⁰ … 10⁻⁹) that every time is a multiple of:
/// the resolution the time column was written with.
fn time_resolution(times: &[f64]) -> f64 {
    let sample: Vec<f64> = times.iter().copied().take(200).collect();
    for d in 0..10 {
        let scale = 10f64.powi(d);
        if sample
            .iter()
            .all(|t| ((t * scale) - (t * scale).round()).abs() < 1e-6)
        {
            return 1.0 / scale;
        }
    }
    0.0
}

struct Rows {
    frames: Vec<i64>,
    times: Vec<f64>,
    positions: Vec<DVec3>,
    /// The line each row came from.
    lines: Vec<usize>,
}

#[derive(Default)]
struct Tallies {
    short: LineTally,
    extra: LineTally,
    extra_values: usize,
    partial: LineTally,
    infinite: LineTally,
    zeros: LineTally,
    blank: LineTally,
}

/// One marker's sample from its three value fields (any of them absent when
/// the row was cut short).
#[inline]
fn sample(
    triple: [Option<&Value>; 3],
    options: ReadOptions,
    line: usize,
    tallies: &mut Tallies,
) -> DVec3 {
    let mut xyz = [0.0; 3];
    let mut numbers = 0;
    let mut infinite = false;
    for (k, v) in triple.iter().enumerate() {
        match v {
            Some(Value::Number(x)) => {
                xyz[k] = *x;
                numbers += 1;
            }
            Some(Value::Infinite) => infinite = true,
            Some(Value::Missing) | None => {}
        }
    }
    if infinite {
        tallies.infinite.add(line);
        return MISSING;
    }
    match numbers {
        3 => {
            if xyz == [0.0; 3] {
                tallies.zeros.add(line);
                if options.zeros_are_missing {
                    return MISSING;
                }
            }
            DVec3::from_array(xyz)
        }
        0 => MISSING,
        _ => {
            tallies.partial.add(line);
            MISSING
        }
    }
}
