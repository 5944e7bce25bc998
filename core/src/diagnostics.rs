//! Errors and warnings, each with the place in the input it refers to.
//!
//! Errors stop a read; warnings describe what was odd but understood (a header
//! count that disagrees with the rows, missing markers, duplicate names) and
//! travel with the result so the app and `--json` output can show them.

use std::fmt;

/// Where in an input something happened.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Location {
    /// A line of a text file, 1-based, and optionally a tab- or
    /// space-separated field on it, 1-based.
    Line { line: usize, field: Option<usize> },
    /// A byte offset into a binary file, from 0.
    Byte(u64),
    /// The file as a whole.
    File,
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Line { line, field: None } => write!(f, "line {line}"),
            Self::Line {
                line,
                field: Some(field),
            } => write!(f, "line {line}, field {field}"),
            Self::Byte(offset) => write!(f, "byte {offset}"),
            Self::File => write!(f, "file"),
        }
    }
}

/// A file that cannot be read, with where and what was expected.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{location}: {message}")]
pub struct ParseError {
    pub location: Location,
    pub message: String,
}

impl ParseError {
    #[must_use]
    pub fn at_line(line: usize, message: impl Into<String>) -> Self {
        Self {
            location: Location::Line { line, field: None },
            message: message.into(),
        }
    }

    #[must_use]
    pub fn at_field(line: usize, field: usize, message: impl Into<String>) -> Self {
        Self {
            location: Location::Line {
                line,
                field: Some(field),
            },
            message: message.into(),
        }
    }

    #[must_use]
    pub fn in_file(message: impl Into<String>) -> Self {
        Self {
            location: Location::File,
            message: message.into(),
        }
    }
}

/// What kind of oddity a warning reports; stable names for scripts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum WarningCode {
    /// The header's `NumFrames` differs from the data rows present.
    HeaderFrameCount,
    /// The header's `NumMarkers` differs from the names present.
    HeaderMarkerCount,
    /// The keys and values rows of the header have different lengths.
    HeaderShape,
    /// A header value could not be read; a fallback was used.
    HeaderValue,
    /// Units not recognised; positions are kept as written.
    UnknownUnits,
    /// Two markers share a name; later ones were renamed.
    DuplicateName,
    /// Marker names are not one per X/Y/Z triple of columns.
    NameSpacing,
    /// The `X1 Y1 Z1 …` row is missing or does not match the names.
    CoordinateRow,
    /// Some (frame, marker) samples have no position.
    MissingSamples,
    /// A marker has no position in any frame.
    EmptyMarker,
    /// Some samples had one or two of their three coordinates; they are missing.
    PartialSample,
    /// Values were not finite numbers (infinity); they are missing.
    NonFinite,
    /// Samples are exactly (0, 0, 0), which some exporters write for missing.
    ZeroSamples,
    /// Rows have fewer fields than the markers need; the rest are missing.
    ShortRows,
    /// Rows have values past the last named marker; those are not loaded.
    ExtraColumns,
    /// Blank lines between data rows were skipped.
    BlankLines,
    /// A header line was not understood and was skipped.
    IgnoredLine,
    /// Frame numbers do not increase by one.
    FrameNumbers,
    /// Time steps deviate from 1 / DataRate.
    TimeSteps,
    /// Something about the skeleton tree (inference fallbacks).
    Skeleton,
    /// Text that is not UTF-8 was read as Latin-1.
    Encoding,
    /// A C3D file's analog channels (force plates, EMG) are not loaded.
    AnalogSkipped,
    /// Rows start with an empty column before `Frame#`; it is skipped.
    LeadingColumn,
    /// No sample of the take has a position: no error can be measured.
    NoMeasuredSample,
    /// Some markers have no sample to measure the recovery against.
    UnmeasuredMarker,
    /// An output holds samples the source lacks, filled on request.
    FilledGaps,
    /// A marker the source has, but at no key frame: the glTF has no keys
    /// for it.
    KeylessMarker,
    /// Per-channel keys: fewer or more keys written than asked (each marker
    /// keeps its ends and a key every segment bound, and has no more keys
    /// than samples).
    KeyBudget,
}

impl WarningCode {
    /// The stable snake_case name used in JSON output.
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::HeaderFrameCount => "header_frame_count",
            Self::HeaderMarkerCount => "header_marker_count",
            Self::HeaderShape => "header_shape",
            Self::HeaderValue => "header_value",
            Self::UnknownUnits => "unknown_units",
            Self::DuplicateName => "duplicate_name",
            Self::NameSpacing => "name_spacing",
            Self::CoordinateRow => "coordinate_row",
            Self::MissingSamples => "missing_samples",
            Self::EmptyMarker => "empty_marker",
            Self::PartialSample => "partial_sample",
            Self::NonFinite => "non_finite",
            Self::ZeroSamples => "zero_samples",
            Self::ShortRows => "short_rows",
            Self::ExtraColumns => "extra_columns",
            Self::BlankLines => "blank_lines",
            Self::IgnoredLine => "ignored_line",
            Self::FrameNumbers => "frame_numbers",
            Self::TimeSteps => "time_steps",
            Self::Skeleton => "skeleton",
            Self::Encoding => "encoding",
            Self::AnalogSkipped => "analog_skipped",
            Self::LeadingColumn => "leading_column",
            Self::NoMeasuredSample => "no_measured_sample",
            Self::UnmeasuredMarker => "unmeasured_marker",
            Self::FilledGaps => "filled_gaps",
            Self::KeylessMarker => "keyless_marker",
            Self::KeyBudget => "key_budget",
        }
    }
}

/// Something odd but understood about an input.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Warning {
    pub code: WarningCode,
    /// The first place it was seen, where there is one.
    pub location: Option<Location>,
    pub message: String,
}

impl Warning {
    #[must_use]
    pub fn new(code: WarningCode, message: impl Into<String>) -> Self {
        Self {
            code,
            location: None,
            message: message.into(),
        }
    }

    #[must_use]
    pub fn at_line(code: WarningCode, line: usize, message: impl Into<String>) -> Self {
        Self {
            code,
            location: Some(Location::Line { line, field: None }),
            message: message.into(),
        }
    }
}

impl fmt::Display for Warning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.location {
            Some(location) => write!(f, "{location}: {}", self.message),
            None => f.write_str(&self.message),
        }
    }
}

/// Counts occurrences of something and remembers the first few lines it was
/// on, so one warning can say "12 rows … (lines 8, 10, 11 and 9 more)".
#[derive(Clone, Debug, Default)]
pub(crate) struct LineTally {
    /// Occurrences.
    pub count: usize,
    /// Distinct lines with at least one occurrence.
    line_count: usize,
    lines: Vec<usize>,
    last: Option<usize>,
}

impl LineTally {
    const KEEP: usize = 5;

    pub fn add(&mut self, line: usize) {
        self.count += 1;
        if self.last != Some(line) {
            self.last = Some(line);
            self.line_count += 1;
            if self.lines.len() < Self::KEEP {
                self.lines.push(line);
            }
        }
    }

    /// "lines 8, 10, 11 and 9 more" or "line 8".
    pub fn describe(&self) -> String {
        let list = self
            .lines
            .iter()
            .map(ToString::to_string)
            .collect::<Vec<_>>()
            .join(", ");
        let more = self.line_count.saturating_sub(self.lines.len());
        let noun = if self.line_count == 1 {
            "line"
        } else {
            "lines"
        };
        if more > 0 {
            format!("{noun} {list} and {more} more")
        } else {
            format!("{noun} {list}")
        }
    }

    pub fn first(&self) -> Option<usize> {
        self.lines.first().copied()
    }

    /// The tally's state now, to go back to with [`LineTally::restore`].
    pub fn mark(&self) -> (usize, usize, usize, Option<usize>) {
        (self.count, self.line_count, self.lines.len(), self.last)
    }

    pub fn restore(
        &mut self,
        (count, line_count, kept, last): (usize, usize, usize, Option<usize>),
    ) {
        self.count = count;
        self.line_count = line_count;
        self.lines.truncate(kept);
        self.last = last;
    }

    /// Appends a tally of later lines, numbered from `offset + 1`.
    pub fn append(&mut self, other: &Self, offset: usize) {
        self.count += other.count;
        self.line_count += other.line_count;
        for &line in &other.lines {
            if self.lines.len() < Self::KEEP {
                self.lines.push(line + offset);
            }
        }
        if let Some(last) = other.last {
            self.last = Some(last + offset);
        }
    }
}

/// Makes marker names unique: a repeated name becomes `NAME_2`, `NAME_3` …
/// (a name not used yet). Returns the warning that lists the renames.
pub(crate) fn make_unique(names: &mut [String], line: Option<usize>) -> Option<Warning> {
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
    if renamed.is_empty() {
        return None;
    }
    let message = format!("duplicate marker names renamed: {}", renamed.join(", "));
    Some(match line {
        Some(line) => Warning::at_line(WarningCode::DuplicateName, line, message),
        None => Warning::new(WarningCode::DuplicateName, message),
    })
}
