//! The end of a read: the motion, the counts and rate checked against the
//! header, and the warnings the tallies add up to.

use super::*;

impl Parser {
    pub(super) fn finish_motion(mut self) -> Result<TrcFile, ParseError> {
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
    pub(super) fn finish_counts(&mut self) -> Result<Finished, ParseError> {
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
    pub(super) fn finish_warnings(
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

    pub(super) fn report_tallies(&mut self, t: &Tallies, markers: usize) {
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

    pub(super) fn frame_rate(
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

    pub(super) fn check_counts(&mut self, values: &HeaderValues, frames: usize, markers: usize) {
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

    pub(super) fn check_timing(
        &mut self,
        frames: &[i64],
        times: &[f64],
        rate: f64,
        lines: &[usize],
    ) {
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
