//! The TRC reader: a line-by-line state machine, so a file can be fed in
//! chunks (the command line reads large takes without holding the whole file)
//! or given whole.

use glam::DVec3;

use crate::diagnostics::{LineTally, Location, ParseError, Warning, WarningCode};
use crate::motion::{MISSING, Motion, TrcHeaderInfo, Units};
use crate::skeleton::HierarchyEntry;

mod finish;
mod header;
mod number;
mod rows;
mod summary;
#[cfg(test)]
mod tests;

use number::*;
pub use summary::{SummaryParser, TrcSummary, summarize};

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
