//! HTR (Motion Analysis "Hierarchical Translation and Rotation") files, as
//! the thesis shows them (§8.2): a `[Header]` of keywords, the
//! `[SegmentNames&Hierarchy]` as `child parent` pairs (`GLOBAL` for the
//! root), the `[BasePosition]` of each segment (`Tx Ty Tz Rx Ry Rz
//! BoneLength`), then one block `[Segment]` per segment with a row per frame
//! (`Fr Tx Ty Tz Rx Ry Rz SF`), and `[EndOfFile]`. `#` starts a comment.
//!
//! A segment's transform in a frame is its base position's translation
//! plus the frame's, and its base rotation followed by the frame's (both
//! Euler angles in `EulerRotationOrder`, first axis outermost), relative to
//! its parent: the form Motion Analysis' readers use. A segment with no
//! children and a bone length has a tip, a node `<name>_End` at
//! `BoneLength × SF` along `BoneLengthAxis`. `ScaleFactor` scales every
//! translation. Values of 9 000 000 or more are Motion Analysis' mark for a
//! frame without data; such a segment frame is held from the nearest good
//! one, with a warning.
//!
//! No public HTR file was found to test against; the reader is tested on
//! the thesis' own excerpt and on round trips with BVH.

use std::collections::HashMap;
use std::fmt::Write as _;

use glam::{DQuat, DVec3};

use crate::articulated::{Articulated, EulerOrder};
use crate::motion::{Motion, Units};
use crate::report::{ParseError, Warning, WarningCode};

/// The `[Header]` keywords Mokey uses, as read.
#[derive(Clone, Debug, PartialEq)]
pub struct Header {
    pub file_type: String,
    pub data_type: String,
    pub file_version: String,
    pub num_segments: Option<usize>,
    pub num_frames: Option<usize>,
    pub rate_hz: f64,
    pub order: EulerOrder,
    pub units: Units,
    pub degrees: bool,
    /// `GlobalAxisofGravity`: 0 = X, 1 = Y, 2 = Z.
    pub gravity_axis: usize,
    /// `BoneLengthAxis`.
    pub bone_axis: usize,
    pub scale: f64,
}

/// One segment: its parent, base position and bone length.
#[derive(Clone, Debug, PartialEq)]
pub struct Segment {
    pub name: String,
    pub parent: Option<usize>,
    pub base_translation: DVec3,
    /// Base rotation, Euler angles per axis `[x, y, z]` in the file's units.
    pub base_rotation: [f64; 3],
    pub bone_length: f64,
}

/// A segment's values in one frame: `Tx Ty Tz Rx Ry Rz SF`.
pub type FrameValues = [f64; 7];

/// A read HTR file.
#[derive(Clone, Debug, PartialEq)]
pub struct HtrFile {
    pub header: Header,
    /// Parents before children.
    pub segments: Vec<Segment>,
    pub frames: usize,
    /// Segment-major: `values[segment][frame]`.
    pub values: Vec<Vec<FrameValues>>,
    /// The (frame, segment) values that held the no-data mark, held from
    /// the segment's nearest good frame in `values` (the representation
    /// needs a value); in frame order.
    pub held: Vec<(usize, usize)>,
    pub warnings: Vec<Warning>,
}

/// Words of a section with the line each is on.
type Tokens = Vec<(String, usize)>;

/// Motion Analysis writes 9999999 for "no data".
const NO_DATA: f64 = 9.0e6;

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

impl HtrFile {
    /// `figure`'s forward kinematics (from [`HtrFile::articulated`]) with
    /// every joint whose segment, or a segment above it, held the no-data
    /// mark in a frame blanked in that frame: what the file really has.
    #[must_use]
    pub fn positions(&self, figure: &Articulated) -> Motion {
        let motion = figure.forward();
        if self.held.is_empty() {
            return motion;
        }
        let n = figure.joint_count();
        let mut positions = motion.positions().to_vec();
        let mut missing = vec![false; n];
        for frame in self.held.chunk_by(|a, b| a.0 == b.0) {
            let f = frame[0].0;
            missing.fill(false);
            for &(_, k) in frame {
                missing[k] = true;
            }
            // Parents come before children (segments, then their tips).
            for j in 0..n {
                if missing[j] || figure.parents[j].is_some_and(|p| missing[p]) {
                    missing[j] = true;
                    positions[f * n + j] = crate::motion::MISSING;
                }
            }
        }
        motion.with_positions(positions)
    }

    /// The figure: each segment's base-then-frame transform, plus a tip node
    /// `<name>_End` for each leaf segment with a bone length.
    #[must_use]
    pub fn articulated(&self) -> Articulated {
        let h = &self.header;
        let angle = |v: f64| if h.degrees { v.to_radians() } else { v };
        let rot = |r: [f64; 3]| h.order.to_quat([angle(r[0]), angle(r[1]), angle(r[2])]);
        let s = h.scale;
        let mut names: Vec<String> = self.segments.iter().map(|g| g.name.clone()).collect();
        let mut parents: Vec<Option<usize>> = self.segments.iter().map(|g| g.parent).collect();
        let mut rest: Vec<DVec3> = self
            .segments
            .iter()
            .map(|g| g.base_translation * s)
            .collect();
        let mut has_children = vec![false; self.segments.len()];
        for p in parents.iter().flatten() {
            has_children[*p] = true;
        }
        let mut unit = DVec3::ZERO;
        unit[h.bone_axis] = 1.0;
        let tips: Vec<usize> = (0..self.segments.len())
            .filter(|&k| !has_children[k] && self.segments[k].bone_length != 0.0)
            .collect();
        for &k in &tips {
            names.push(format!("{}_End", self.segments[k].name));
            parents.push(Some(k));
            rest.push(unit * self.segments[k].bone_length * s);
        }
        let n = names.len();
        let mut translations = Vec::with_capacity(self.frames * n);
        let mut rotations = Vec::with_capacity(self.frames * n);
        let base_rot: Vec<DQuat> = self.segments.iter().map(|g| rot(g.base_rotation)).collect();
        for f in 0..self.frames {
            for (k, g) in self.segments.iter().enumerate() {
                let v = self.values[k][f];
                translations.push((g.base_translation + DVec3::new(v[0], v[1], v[2])) * s);
                rotations.push(base_rot[k] * rot([v[3], v[4], v[5]]));
            }
            for &k in &tips {
                let sf = self.values[k][f][6];
                translations.push(unit * self.segments[k].bone_length * sf * s);
                rotations.push(DQuat::IDENTITY);
            }
        }
        Articulated {
            names,
            parents,
            rest,
            frames: self.frames,
            rate_hz: h.rate_hz,
            units: h.units.clone(),
            translations,
            rotations,
        }
    }
}

/// What the writer cannot take from the figure.
#[derive(Clone, Copy, Debug)]
pub struct WriteOptions {
    pub order: EulerOrder,
    /// `GlobalAxisofGravity`: 0 = X, 1 = Y, 2 = Z.
    pub gravity_axis: usize,
}

impl Default for WriteOptions {
    fn default() -> Self {
        Self {
            order: EulerOrder::ZYX,
            gravity_axis: 1,
        }
    }
}

/// Writes a figure as HTR: every joint a segment, its rest translation as
/// the base position (base rotation zero), each frame's translation less
/// the rest and its rotation as Euler angles in degrees, SF 1. Bone lengths
/// are the distance to the first child (0 for leaves, so reading it back
/// adds no tips). Numbers are the shortest text that reads back to the same
/// `f64`.
#[must_use]
pub fn write(figure: &Articulated, options: &WriteOptions) -> String {
    write_with_gaps(figure, options, &[])
}

/// [`write()`], with Motion Analysis' no-data mark (9999999 in every value)
/// for each (frame, joint) of `no_data`, sorted: where the source had no
/// data, the file says so rather than holding a value.
#[must_use]
pub fn write_with_gaps(
    figure: &Articulated,
    options: &WriteOptions,
    no_data: &[(usize, usize)],
) -> String {
    let n = figure.joint_count();
    let axis = ["X", "Y", "Z"];
    let mut out = String::new();
    let _ = writeln!(
        out,
        "#Hierarchical Translation and Rotation (.htr) file, written by Mokey"
    );
    let _ = writeln!(out, "[Header]");
    let _ = writeln!(out, "FileType htr");
    let _ = writeln!(out, "DataType HTRS");
    let _ = writeln!(out, "FileVersion 1");
    let _ = writeln!(out, "NumSegments {n}");
    let _ = writeln!(out, "NumFrames {}", figure.frames);
    let _ = writeln!(out, "DataFrameRate {}", figure.rate_hz);
    let _ = writeln!(out, "EulerRotationOrder {}", options.order.name());
    let _ = writeln!(out, "CalibrationUnits {}", figure.units.name);
    let _ = writeln!(out, "RotationUnits Degrees");
    let _ = writeln!(
        out,
        "GlobalAxisofGravity {}",
        axis[options.gravity_axis.min(2)]
    );
    let _ = writeln!(out, "BoneLengthAxis Y");
    let _ = writeln!(out, "ScaleFactor 1");
    let _ = writeln!(out, "[SegmentNames&Hierarchy]");
    let _ = writeln!(out, "#CHILD\tPARENT");
    for i in 0..n {
        let parent = figure.parents[i].map_or("GLOBAL", |p| figure.names[p].as_str());
        let _ = writeln!(out, "{}\t{parent}", figure.names[i]);
    }
    let _ = writeln!(out, "[BasePosition]");
    let _ = writeln!(out, "#SegmentName\tTx\tTy\tTz\tRx\tRy\tRz\tBoneLength");
    for i in 0..n {
        let r = figure.rest[i];
        let bone = (0..n)
            .find(|&c| figure.parents[c] == Some(i))
            .map_or(0.0, |c| figure.rest[c].length());
        let _ = writeln!(
            out,
            "{}\t{}\t{}\t{}\t0\t0\t0\t{bone}",
            figure.names[i], r.x, r.y, r.z
        );
    }
    let _ = writeln!(out, "#Beginning of Data. Separated by tabs");
    for i in 0..n {
        let _ = writeln!(out, "[{}]", figure.names[i]);
        let _ = writeln!(out, "#Fr\tTx\tTy\tTz\tRx\tRy\tRz\tSF");
        for f in 0..figure.frames {
            if no_data.binary_search(&(f, i)).is_ok() {
                let _ = writeln!(out, "{}{}", f + 1, "\t9999999".repeat(7));
                continue;
            }
            let t = figure.translations[f * n + i] - figure.rest[i];
            let a = options.order.angles(figure.rotations[f * n + i]);
            let _ = writeln!(
                out,
                "{}\t{}\t{}\t{}\t{}\t{}\t{}\t1",
                f + 1,
                t.x,
                t.y,
                t.z,
                a[0].to_degrees(),
                a[1].to_degrees(),
                a[2].to_degrees()
            );
        }
    }
    let _ = writeln!(out, "[EndOfFile]");
    out
}
