//! The header stage: the `PathFileType` line, the keys and values rows,
//! the hierarchy lines, the names row and the `X1 Y1 Z1` row.

use super::*;

impl Parser {
    pub(super) fn first_line(&mut self, n: usize, line: &[u8]) -> Result<(), ParseError> {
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

    pub(super) fn keys_line(&mut self, n: usize, line: &[u8]) -> Result<(), ParseError> {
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

    pub(super) fn values_line(&mut self, n: usize, line: &[u8]) {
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
    pub(super) fn before_names(&mut self, n: usize, line: &[u8]) {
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

    pub(super) fn names_row(&mut self, n: usize, line: &[u8]) {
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
        if let Some(w) = crate::diagnostics::make_unique(&mut names, Some(n)) {
            self.warnings.push(w);
        }
        self.names = names;
    }

    /// The `X1 Y1 Z1 …` row, checked against the names. Returns false (and
    /// reports it) when the line is not one, so it is read as data.
    pub(super) fn coordinate_row(&mut self, n: usize, line: &[u8]) -> bool {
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
}
