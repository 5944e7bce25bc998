//! Reading an HTR file: the sections in file order, the hierarchy checked to
//! be one tree, the segments' rows with their line numbers, the no-data mark
//! turned into gaps.

use std::collections::HashMap;

use glam::DVec3;

use super::{FrameValues, Header, HtrFile, NO_DATA, Segment};
use crate::articulated::EulerOrder;
use crate::diagnostics::{ParseError, Warning, WarningCode};
use crate::motion::Units;

/// Words of a section with the line each is on.
type Tokens = Vec<(String, usize)>;

/// A number as HTR writes them; `nan`, `inf` and `infinity` (which Rust's
/// parser takes) are not: the format's only mark for a missing value is
/// [`NO_DATA`], so they are refused with their line.
fn finite(token: &str) -> Option<f64> {
    token.parse::<f64>().ok().filter(|v| v.is_finite())
}

fn axis(text: &str) -> Option<usize> {
    match text.trim().to_ascii_uppercase().as_str() {
        "X" => Some(0),
        "Y" => Some(1),
        "Z" => Some(2),
        _ => None,
    }
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Section {
    None,
    Header,
    Hierarchy,
    Base,
    Data(usize),
    End,
}

/// Reads an HTR file from its bytes.
///
/// # Errors
/// The line and what was expected: an unknown section or segment, a number
/// that is not one, a hierarchy that is not one tree, a segment with no
/// base position or no data.
#[expect(
    clippy::too_many_lines,
    reason = "one pass over the sections, in file order"
)]
pub fn read(bytes: &[u8]) -> Result<HtrFile, ParseError> {
    let text = String::from_utf8_lossy(bytes);
    let mut warnings = Vec::new();
    let mut keys: HashMap<String, (String, usize)> = HashMap::new();
    let mut pairs: Vec<(String, String, usize)> = Vec::new();
    let mut base_tokens: Tokens = Vec::new();
    let mut blocks: Vec<(String, usize, Tokens)> = Vec::new();
    let mut section = Section::None;
    let mut seen_any = false;
    for (k, raw) in text.lines().enumerate() {
        let n = k + 1;
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        if let Some(rest) = line.strip_prefix('[') {
            let Some(end) = rest.find(']') else {
                return Err(ParseError::at_line(
                    n,
                    format!("expected a section name in brackets, found {line:?}"),
                ));
            };
            let name = &rest[..end];
            seen_any = true;
            section = match name.to_ascii_lowercase().as_str() {
                "header" => Section::Header,
                "segmentnames&hierarchy" => Section::Hierarchy,
                "baseposition" => Section::Base,
                "endoffile" => Section::End,
                _ => {
                    blocks.push((name.to_owned(), n, Vec::new()));
                    Section::Data(blocks.len() - 1)
                }
            };
            // Text after `]` on the same line (the thesis' excerpt has a
            // note there) is not data.
            continue;
        }
        let tokens = line.split_whitespace();
        match section {
            Section::None => {
                return Err(ParseError::at_line(
                    n,
                    format!("expected `[Header]` before any data, found {line:?}"),
                ));
            }
            Section::Header => {
                let mut t = line.split_whitespace();
                let key = t.next().unwrap_or("").to_ascii_lowercase();
                let value = t.collect::<Vec<_>>().join(" ");
                keys.insert(key, (value, n));
            }
            Section::Hierarchy => {
                let t: Vec<&str> = tokens.collect();
                match t[..] {
                    [child, parent] => pairs.push((child.to_owned(), parent.to_owned(), n)),
                    _ => {
                        return Err(ParseError::at_line(
                            n,
                            format!("expected `child parent`, found {} words: {line:?}", t.len()),
                        ));
                    }
                }
            }
            Section::Base => base_tokens.extend(tokens.map(|t| (t.to_owned(), n))),
            Section::Data(b) => blocks[b].2.extend(tokens.map(|t| (t.to_owned(), n))),
            Section::End => {
                warnings.push(Warning::at_line(
                    WarningCode::IgnoredLine,
                    n,
                    "text after [EndOfFile] is ignored".to_owned(),
                ));
                break;
            }
        }
    }
    if !seen_any {
        return Err(ParseError::in_file(
            "no `[Header]` section: not an HTR file",
        ));
    }
    if section != Section::End {
        warnings.push(Warning::new(
            WarningCode::IgnoredLine,
            "the file has no [EndOfFile]; it may be cut short".to_owned(),
        ));
    }

    // Header.
    let get = |key: &str| keys.get(&key.to_ascii_lowercase());
    let number = |key: &str| -> Result<Option<f64>, ParseError> {
        match get(key) {
            None => Ok(None),
            Some((v, n)) => v.parse::<f64>().map(Some).map_err(|_| {
                ParseError::at_line(*n, format!("expected a number for {key}, found {v:?}"))
            }),
        }
    };
    let count = |key: &str| -> Result<Option<usize>, ParseError> {
        match get(key) {
            None => Ok(None),
            Some((v, n)) => v.parse::<usize>().map(Some).map_err(|_| {
                ParseError::at_line(
                    *n,
                    format!("expected a whole number for {key}, found {v:?}"),
                )
            }),
        }
    };
    let order = match get("EulerRotationOrder") {
        Some((v, n)) => EulerOrder::parse(v).ok_or_else(|| {
            ParseError::at_line(
                *n,
                format!("expected a rotation order such as ZYX, found {v:?}"),
            )
        })?,
        None => {
            warnings.push(Warning::new(
                WarningCode::HeaderValue,
                "no EulerRotationOrder; ZYX is assumed".to_owned(),
            ));
            EulerOrder::ZYX
        }
    };
    let degrees = match get("RotationUnits") {
        Some((v, n)) => match v.to_ascii_lowercase().as_str() {
            "degrees" | "degree" | "deg" => true,
            "radians" | "radian" | "rad" => false,
            _ => {
                return Err(ParseError::at_line(
                    *n,
                    format!("expected RotationUnits Degrees or Radians, found {v:?}"),
                ));
            }
        },
        None => {
            warnings.push(Warning::new(
                WarningCode::HeaderValue,
                "no RotationUnits; degrees are assumed".to_owned(),
            ));
            true
        }
    };
    let units = match get("CalibrationUnits") {
        Some((v, _)) => Units::new(v),
        None => {
            warnings.push(Warning::new(
                WarningCode::UnknownUnits,
                "no CalibrationUnits; positions are taken as mm".to_owned(),
            ));
            Units::new("mm")
        }
    };
    if units.metres_per_unit().is_none() {
        warnings.push(Warning::new(
            WarningCode::UnknownUnits,
            format!(
                "units \"{}\" are not recognised; positions are kept as written, and errors and the root's curvature are computed taking them as mm",
                units.name
            ),
        ));
    }
    let axis_of = |key: &str, default: usize| -> Result<usize, ParseError> {
        match get(key) {
            Some((v, n)) => axis(v).ok_or_else(|| {
                ParseError::at_line(*n, format!("expected X, Y or Z for {key}, found {v:?}"))
            }),
            None => Ok(default),
        }
    };
    let gravity_axis = axis_of("GlobalAxisofGravity", 1)?;
    let bone_axis = axis_of("BoneLengthAxis", 1)?;
    let scale = number("ScaleFactor")?.unwrap_or(1.0);
    if !(scale.is_finite() && scale > 0.0) {
        return Err(ParseError::at_line(
            get("ScaleFactor").map_or(1, |(_, n)| *n),
            format!("expected a positive ScaleFactor, found {scale}"),
        ));
    }
    let rate_hz = number("DataFrameRate")?.ok_or_else(|| {
        ParseError::in_file("the header gives no DataFrameRate; expected the frame rate in Hz")
    })?;
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        return Err(ParseError::at_line(
            get("DataFrameRate").map_or(1, |(_, n)| *n),
            format!("expected a positive DataFrameRate, found {rate_hz}"),
        ));
    }
    let header = Header {
        file_type: get("FileType").map_or_else(String::new, |(v, _)| v.clone()),
        data_type: get("DataType").map_or_else(String::new, |(v, _)| v.clone()),
        file_version: get("FileVersion").map_or_else(String::new, |(v, _)| v.clone()),
        num_segments: count("NumSegments")?,
        num_frames: count("NumFrames")?,
        rate_hz,
        order,
        units,
        degrees,
        gravity_axis,
        bone_axis,
        scale,
    };

    // Hierarchy, parents first.
    if pairs.is_empty() {
        return Err(ParseError::in_file(
            "no [SegmentNames&Hierarchy] pairs; expected `child parent` lines",
        ));
    }
    let mut index: HashMap<String, usize> = HashMap::new();
    for (k, (child, _, n)) in pairs.iter().enumerate() {
        if index.insert(child.clone(), k).is_some() {
            return Err(ParseError::at_line(
                *n,
                format!("segment {child} is listed twice"),
            ));
        }
    }
    let mut parent_of = vec![None; pairs.len()];
    let mut roots = Vec::new();
    for (k, (child, parent, n)) in pairs.iter().enumerate() {
        if parent.eq_ignore_ascii_case("GLOBAL") {
            roots.push((k, *n));
        } else {
            let p = *index.get(parent).ok_or_else(|| {
                ParseError::at_line(
                    *n,
                    format!("segment {child}'s parent {parent} is not a segment (expected one listed here, or GLOBAL)"),
                )
            })?;
            parent_of[k] = Some(p);
        }
    }
    match roots[..] {
        [_] => {}
        [] => {
            return Err(ParseError::at_line(
                pairs[0].2,
                "no segment has the parent GLOBAL; expected one root",
            ));
        }
        [_, (_, n), ..] => {
            return Err(ParseError::at_line(
                n,
                format!(
                    "a second root ({}); Mokey reads one figure per file",
                    pairs
                        .iter()
                        .filter(|p| p.1.eq_ignore_ascii_case("GLOBAL"))
                        .map(|p| p.0.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            ));
        }
    }
    // Order parents first, otherwise as listed; a segment never placed is
    // in a cycle.
    let mut order_idx = Vec::with_capacity(pairs.len());
    let mut placed = vec![false; pairs.len()];
    loop {
        let before = order_idx.len();
        for k in 0..pairs.len() {
            if !placed[k] && parent_of[k].is_none_or(|p| placed[p]) {
                placed[k] = true;
                order_idx.push(k);
            }
        }
        if order_idx.len() == before {
            break;
        }
    }
    if let Some(k) = (0..pairs.len()).find(|&k| !placed[k]) {
        return Err(ParseError::at_line(
            pairs[k].2,
            format!(
                "segment {} is in a cycle: its parents never reach GLOBAL",
                pairs[k].0
            ),
        ));
    }
    let mut new_index = vec![0; pairs.len()];
    for (new, &old) in order_idx.iter().enumerate() {
        new_index[old] = new;
    }

    // Base positions: name and seven numbers, wrapped over lines or not.
    let mut base: Vec<Option<(DVec3, [f64; 3], f64)>> = vec![None; pairs.len()];
    let mut t = base_tokens.iter();
    while let Some((name, n)) = t.next() {
        let k = *index.get(name).ok_or_else(|| {
            ParseError::at_line(
                *n,
                format!("[BasePosition] names {name:?}, which is not a segment of the hierarchy"),
            )
        })?;
        let mut v = [0.0; 7];
        for (j, slot) in v.iter_mut().enumerate() {
            let (tok, m) = t.next().ok_or_else(|| {
                ParseError::at_line(*n, format!("the base position of {name} ends after {j} of its 7 numbers (Tx Ty Tz Rx Ry Rz BoneLength)"))
            })?;
            *slot = finite(tok).ok_or_else(|| {
                ParseError::at_line(
                    *m,
                    format!("expected a number in the base position of {name}, found {tok:?}"),
                )
            })?;
        }
        base[k] = Some((DVec3::new(v[0], v[1], v[2]), [v[3], v[4], v[5]], v[6]));
    }
    let mut segments = Vec::with_capacity(pairs.len());
    for &old in &order_idx {
        let Some((t, r, len)) = base[old] else {
            return Err(ParseError::at_line(
                pairs[old].2,
                format!("segment {} has no [BasePosition] entry", pairs[old].0),
            ));
        };
        segments.push(Segment {
            name: pairs[old].0.clone(),
            parent: parent_of[old].map(|p| new_index[p]),
            base_translation: t,
            base_rotation: r,
            bone_length: len,
        });
    }

    // Frame blocks.
    let mut values: Vec<Option<Vec<FrameValues>>> = vec![None; pairs.len()];
    for (name, line, tokens) in &blocks {
        let k = *index.get(name).ok_or_else(|| {
            ParseError::at_line(
                *line,
                format!(
                    "section [{name}] is neither a known section nor a segment of the hierarchy"
                ),
            )
        })?;
        if values[k].is_some() {
            return Err(ParseError::at_line(
                *line,
                format!("segment {name} has a second data block"),
            ));
        }
        if tokens.len() % 8 != 0 {
            let last = tokens.last().map_or(*line, |t| t.1);
            return Err(ParseError::at_line(
                last,
                format!(
                    "the data of {name} ends inside a row: expected 8 values per frame (Fr Tx Ty Tz Rx Ry Rz SF)"
                ),
            ));
        }
        let mut rows = Vec::with_capacity(tokens.len() / 8);
        for row in tokens.chunks_exact(8) {
            let mut v = [0.0; 7];
            for (j, (tok, m)) in row[1..].iter().enumerate() {
                v[j] = finite(tok).ok_or_else(|| {
                    ParseError::at_line(
                        *m,
                        format!(
                            "expected a number in {name}'s frame {}, found {tok:?}",
                            row[0].0
                        ),
                    )
                })?;
            }
            rows.push(v);
        }
        values[k] = Some(rows);
    }
    let mut per_segment = Vec::with_capacity(segments.len());
    for &old in &order_idx {
        let Some(rows) = values[old].take() else {
            return Err(ParseError::at_line(
                pairs[old].2,
                format!(
                    "segment {} has no data block [{}]",
                    pairs[old].0, pairs[old].0
                ),
            ));
        };
        per_segment.push(rows);
    }
    let frames = per_segment.iter().map(Vec::len).min().unwrap_or(0);
    let most = per_segment.iter().map(Vec::len).max().unwrap_or(0);
    if most != frames {
        warnings.push(Warning::new(
            WarningCode::HeaderFrameCount,
            format!("segments have between {frames} and {most} frames of data; the first {frames} frames, which every segment has, are read"),
        ));
        for rows in &mut per_segment {
            rows.truncate(frames);
        }
    }
    if let Some(n) = header.num_frames.filter(|&n| n != frames) {
        warnings.push(Warning::new(
            WarningCode::HeaderFrameCount,
            format!(
                "the header says NumFrames {n} but the segments hold {frames} frames; all are read"
            ),
        ));
    }
    if let Some(n) = header.num_segments.filter(|&n| n != segments.len()) {
        warnings.push(Warning::new(
            WarningCode::HeaderMarkerCount,
            format!(
                "the header says NumSegments {n} but the hierarchy names {}",
                segments.len()
            ),
        ));
    }
    // "No data" frames: held from the nearest good frame.
    let mut held_at = Vec::new();
    for (k, rows) in per_segment.iter_mut().enumerate() {
        let good: Vec<usize> = (0..rows.len())
            .filter(|&f| rows[f].iter().all(|v| v.is_finite() && v.abs() < NO_DATA))
            .collect();
        if good.len() == rows.len() {
            continue;
        }
        for f in 0..rows.len() {
            if good.binary_search(&f).is_ok() {
                continue;
            }
            held_at.push((f, k));
            let nearest = good.iter().min_by_key(|&&g| g.abs_diff(f)).copied();
            rows[f] = nearest.map_or([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0], |g| rows[g]);
        }
    }
    if !held_at.is_empty() {
        warnings.push(Warning::new(
            WarningCode::MissingSamples,
            format!("{} segment frames hold Motion Analysis' no-data mark (9999999); their joints (and the joints below them) are missing in those frames, and each segment's value is held from its nearest good frame for the representation", held_at.len()),
        ));
    }
    held_at.sort_unstable();
    Ok(HtrFile {
        header,
        segments,
        frames,
        values: per_segment,
        held: held_at,
        warnings,
    })
}
