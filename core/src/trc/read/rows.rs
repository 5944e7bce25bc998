//! The data rows: frame number, time, then X Y Z per named marker.

use super::*;

impl Parser {
    /// Reserves the rows once, from the first row's length and the bytes the
    /// caller said are coming, so a long take is not copied as it grows.
    pub(super) fn reserve(&mut self, row_len: usize) {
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
    pub(super) fn data_row(&mut self, n: usize, line: &[u8]) -> Result<(), ParseError> {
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
    pub(super) fn data_fields(&mut self, n: usize, line: &[u8]) -> Result<(), ParseError> {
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
                && crate::trc::scan::scan_row(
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
    pub(super) fn push_row(&mut self, frame: i64, time: f64, n: usize) {
        self.rows.frames.push(frame);
        self.rows.times.push(time);
        self.rows.lines.push(n);
        if self.summary {
            self.offsets.push(self.line_start);
            self.rows.positions.clear();
        }
    }
}
