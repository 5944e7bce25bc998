//! The summary reader behind `mokey info`: counts, warnings and row offsets
//! without keeping the positions.

use super::*;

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
