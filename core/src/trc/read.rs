//! The TRC reader: a line-by-line state machine, so a file can be fed in
//! chunks (the command line reads large takes without holding the whole file)
//! or given whole.

use glam::DVec3;

use crate::motion::{MISSING, Motion, TrcHeaderInfo, Units};
use crate::report::{LineTally, Location, ParseError, Warning, WarningCode};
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
    let mut parser = Parser::new(*options, Some(bytes.len()));
    parser.feed(bytes)?;
    parser.finish()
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
/// A tab-separated line with an empty column before its first field (as
/// some OpenSim files write every row: `\t1\t0.00\t…`), without that
/// column; `None` for any other line.
fn without_leading_column(line: &[u8]) -> Option<&[u8]> {
    let tab = memchr::memchr(b'\t', line)?;
    let rest = &line[tab + 1..];
    (trim_spaces(&line[..tab]).is_empty() && !is_blank(rest)).then_some(rest)
}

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
#[derive(Clone, Copy)]
enum Value {
    Number(f64),
    /// Blank, or NaN in any spelling.
    Missing,
    /// `inf` and the like.
    Infinite,
}

/// Powers of ten that are exact in an `f64`.
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

#[inline]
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
                b"1.#qnan" | b"1.#snan" | b"1.#ind" | b"nan(ind)" | b"1.#inf"
            )
            .then_some(Value::Missing)
        }
    }
}

fn parse_integer(field: &[u8]) -> Option<i64> {
    if let Some(v) = std::str::from_utf8(field)
        .ok()
        .and_then(|s| s.parse::<i64>().ok())
    {
        return Some(v);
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
#[derive(Debug, Default)]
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

/// Where the reader is in the file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum State {
    /// Expecting `PathFileType …`.
    First,
    /// Expecting the header keys.
    Keys,
    /// Expecting the header values.
    Values,
    /// Hierarchy lines (or blank ones) until the `Frame#` row.
    BeforeNames,
    /// The line after the names: the `X1 Y1 Z1 …` row, or already data.
    AfterNames,
    Data,
}

/// What `mokey info` needs of a TRC file, read without keeping its
/// positions: the names, rate, units, counts, the hierarchy and every
/// warning a full [`read`] gives, and where each data row starts, so the
/// few rows tree inference looks at can be read again
/// ([`TrcSummary::sampled_motion`]).
#[derive(Clone, Debug)]
pub struct TrcSummary {
    pub marker_names: Vec<String>,
    pub frame_rate_hz: f64,
    pub units: Units,
    pub frame_numbers: Vec<i64>,
    pub times_secs: Vec<f64>,
    pub missing_per_marker: Vec<usize>,
    pub trc_header: TrcHeaderInfo,
    pub hierarchy: Vec<HierarchyEntry>,
    pub warnings: Vec<Warning>,
    /// The byte offset of each data row's line in the input.
    pub row_offsets: Vec<u64>,
    options: ReadOptions,
}

impl TrcSummary {
    #[must_use]
    pub fn frame_count(&self) -> usize {
        self.frame_numbers.len()
    }

    #[must_use]
    pub fn missing_count(&self) -> usize {
        self.missing_per_marker.iter().sum()
    }

    /// The rows tree inference looks at, in order: the frames
    /// [`crate::Skeleton::infer`] samples of the whole motion.
    #[must_use]
    pub fn sampled_rows(&self) -> Vec<usize> {
        crate::skeleton::sample_frames(self.frame_count())
    }

    /// The lines of `rows` in `bytes`, the whole input the summary was read
    /// from (for a file in memory; the command line reads them from disk).
    #[must_use]
    pub fn row_lines<'a>(&self, bytes: &'a [u8], rows: &[usize]) -> Vec<&'a [u8]> {
        rows.iter()
            .map(|&r| {
                let at = self
                    .row_offsets
                    .get(r)
                    .and_then(|&o| usize::try_from(o).ok())
                    .unwrap_or(bytes.len());
                bytes.get(at..).unwrap_or_default()
            })
            .collect()
    }

    /// The motion made of the rows [`sampled_rows`](Self::sampled_rows)
    /// names, read again from `lines` (each the input from that row's
    /// offset on; it is cut at its newline): the same positions a full read
    /// has in those frames, so the tree inferred from it is the full read's.
    ///
    /// # Errors
    /// `lines` are not those rows (their count differs, or one no longer
    /// reads as it did).
    pub fn sampled_motion(&self, lines: &[&[u8]]) -> Result<Motion, ParseError> {
        let rows = self.sampled_rows();
        if lines.len() != rows.len() {
            return Err(ParseError::in_file(format!(
                "{} rows given for the {} sampled",
                lines.len(),
                rows.len()
            )));
        }
        let mut parser = Parser::new(self.options, None);
        parser.state = State::Data;
        parser.names.clone_from(&self.marker_names);
        parser.is_part = true;
        for (k, (&row, line)) in rows.iter().zip(lines).enumerate() {
            let line = memchr::memchr(b'\n', line).map_or(*line, |e| &line[..e]);
            parser.line(line)?;
            if parser.rows.frames.len() != k + 1 || parser.rows.frames[k] != self.frame_numbers[row]
            {
                return Err(ParseError::in_file(format!(
                    "row {row} (frame {}) does not read again as the same row",
                    self.frame_numbers[row]
                )));
            }
        }
        let times = rows.iter().map(|&r| self.times_secs[r]).collect();
        let mut missing = std::mem::take(&mut parser.rows.missing);
        missing.resize(self.marker_names.len(), 0);
        let mut motion = Motion::counted(
            self.marker_names.clone(),
            self.frame_rate_hz,
            self.units.clone(),
            parser.rows.frames,
            times,
            parser.rows.positions,
            missing,
        );
        motion.trc_header = self.trc_header.clone();
        Ok(motion)
    }
}

/// A [`Parser`] that keeps no positions, for [`TrcSummary`]: each row is
/// checked and counted (missing and zero samples, every warning) and its
/// byte offset kept. Rows of blank fields and plain decimals are checked on
/// byte masks without converting a number, the rest as [`read`] reads them.
#[derive(Debug)]
pub struct SummaryParser(Parser);

impl SummaryParser {
    /// A summary reader; `size_hint` is the whole input's length when known.
    #[must_use]
    pub fn new(options: ReadOptions, size_hint: Option<usize>) -> Self {
        let mut parser = Parser::new(options, size_hint);
        parser.summary = true;
        Self(parser)
    }

    /// Reads every complete line of `chunk`, as [`Parser::feed`].
    ///
    /// # Errors
    /// The first line that cannot be read: the same error [`read`] gives.
    pub fn feed(&mut self, chunk: &[u8]) -> Result<(), ParseError> {
        self.0.feed(chunk)
    }

    /// Reads the last line and returns the summary.
    ///
    /// # Errors
    /// As [`Parser::finish`].
    pub fn finish(self) -> Result<TrcSummary, ParseError> {
        let mut parser = self.0;
        parser.finish_lines()?;
        let done = parser.finish_counts()?;
        parser.finish_warnings(
            &done.names,
            &done.rows.frames,
            &done.rows.times,
            done.frame_rate_hz,
            &done.rows.lines,
            &done.rows.missing,
        );
        Ok(TrcSummary {
            marker_names: done.names,
            frame_rate_hz: done.frame_rate_hz,
            units: done.units,
            frame_numbers: done.rows.frames,
            times_secs: done.rows.times,
            missing_per_marker: done.rows.missing,
            trc_header: done.header,
            hierarchy: parser.hierarchy,
            warnings: parser.warnings,
            row_offsets: parser.offsets,
            options: parser.options,
        })
    }
}

/// Summarises a TRC file from its bytes ([`SummaryParser`]).
///
/// # Errors
/// The error [`read`] gives for the same bytes.
pub fn summarize(bytes: &[u8], options: &ReadOptions) -> Result<TrcSummary, ParseError> {
    let mut parser = SummaryParser::new(*options, Some(bytes.len()));
    parser.feed(bytes)?;
    parser.finish()
}

/// A TRC reader fed with bytes in any chunks; [`read`] feeds it one.
#[derive(Debug)]
pub struct Parser {
    options: ReadOptions,
    state: State,
    /// The number of the last line handled, 1-based.
    line: usize,
    /// A line cut by the end of a chunk, waiting for the rest.
    carry: Vec<u8>,
    /// Bytes fed so far and the size the caller expects in all, for
    /// reserving the rows once.
    fed: usize,
    size_hint: Option<usize>,
    warnings: Vec<Warning>,
    latin1_seen: bool,
    header: TrcHeaderInfo,
    keys: Vec<String>,
    values: HeaderValues,
    hierarchy: Vec<HierarchyEntry>,
    names: Vec<String>,
    rows: Rows,
    tallies: Tallies,
    pending_blank: Option<usize>,
    reserved: bool,
    /// A part of the data made by [`Parser::part`]: lines are numbered from
    /// the part's start, and blank lines before its first row are kept in
    /// `leading_blank` for [`Parser::append`] to join to the run before.
    is_part: bool,
    leading_blank: Option<usize>,
    /// Keep no positions: rows are checked and counted, and each row's
    /// byte offset is kept instead ([`SummaryParser`]).
    summary: bool,
    /// The byte offset in the input of the line being read.
    line_start: u64,
    /// The offset of each data row, when `summary`.
    offsets: Vec<u64>,
    scan: super::scan::RowScan,
}

impl Parser {
    /// A parser; `size_hint` is the whole input's length when known.
    #[must_use]
    pub fn new(options: ReadOptions, size_hint: Option<usize>) -> Self {
        Self {
            options,
            state: State::First,
            line: 0,
            carry: Vec::new(),
            fed: 0,
            size_hint,
            warnings: Vec::new(),
            latin1_seen: false,
            header: TrcHeaderInfo::default(),
            keys: Vec::new(),
            values: HeaderValues::default(),
            hierarchy: Vec::new(),
            names: Vec::new(),
            rows: Rows::default(),
            tallies: Tallies::default(),
            pending_blank: None,
            reserved: false,
            is_part: false,
            leading_blank: None,
            summary: false,
            line_start: 0,
            offsets: Vec::new(),
            scan: super::scan::RowScan::default(),
        }
    }

    /// Whether the header is read and the parser is in the data rows, so
    /// the rest of the input can be split into [parts](Self::part).
    #[must_use]
    pub fn in_data(&self) -> bool {
        self.state == State::Data
    }

    /// A parser for a later stretch of the data rows, to be fed (on another
    /// thread, say) with bytes that start at the beginning of a line and
    /// then given back to [`append`](Self::append) in file order. `None`
    /// until the parser is [in the data](Self::in_data). `size_hint` is the
    /// stretch's length, for reserving its rows once.
    #[must_use]
    pub fn part(&self, size_hint: Option<usize>) -> Option<Self> {
        if !self.in_data() {
            return None;
        }
        let mut part = Self::new(self.options, size_hint);
        part.state = State::Data;
        part.names.clone_from(&self.names);
        part.is_part = true;
        Some(part)
    }

    /// Hands over a [part](Self::part) holding every complete line fed so
    /// far and carries on as a fresh part with the rest (a line cut by the
    /// end of the last chunk). A thread reading a long stretch can so pass
    /// its rows on as it goes, to be [appended](Self::append) while it
    /// reads on. `None` unless this parser is a part itself.
    pub fn take_part(&mut self, size_hint: Option<usize>) -> Option<Self> {
        if !self.is_part {
            return None;
        }
        let mut fresh = self.part(size_hint)?;
        fresh.carry = std::mem::take(&mut self.carry);
        fresh.fed = fresh.carry.len();
        self.fed -= fresh.fed;
        Some(std::mem::replace(self, fresh))
    }

    /// Appends a [part](Self::part) that was fed the bytes right after the
    /// ones this parser was fed, as if this parser had read them itself:
    /// rows, tallies and line numbers continue.
    ///
    /// # Errors
    /// The part's last line (kept until now, as it may have lacked its
    /// newline) cannot be read; the error's line is the file's.
    pub fn append(&mut self, mut part: Self) -> Result<(), ParseError> {
        if !part.carry.is_empty() {
            let line = std::mem::take(&mut part.carry);
            part.line(&line).map_err(|e| self.part_error(e))?;
        }
        if !self.carry.is_empty() {
            // Not at a line boundary: the part cannot follow. Read on
            // sequentially instead so nothing is lost.
            let line = std::mem::take(&mut self.carry);
            self.line(&line)?;
        }
        let offset = self.line;
        let part_leading = part.leading_blank.map(|b| b + offset);
        let part_pending = part.pending_blank.map(|b| b + offset);
        if self.rows.frames.is_empty() {
            // No row read here yet: the part's leading blank lines continue
            // this parser's own.
            self.leading_blank = self.leading_blank.or(part_leading);
            self.pending_blank = part_pending;
        } else {
            // A run of blank lines ending this parser and one starting the
            // part are one run of the file.
            let run = self.pending_blank.take().or(part_leading);
            if part.rows.frames.is_empty() {
                self.pending_blank = run;
            } else {
                if let Some(line) = run {
                    self.tallies.blank.add(line);
                }
                self.pending_blank = part_pending;
            }
        }
        let t = &mut self.tallies;
        let p = &part.tallies;
        t.short.append(&p.short, offset);
        t.extra.append(&p.extra, offset);
        t.extra_values += p.extra_values;
        t.partial.append(&p.partial, offset);
        t.infinite.append(&p.infinite, offset);
        t.leading.append(&p.leading, offset);
        t.plain.append(&p.plain, offset);
        t.zeros.append(&p.zeros, offset);
        t.blank.append(&p.blank, offset);
        let rows = &mut self.rows;
        rows.missing.resize(self.names.len(), 0);
        for (a, b) in rows.missing.iter_mut().zip(&part.rows.missing) {
            *a += b;
        }
        rows.frames.extend_from_slice(&part.rows.frames);
        rows.times.extend_from_slice(&part.rows.times);
        rows.positions.extend_from_slice(&part.rows.positions);
        rows.lines
            .extend(part.rows.lines.iter().map(|l| l + offset));
        self.line += part.line;
        self.fed += part.fed;
        self.warnings.append(&mut part.warnings);
        Ok(())
    }

    /// An error met while feeding a [part](Self::part) that follows this
    /// parser (with every part before it appended), in the file's lines.
    #[must_use]
    pub fn part_error(&self, mut error: ParseError) -> ParseError {
        if let Location::Line { line, .. } = &mut error.location {
            *line += self.line + usize::from(!self.carry.is_empty());
        }
        error
    }

    /// Reads every complete line of `chunk` (with what was left of the last).
    ///
    /// # Errors
    /// The first line that cannot be read.
    pub fn feed(&mut self, mut chunk: &[u8]) -> Result<(), ParseError> {
        // The input's offset of `chunk`'s next byte.
        let mut at = self.fed as u64;
        self.fed += chunk.len();
        if !self.carry.is_empty() {
            let Some(end) = memchr::memchr(b'\n', chunk) else {
                self.carry.extend_from_slice(chunk);
                return Ok(());
            };
            let mut line = std::mem::take(&mut self.carry);
            self.line_start = at - line.len() as u64;
            line.extend_from_slice(&chunk[..end]);
            self.line(&line)?;
            line.clear();
            self.carry = line;
            chunk = &chunk[end + 1..];
            at += end as u64 + 1;
        }
        while let Some(end) = memchr::memchr(b'\n', chunk) {
            self.line_start = at;
            self.line(&chunk[..end])?;
            chunk = &chunk[end + 1..];
            at += end as u64 + 1;
        }
        self.carry.extend_from_slice(chunk);
        Ok(())
    }

    /// Reads the last line (if the file did not end with a newline) and
    /// returns the file.
    ///
    /// # Errors
    /// A last line that cannot be read, or a file that ends in its header.
    pub fn finish(mut self) -> Result<TrcFile, ParseError> {
        self.finish_lines()?;
        self.finish_motion()
    }

    /// Reads the last line and checks the header was read whole.
    fn finish_lines(&mut self) -> Result<(), ParseError> {
        if !self.carry.is_empty() {
            let line = std::mem::take(&mut self.carry);
            self.line_start = (self.fed - line.len()) as u64;
            self.line(&line)?;
        }
        let next = self.line + 1;
        let message = match self.state {
            State::First => {
                return Err(ParseError::in_file(
                    "the file is empty; expected a TRC header starting with `PathFileType`",
                ));
            }
            State::Keys => {
                "the file ends after line 1; expected the header keys (DataRate CameraRate NumFrames …)"
            }
            State::Values => "the file ends after the header keys; expected their values",
            State::BeforeNames => {
                "the file ends in the header; expected the marker-names row starting with `Frame#`"
            }
            State::AfterNames | State::Data => return Ok(()),
        };
        Err(ParseError::at_line(next, message))
    }

    fn warn(&mut self, code: WarningCode, line: Option<usize>, message: String) {
        self.warnings.push(match line {
            Some(line) => Warning::at_line(code, line, message),
            None => Warning::new(code, message),
        });
    }

    /// One line, without its `\n`.
    fn line(&mut self, raw: &[u8]) -> Result<(), ParseError> {
        self.line += 1;
        let n = self.line;
        let mut end = raw.len();
        while end > 0 && raw[end - 1] == b'\r' {
            end -= 1;
        }
        let mut line = &raw[..end];
        if n == 1 && !self.is_part {
            line = line.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(line);
        }
        match self.state {
            State::Data => self.data_row(n, line),
            State::First => {
                self.first_line(n, line)?;
                self.state = State::Keys;
                Ok(())
            }
            State::Keys => {
                self.keys_line(n, line)?;
                self.state = State::Values;
                Ok(())
            }
            State::Values => {
                self.values_line(n, line);
                self.state = State::BeforeNames;
                Ok(())
            }
            State::BeforeNames => {
                self.before_names(n, line);
                Ok(())
            }
            State::AfterNames => {
                self.state = State::Data;
                if self.coordinate_row(n, line) {
                    Ok(())
                } else {
                    self.data_row(n, line)
                }
            }
        }
    }

    fn first_line(&mut self, n: usize, line: &[u8]) -> Result<(), ParseError> {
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
        self.header = TrcHeaderInfo {
            path_file_type: version,
            source_name,
            ..TrcHeaderInfo::default()
        };
        Ok(())
    }

    fn keys_line(&mut self, n: usize, line: &[u8]) -> Result<(), ParseError> {
        let keys = text(line, &mut self.latin1_seen);
        let keys: Vec<String> = keys.split_whitespace().map(str::to_owned).collect();
        if !keys.iter().any(|k| k.eq_ignore_ascii_case("DataRate")) {
            return Err(ParseError::at_line(
                n,
                format!(
                    "expected the header keys (DataRate CameraRate NumFrames NumMarkers Units …), found {}",
                    shown(keys.join(" ").as_bytes())
                ),
            ));
        }
        self.keys = keys;
        Ok(())
    }

    fn values_line(&mut self, n: usize, line: &[u8]) {
        let mut values: Vec<String> = split_fields(line)
            .into_iter()
            .map(|f| text(f, &mut self.latin1_seen))
            .collect();
        while values.last().is_some_and(String::is_empty) {
            values.pop();
        }
        let keys = std::mem::take(&mut self.keys);
        if values.len() != keys.len() {
            self.warn(
                WarningCode::HeaderShape,
                Some(n),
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
        self.values = HeaderValues { pairs };
    }

    /// Lines between the header values and the `Frame#` row: the thesis'
    /// `Child Parent` hierarchy extension, blank lines, or the names row.
    fn before_names(&mut self, n: usize, line: &[u8]) {
        if is_blank(line) {
            return;
        }
        let fields: Vec<&[u8]> = split_fields(line)
            .into_iter()
            .filter(|f| !f.is_empty())
            .collect();
        if fields
            .first()
            .is_some_and(|f| f.eq_ignore_ascii_case(b"Frame#"))
        {
            self.names_row(n, line);
            self.state = State::AfterNames;
            return;
        }
        if let [child, parent] = fields[..] {
            let child = text(child, &mut self.latin1_seen);
            let parent = text(parent, &mut self.latin1_seen);
            self.hierarchy
                .push(HierarchyEntry::new(child, &parent, Some(n)));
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

    fn names_row(&mut self, n: usize, line: &[u8]) {
        // An empty column before `Frame#` (as the rows may have too).
        let line = without_leading_column(line).unwrap_or(line);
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
        if let Some(w) = crate::report::make_unique(&mut names, Some(n)) {
            self.warnings.push(w);
        }
        self.names = names;
    }

    /// The `X1 Y1 Z1 …` row, checked against the names. Returns false (and
    /// reports it) when the line is not one, so it is read as data.
    fn coordinate_row(&mut self, n: usize, line: &[u8]) -> bool {
        let marker_count = self.names.len();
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
            return false;
        }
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
        true
    }

    /// Reserves the rows once, from the first row's length and the bytes the
    /// caller said are coming, so a long take is not copied as it grows.
    fn reserve(&mut self, row_len: usize) {
        self.reserved = true;
        let Some(total) = self.size_hint else { return };
        let left = total.saturating_sub(self.fed) + row_len;
        // 2% over the estimate absorbs rows a little shorter than the first.
        let rows = left / row_len.max(1);
        let rows = rows + rows / 50 + 16;
        let markers = self.names.len();
        self.rows.frames.reserve(rows);
        self.rows.times.reserve(rows);
        self.rows.lines.reserve(rows);
        if self.summary {
            self.offsets.reserve(rows);
        } else {
            self.rows.positions.reserve(rows.saturating_mul(markers));
        }
    }

    /// One data row: frame number, time, then X Y Z per named marker; a
    /// leading empty column is skipped (and counted), and the places of
    /// errors still count it.
    fn data_row(&mut self, n: usize, line: &[u8]) -> Result<(), ParseError> {
        if let Some(rest) = without_leading_column(line) {
            self.tallies.leading.add(n);
            return self.data_fields(n, rest).map_err(|mut e| {
                if let Location::Line { field: Some(f), .. } = &mut e.location {
                    *f += 1;
                }
                e
            });
        }
        if !is_blank(line) {
            self.tallies.plain.add(n);
        }
        self.data_fields(n, line)
    }

    /// [`Self::data_row`] from the frame number on.
    fn data_fields(&mut self, n: usize, line: &[u8]) -> Result<(), ParseError> {
        if is_blank(line) {
            if self.rows.frames.is_empty() {
                if self.is_part && self.leading_blank.is_none() {
                    self.leading_blank = Some(n);
                }
            } else if self.pending_blank.is_none() {
                self.pending_blank = Some(n);
            }
            return Ok(());
        }
        if let Some(blank) = self.pending_blank.take() {
            self.tallies.blank.add(blank);
        }
        if !self.reserved {
            self.reserve(line.len() + 1);
        }
        let tabbed = memchr::memchr(b'\t', line).is_some();
        let mut fields = Cursor {
            line,
            pos: 0,
            tabbed,
            done: false,
        };
        let frame_field = fields.next_raw().unwrap_or_default();
        let frame = parse_integer(frame_field).ok_or_else(|| {
            ParseError::at_field(
                n,
                1,
                format!("expected a frame number, found {}", shown(frame_field)),
            )
        })?;
        let time = match fields.next_value() {
            Some(Ok(Value::Number(t))) => t,
            None => {
                return Err(ParseError::at_field(
                    n,
                    2,
                    "the row ends before its time column; expected `Frame# Time X1 Y1 Z1 …`",
                ));
            }
            Some(Ok(_)) => {
                return Err(ParseError::at_field(
                    n,
                    2,
                    "expected a time in seconds, found a blank or NaN",
                ));
            }
            Some(Err(field)) => {
                return Err(ParseError::at_field(
                    n,
                    2,
                    format!("expected a time in seconds, found {}", shown(field)),
                ));
            }
        };
        let options = self.options;
        // The common row — tab-separated plain decimals and blanks, exactly
        // one triple per marker — in one tight pass; anything else falls
        // back to the general loop below, from the same place.
        if tabbed && !fields.done {
            let before = self.rows.positions.len();
            let markers = self.names.len();
            let zeros_before = self.tallies.zeros.mark();
            if self.rows.missing.len() != markers {
                self.rows.missing.resize(markers, 0);
            }
            if self.summary
                && super::scan::scan_row(
                    line.get(fields.pos..).unwrap_or_default(),
                    &mut self.rows.missing,
                    &mut self.tallies.zeros,
                    n,
                    options.zeros_are_missing,
                    &mut self.scan,
                )
            {
                self.push_row(frame, time, n);
                return Ok(());
            }
            if fast_row(
                line,
                fields.pos,
                markers,
                &mut self.rows.positions,
                &mut self.rows.missing,
                &mut self.tallies.zeros,
                n,
                options,
            ) {
                self.push_row(frame, time, n);
                return Ok(());
            }
            // Undo what the fast path counted before it gave up.
            for (m, p) in self.rows.positions[before..].iter().enumerate() {
                self.rows.missing[m] -= usize::from(!crate::motion::is_present(*p));
            }
            self.rows.positions.truncate(before);
            self.tallies.zeros.restore(zeros_before);
        }
        let mut short = false;
        for m in 0..self.names.len() {
            let mut triple = [Value::Missing; 3];
            for (k, slot) in triple.iter_mut().enumerate() {
                match fields.next_value() {
                    Some(Ok(v)) => *slot = v,
                    None => {
                        short = true;
                        break;
                    }
                    Some(Err(field)) => {
                        return Err(ParseError::at_field(
                            n,
                            3 + 3 * m + k,
                            format!(
                                "expected a number for marker {} {}, found {}",
                                self.names[m],
                                COORDS[k],
                                shown(field)
                            ),
                        ));
                    }
                }
            }
            let p = sample(triple, options, n, &mut self.tallies);
            if !crate::motion::is_present(p) {
                if self.rows.missing.len() != self.names.len() {
                    self.rows.missing.resize(self.names.len(), 0);
                }
                self.rows.missing[m] += 1;
            }
            self.rows.positions.push(p);
        }
        let extra_values = fields.count_rest();
        if short {
            self.tallies.short.add(n);
        }
        if extra_values > 0 {
            self.tallies.extra.add(n);
            self.tallies.extra_values += extra_values;
        }
        self.push_row(frame, time, n);
        Ok(())
    }

    /// Ends a data row whose samples are pushed (and counted): a summary
    /// keeps its offset instead of its positions.
    #[inline]
    fn push_row(&mut self, frame: i64, time: f64, n: usize) {
        self.rows.frames.push(frame);
        self.rows.times.push(time);
        self.rows.lines.push(n);
        if self.summary {
            self.offsets.push(self.line_start);
            self.rows.positions.clear();
        }
    }

    fn finish_motion(mut self) -> Result<TrcFile, ParseError> {
        let done = self.finish_counts()?;
        let mut motion = Motion::counted(
            done.names,
            done.frame_rate_hz,
            done.units,
            done.rows.frames,
            done.rows.times,
            done.rows.positions,
            done.rows.missing,
        );
        motion.trc_header = done.header;
        self.finish_warnings(
            &motion.marker_names,
            &motion.frame_numbers,
            &motion.times_secs,
            motion.frame_rate_hz,
            &done.rows.lines,
            motion.missing_per_marker(),
        );
        Ok(TrcFile {
            motion,
            hierarchy: self.hierarchy,
            warnings: self.warnings,
        })
    }

    /// The header's values, the rate and units, the rows, and the warnings
    /// about them (tallies, rate, units, counts), in that order.
    fn finish_counts(&mut self) -> Result<Finished, ParseError> {
        let values = std::mem::take(&mut self.values);
        let mut header = std::mem::take(&mut self.header);
        let header_rate = values.get("DataRate").and_then(|v| v.parse::<f64>().ok());
        header.camera_rate_hz = values.get("CameraRate").and_then(|v| v.parse().ok());
        header.orig_data_rate_hz = values.get("OrigDataRate").and_then(|v| v.parse().ok());
        header.orig_data_start_frame = values
            .get("OrigDataStartFrame")
            .and_then(|v| parse_integer(v.as_bytes()));
        header.orig_num_frames = values
            .get("OrigNumFrames")
            .and_then(|v| parse_integer(v.as_bytes()));

        let tallies = std::mem::take(&mut self.tallies);
        // Rows either all have an empty first column or none do: a row
        // that differs is a blank frame number, not a layout.
        if tallies.leading.count > 0 && tallies.plain.count > 0 {
            let (odd, usual) = if tallies.leading.count <= tallies.plain.count {
                (&tallies.leading, "do not")
            } else {
                (&tallies.plain, "do")
            };
            return Err(ParseError::at_field(
                odd.first().unwrap_or(0),
                1,
                format!(
                    "expected a frame number in the first column: {} of {} rows start with an empty column and the rest {usual} ({})",
                    tallies.leading.count,
                    tallies.leading.count + tallies.plain.count,
                    odd.describe()
                ),
            ));
        }
        self.report_tallies(&tallies, self.names.len());
        let mut rows = std::mem::take(&mut self.rows);
        let names = std::mem::take(&mut self.names);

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
                    "units \"{}\" are not recognised (expected mm, cm, m, in, …); positions are kept as written, and errors and the root's curvature are computed taking them as mm",
                    units.name
                ),
            );
        }
        self.check_counts(&values, rows.frames.len(), names.len());
        rows.missing.resize(names.len(), 0);
        Ok(Finished {
            header,
            names,
            frame_rate_hz,
            units,
            rows,
        })
    }

    /// The warnings that come after the motion is built: timing, gaps,
    /// encoding.
    fn finish_warnings(
        &mut self,
        names: &[String],
        frames: &[i64],
        times: &[f64],
        rate: f64,
        lines: &[usize],
        missing: &[usize],
    ) {
        self.check_timing(frames, times, rate, lines);
        self.warnings.extend(crate::motion::missing_warnings_of(
            names,
            frames.len(),
            missing,
        ));
        if self.latin1_seen {
            self.warn(
                WarningCode::Encoding,
                None,
                "the header is not UTF-8; it was read as Latin-1".to_owned(),
            );
        }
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
        if t.leading.count > 0 {
            self.warn(
                WarningCode::LeadingColumn,
                t.leading.first(),
                format!(
                    "{} rows start with an empty column before `Frame#`; it is skipped ({})",
                    t.leading.count,
                    t.leading.describe()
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

    fn check_timing(&mut self, frames: &[i64], times: &[f64], rate: f64, lines: &[usize]) {
        let mut breaks = LineTally::default();
        for (k, w) in frames.windows(2).enumerate() {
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
        let dt = 1.0 / rate;
        // Times are often written with few decimals (0.008, 0.009 for 120 Hz):
        // a step may be off by one unit of the last written digit.
        let tolerance = 0.05 * dt + time_resolution(times);
        let mut off = LineTally::default();
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for (k, w) in times.windows(2).enumerate() {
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
}

/// The fields of a data row: at tabs when the row has any (trimmed of
/// spaces), otherwise at runs of whitespace. Values are parsed in the same
/// pass that finds the field's end: this is the reader's hot loop.
struct Cursor<'a> {
    line: &'a [u8],
    pos: usize,
    tabbed: bool,
    done: bool,
}

impl<'a> Cursor<'a> {
    /// The next field as text.
    #[inline]
    fn next_raw(&mut self) -> Option<&'a [u8]> {
        if self.done {
            return None;
        }
        let rest = &self.line[self.pos..];
        if self.tabbed {
            if let Some(i) = memchr::memchr(b'\t', rest) {
                self.pos += i + 1;
                Some(trim_spaces(&rest[..i]))
            } else {
                self.done = true;
                Some(trim_spaces(rest))
            }
        } else {
            let Some(start) = rest.iter().position(|b| !b.is_ascii_whitespace()) else {
                self.done = true;
                return None;
            };
            let rest = &rest[start..];
            let len = rest
                .iter()
                .position(u8::is_ascii_whitespace)
                .unwrap_or(rest.len());
            self.pos += start + len;
            Some(&rest[..len])
        }
    }

    /// The next field as a value: `Some(Ok)` for a number or a gap,
    /// `Some(Err(text))` for a field that is neither, `None` past the end.
    #[inline(always)]
    fn next_value(&mut self) -> Option<Result<Value, &'a [u8]>> {
        if self.tabbed
            && !self.done
            && let Some((value, end)) = fast_tab_field(self.line, self.pos)
        {
            {
                if end < self.line.len() {
                    self.pos = end + 1;
                } else {
                    self.pos = self.line.len();
                    self.done = true;
                }
                return Some(Ok(value));
            }
        }
        let field = self.next_raw()?;
        Some(parse_value(field).ok_or(field))
    }

    /// How many non-empty fields are left.
    fn count_rest(&mut self) -> usize {
        let mut n = 0;
        while let Some(f) = self.next_raw() {
            n += usize::from(!f.is_empty());
        }
        n
    }
}

/// The value of 8 ASCII digits read little-endian (fast_float's SWAR).
#[inline]
fn eight_digits(mut v: u64) -> u64 {
    const MASK: u64 = 0x0000_00FF_0000_00FF;
    const MUL1: u64 = 0x000F_4240_0000_0064;
    const MUL2: u64 = 0x0000_2710_0000_0001;
    v = v.wrapping_sub(0x3030_3030_3030_3030);
    v = v.wrapping_mul(10).wrapping_add(v >> 8);
    ((v & MASK)
        .wrapping_mul(MUL1)
        .wrapping_add(((v >> 16) & MASK).wrapping_mul(MUL2)))
        >> 32
}

/// Digits from `i`, eight at a time: adds them to `mantissa`, returns the
/// new index and how many digits there were. Gives up (`None`) past 19.
#[inline(always)]
fn digits(line: &[u8], mut i: usize, mantissa: &mut u64, count: &mut usize) -> Option<usize> {
    loop {
        let v = word(line, i);
        let n = (non_digits(v).trailing_zeros() / 8) as usize;
        if n == 0 {
            return Some(i);
        }
        if *count + n > 19 {
            return None;
        }
        *mantissa = mantissa
            .wrapping_mul(POW10_INT[n])
            .wrapping_add(leading_digits(v, n));
        *count += n;
        i += n;
        if n < 8 {
            return Some(i);
        }
    }
}

/// A tab-separated field that is blank or a plain decimal, parsed where it
/// stands: the value and the index of the tab (or the line's end) after it.
/// `None` sends the field to the full parser (exponents, NaN, long
/// mantissas, anything odd), which gives the same value for what this takes.
#[inline(always)]
fn fast_tab_field(line: &[u8], start: usize) -> Option<(Value, usize)> {
    let mut i = start;
    while line.get(i) == Some(&b' ') {
        i += 1;
    }
    let negative = match line.get(i) {
        None | Some(b'\t') => return Some((Value::Missing, i)),
        Some(b'-') => {
            i += 1;
            true
        }
        Some(b'+') => {
            i += 1;
            false
        }
        Some(_) => false,
    };
    let mut mantissa = 0u64;
    let mut count = 0usize;
    i = digits(line, i, &mut mantissa, &mut count)?;
    let mut fraction = 0usize;
    if line.get(i) == Some(&b'.') {
        let before = count;
        i = digits(line, i + 1, &mut mantissa, &mut count)?;
        fraction = count - before;
    }
    if count == 0 || mantissa >= 1 << 53 || fraction >= POW10.len() {
        return None;
    }
    while line.get(i) == Some(&b' ') {
        i += 1;
    }
    if i < line.len() && line[i] != b'\t' {
        return None;
    }
    #[expect(clippy::cast_precision_loss, reason = "mantissa < 2^53 is exact")]
    let v = mantissa as f64 / POW10[fraction];
    Some((Value::Number(if negative { -v } else { v }), i))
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

#[derive(Debug, Default)]
struct Rows {
    /// Missing samples per marker so far.
    missing: Vec<usize>,
    frames: Vec<i64>,
    times: Vec<f64>,
    positions: Vec<DVec3>,
    /// The line each row came from.
    lines: Vec<usize>,
}

/// What [`Parser::finish_counts`] gathers for a motion or a summary.
struct Finished {
    header: TrcHeaderInfo,
    names: Vec<String>,
    frame_rate_hz: f64,
    units: Units,
    rows: Rows,
}

#[derive(Debug, Default)]
struct Tallies {
    short: LineTally,
    extra: LineTally,
    extra_values: usize,
    partial: LineTally,
    infinite: LineTally,
    /// Data rows with an empty column before the frame number, and rows
    /// without one.
    leading: LineTally,
    plain: LineTally,
    zeros: LineTally,
    blank: LineTally,
}

/// Eight bytes from `i`, little-endian, padded with NUL (a non-digit, and
/// not a tab) past the end of `buf`.
#[inline(always)]
fn word(buf: &[u8], i: usize) -> u64 {
    match buf.get(i..).and_then(|b| b.first_chunk::<8>()) {
        Some(bytes) => u64::from_le_bytes(*bytes),
        None => word_at_end(buf, i),
    }
}

/// [`word`] within eight bytes of the end (once per row at most).
#[cold]
fn word_at_end(buf: &[u8], i: usize) -> u64 {
    let mut w = [0u8; 8];
    for (w, b) in w.iter_mut().zip(buf.get(i..).unwrap_or_default()) {
        *w = *b;
    }
    u64::from_le_bytes(w)
}

/// The high bit of each byte of `v` that is not an ASCII digit. After
/// `^ '0'` digits are 0..=9 and `+ 0x76` reaches 0x80 from 10 on; a carry
/// only leaves a byte that is flagged already, so the lowest flag is exact,
/// which is all that is used.
#[inline(always)]
fn non_digits(v: u64) -> u64 {
    let x = v ^ 0x3030_3030_3030_3030;
    (x.wrapping_add(0x7676_7676_7676_7676) | x) & 0x8080_8080_8080_8080
}

/// The value of the first `n` (0..=8) ASCII digits of `v` (little-endian:
/// the first byte is the most significant digit).
#[inline(always)]
fn leading_digits(v: u64, n: usize) -> u64 {
    // Keep the n digits, move them to the top and fill the low (most
    // significant) places with '0', so the 8-digit SWAR gives their value.
    let shift = 64 - 8 * n as u32;
    let aligned = v.checked_shl(shift).unwrap_or(0)
        | 0x3030_3030_3030_3030u64
            .checked_shr(8 * n as u32)
            .unwrap_or(0);
    eight_digits(aligned)
}

/// Powers of ten to 10¹⁹ as integers.
const POW10_INT: [u64; 20] = {
    let mut p = [1u64; 20];
    let mut k = 1;
    while k < 20 {
        p[k] = p[k - 1] * 10;
        k += 1;
    }
    p
};

/// The field at `s` of the row `buf` (`len` bytes long), when it
/// is a plain decimal — an optional `-`, at most 7 integer digits, an
/// optional `.` and at most 16 fraction digits, 19 digits at most and one
/// at least, mantissa below 2⁵³ (Clinger's fast path: divided by an exact
/// power of ten, correctly rounded) — ended by a tab or the row's end:
/// the value and the end. `None` for anything else.
#[inline(always)]
fn plain_decimal(buf: &[u8], s: usize, len: usize) -> Option<(f64, usize)> {
    let negative = buf.get(s) == Some(&b'-');
    let p = s + usize::from(negative);
    let w = word(buf, p);
    let ip = (non_digits(w).trailing_zeros() / 8) as usize;
    if ip == 8 {
        return None;
    }
    let dot = p + ip;
    let (f, frac, e) = if buf.get(dot) == Some(&b'.') {
        let q = dot + 1;
        let lo = word(buf, q);
        let n1 = (non_digits(lo).trailing_zeros() / 8) as usize;
        if n1 < 8 {
            (n1, leading_digits(lo, n1), q + n1)
        } else {
            let hi = word(buf, q + 8);
            let n2 = (non_digits(hi).trailing_zeros() / 8) as usize;
            if n2 == 8 {
                return None;
            }
            let value = eight_digits(lo) * POW10_INT[n2] + leading_digits(hi, n2);
            (8 + n2, value, q + 8 + n2)
        }
    } else {
        (0, 0, dot)
    };
    if (e < len && buf.get(e) != Some(&b'\t')) || ip + f == 0 || ip + f > 19 {
        return None;
    }
    let mantissa = leading_digits(w, ip) * POW10_INT[f] + frac;
    if mantissa >= 1 << 53 {
        return None;
    }
    #[expect(clippy::cast_precision_loss, reason = "mantissa < 2^53 is exact")]
    let v = mantissa as f64 / POW10[f];
    Some((if negative { -v } else { v }, e))
}

/// `0\t0\t0` read little-endian, and the mask of its five bytes.
const ZEROS: u64 = u64::from_le_bytes(*b"0\t0\t0\0\0\0");
const ZEROS_MASK: u64 = 0xFF_FFFF_FFFF;

/// The markers of a tab-separated row from byte `pos`, when every value is
/// blank or a number and the row holds exactly the fields the markers need
/// (trailing blank fields allowed). Plain decimals go through
/// [`plain_decimal`], other numbers (exponents, long mantissas) through the
/// full parser, field by field. Pushes one sample per marker and returns
/// true; returns false, having pushed some, for anything else (NaN, spaces,
/// a partial or short row), which the general path then reads.
#[inline]
#[expect(
    clippy::too_many_arguments,
    reason = "the hot loop's state, passed apart so it borrows disjointly"
)]
fn fast_row(
    line: &[u8],
    pos: usize,
    markers: usize,
    out: &mut Vec<DVec3>,
    missing: &mut [usize],
    zeros: &mut LineTally,
    n: usize,
    options: ReadOptions,
) -> bool {
    let Some(buf) = line.get(pos..) else {
        return false;
    };
    let len = buf.len();
    let mut s = 0usize;
    for count in missing.iter_mut().take(markers) {
        // `0 0 0`, as many exporters write a marker they lost, in one
        // comparison instead of three fields' parses.
        let w = word(buf, s);
        if w & ZEROS_MASK == ZEROS && (s + 5 == len || (w >> 40) & 0xFF == u64::from(b'\t')) {
            out.push(zero_sample(DVec3::ZERO, options, count, zeros, n));
            s += 6;
            continue;
        }
        let mut xyz = [0.0f64; 3];
        let mut blanks = 0;
        for slot in &mut xyz {
            if s > len {
                return false; // The row ended before this field.
            }
            if s == len || buf.get(s) == Some(&b'\t') {
                blanks += 1;
                s += 1;
                continue;
            }
            if let Some((v, e)) = plain_decimal(buf, s, len) {
                *slot = v;
                s = e + 1;
                continue;
            }
            // Another number (an exponent, a long mantissa): the full
            // parser, on this field alone.
            let e = memchr::memchr(b'\t', &buf[s..len]).map_or(len, |k| s + k);
            match fast_float2::parse::<f64, _>(&buf[s..e]) {
                Ok(v) if v.is_finite() => *slot = v,
                _ => return false,
            }
            s = e + 1;
        }
        out.push(match blanks {
            0 => {
                if xyz == [0.0; 3] {
                    zero_sample(DVec3::from_array(xyz), options, count, zeros, n)
                } else {
                    DVec3::from_array(xyz)
                }
            }
            3 => {
                *count += 1;
                MISSING
            }
            _ => return false, // A partial sample: the general path reports it.
        });
    }
    // What is left must be blank fields (trailing tabs, spaces).
    s >= len || buf[s..len].iter().all(|&b| b == b'\t' || b == b' ')
}

/// A sample read as (0, 0, 0) (signs of zero kept as written) on line `n`
/// by [`fast_row`]: tallied, and missing when the user asks, which adds to
/// the marker's `count`.
#[inline]
fn zero_sample(
    p: DVec3,
    options: ReadOptions,
    count: &mut usize,
    zeros: &mut LineTally,
    n: usize,
) -> DVec3 {
    zeros.add(n);
    if options.zeros_are_missing {
        *count += 1;
        MISSING
    } else {
        p
    }
}

/// One marker's sample from its three value fields (missing where the row
/// was cut short).
#[inline]
fn sample(triple: [Value; 3], options: ReadOptions, line: usize, tallies: &mut Tallies) -> DVec3 {
    let mut xyz = [0.0; 3];
    let mut numbers = 0;
    let mut infinite = false;
    for (k, v) in triple.iter().enumerate() {
        match v {
            Value::Number(x) => {
                xyz[k] = *x;
                numbers += 1;
            }
            Value::Infinite => infinite = true,
            Value::Missing => {}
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

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn fast(text: &str) -> Option<f64> {
        match fast_tab_field(text.as_bytes(), 0) {
            Some((Value::Number(v), end)) => {
                assert_eq!(end, text.len());
                Some(v)
            }
            _ => None,
        }
    }

    #[test]
    fn fast_path_takes_plain_decimals_and_leaves_the_rest() {
        assert_eq!(fast("3532.741943359375"), Some(3532.741943359375));
        assert_eq!(fast("-0.0517"), Some(-0.0517));
        assert_eq!(fast(" 12 "), Some(12.0));
        assert_eq!(fast("+.5"), Some(0.5));
        assert_eq!(fast("7."), Some(7.0));
        assert_eq!(fast("1e5"), None);
        assert_eq!(fast("NaN"), None);
        assert_eq!(fast("."), None);
        assert_eq!(fast("-"), None);
        assert_eq!(fast("12345678901234567890"), None);
        assert!(matches!(
            fast_tab_field(b"\t1", 0),
            Some((Value::Missing, 0))
        ));
        assert!(matches!(
            fast_tab_field(b"  ", 0),
            Some((Value::Missing, 2))
        ));
    }

    proptest! {
        #[test]
        fn fast_path_equals_the_full_parser(
            sign in prop_oneof![Just(""), Just("-"), Just("+")],
            int in "[0-9]{0,17}",
            frac in proptest::option::of("[0-9]{0,20}"),
        ) {
            let text = match &frac {
                Some(f) => format!("{sign}{int}.{f}"),
                None => format!("{sign}{int}"),
            };
            let full: Option<f64> = text.parse().ok();
            if let Some(v) = fast(&text) {
                prop_assert_eq!(Some(v), full, "{}", text);
            }
            // Whatever the fast path passes on, the row reader still reads.
            match parse_value(text.as_bytes()) {
                Some(Value::Number(v)) => prop_assert_eq!(Some(v), full, "{}", text),
                _ => prop_assert!(full.is_none(), "{}", text),
            }
        }

        #[test]
        fn the_row_path_equals_the_full_parser(
            sign in prop_oneof![Just(""), Just("-"), Just("+")],
            int in "[0-9]{0,10}",
            frac in proptest::option::of("[0-9]{0,20}"),
            after in prop_oneof![Just(""), Just("\t"), Just("\t12.5"), Just("x"), Just(" ")],
        ) {
            let field = match &frac {
                Some(f) => format!("{sign}{int}.{f}"),
                None => format!("{sign}{int}"),
            };
            let text = format!("{field}{after}");
            let full: Option<f64> = field.parse().ok();
            if !field.is_empty() && let Some((v, end)) = plain_decimal(text.as_bytes(), 0, text.len()) {
                prop_assert_eq!(Some(v), full, "{:?}", text);
                prop_assert_eq!(end, field.len(), "{:?}", text);
                prop_assert!(after.is_empty() || after.starts_with('\t'), "{:?}", text);
            }
        }

        #[test]
        fn rows_read_as_a_field_by_field_model_reads_them(
            rows in proptest::collection::vec(
                proptest::collection::vec(
                    prop_oneof![
                        8 => Just("0"), 3 => Just(""), 1 => Just("-0"), 1 => Just("0.0"),
                        1 => Just("00"), 1 => Just("2.5"), 1 => Just("-1"), 1 => Just("0 "),
                        1 => Just(" 0"), 1 => Just("1e2"), 1 => Just("nan"),
                    ],
                    6,
                ),
                1..6,
            ),
            trailing_tab in any::<bool>(),
            zeros_are_missing in any::<bool>(),
        ) {
            // Two markers; `0 0 0` triples (the fast path's shortcut) among
            // everything that is near them but not them.
            let mut text = String::from(
                "PathFileType\t4\t(X/Y/Z)\tp.trc\nDataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\n\
                 100\t100\t1\t2\tmm\nFrame#\tTime\tA\t\t\tB\n\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n",
            );
            for (r, row) in rows.iter().enumerate() {
                text += &format!("{}\t{}\t{}{}\n", r + 1, r, row.join("\t"), if trailing_tab { "\t" } else { "" });
            }
            let file = read(text.as_bytes(), &ReadOptions { zeros_are_missing }).unwrap();
            let mut zero_samples = 0;
            for (r, row) in rows.iter().enumerate() {
                for m in 0..2 {
                    let values: Vec<Option<f64>> = row[3 * m..3 * m + 3]
                        .iter()
                        .map(|f| f.trim().parse::<f64>().ok().filter(|v| !v.is_nan()))
                        .collect();
                    let expected = match values[..] {
                        [Some(x), Some(y), Some(z)] if [x, y, z] == [0.0; 3] => {
                            zero_samples += 1;
                            (!zeros_are_missing).then_some(DVec3::new(x, y, z))
                        }
                        [Some(x), Some(y), Some(z)] => Some(DVec3::new(x, y, z)),
                        _ => None,
                    };
                    let got = file.motion.position(r, m);
                    prop_assert_eq!(
                        got.map(|p| p.to_array().map(f64::to_bits)),
                        expected.map(|p| p.to_array().map(f64::to_bits)),
                        "row {} marker {} in {:?}", r, m, text
                    );
                }
            }
            let reported = file.warnings.iter().find(|w| w.code == WarningCode::ZeroSamples);
            match reported {
                Some(w) => prop_assert!(w.message.starts_with(&format!("{zero_samples} sample")), "{}", w.message),
                None => prop_assert_eq!(zero_samples, 0),
            }
        }

        #[test]
        fn any_f64_written_shortest_reads_back(v in any::<f64>().prop_filter("finite", |v| v.is_finite())) {
            let text = format!("{v}");
            match parse_value(text.as_bytes()) {
                Some(Value::Number(back)) => prop_assert_eq!(back, v),
                _ => prop_assert!(false, "{} did not read", text),
            }
        }
    }
}
