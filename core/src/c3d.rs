//! The C3D reader: the 3D points of a C3D file (c3d.org's format: a 512-byte
//! header, a parameter section of groups and parameters, then the frames).
//!
//! Read: the three processor types (Intel, DEC/VAX, MIPS big-endian),
//! integer data scaled by `POINT:SCALE` and floating-point data, residuals
//! (< 0 is missing), `POINT:LABELS` with `LABELS2`, `LABELS3` … past 255
//! points, `POINT:UNITS`, `POINT:RATE`, the first frame from the header or
//! `TRIAL:ACTUAL_START_FIELD`, and frame counts past 65 535. Analog channels,
//! force plates and events are skipped over, and a warning says so.
//!
//! Every read is checked against the file's length: a truncated or lying
//! file gives an error at a byte offset, or a warning where the points can
//! still be read (fewer frames than the header says), never a panic.
//!
//! Why not a crate: `c3dio` 0.8 (the one maintained Rust reader) cannot read
//! the Motive-written `kinematics_tennis_serve.c3d` fixture (it reads past the
//! parameter section's zero-length terminator and fails with
//! `InvalidDataType`) and panics on some inputs with a few bytes changed (its
//! parameter parser indexes slices unchecked) — see `docs/decisions.md`.

use std::collections::HashMap;

use glam::DVec3;

use crate::motion::{MISSING, Motion, Units};
use crate::report::{Location, ParseError, Warning, WarningCode};

/// Choices the file cannot settle by itself.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ReadOptions {
    /// Treat a valid sample at exactly (0, 0, 0) as missing (some writers
    /// mark gaps with zeros but a non-negative residual).
    pub zeros_are_missing: bool,
}

/// How the file stores numbers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Processor {
    /// Little-endian IEEE (processor byte 84).
    Intel,
    /// Little-endian integers, VAX F-floats (85).
    Dec,
    /// Big-endian IEEE (86).
    Mips,
}

impl Processor {
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Intel => "Intel",
            Self::Dec => "DEC",
            Self::Mips => "MIPS",
        }
    }
}

/// A read C3D file: its points as a motion, and what else it held.
#[derive(Clone, Debug)]
pub struct C3dFile {
    pub motion: Motion,
    pub processor: Processor,
    /// Whether the points were stored as floats (`POINT:SCALE` < 0).
    pub float_data: bool,
    /// Analog samples per 3D frame (all channels), not loaded.
    pub analog_per_frame: usize,
    pub warnings: Vec<Warning>,
}

const BLOCK: usize = 512;

fn err(at: usize, message: impl Into<String>) -> ParseError {
    ParseError {
        location: Location::Byte(at as u64),
        message: message.into(),
    }
}

fn warning(code: WarningCode, at: Option<usize>, message: String) -> Warning {
    Warning {
        code,
        location: at.map(|b| Location::Byte(b as u64)),
        message,
    }
}

/// The file's bytes with reads checked and decoded for its processor.
struct Bytes<'a> {
    b: &'a [u8],
    processor: Processor,
}

impl Bytes<'_> {
    fn get<const N: usize>(&self, at: usize, what: &str) -> Result<[u8; N], ParseError> {
        at.checked_add(N)
            .and_then(|end| self.b.get(at..end))
            .and_then(|s| <[u8; N]>::try_from(s).ok())
            .ok_or_else(|| {
                err(
                    at,
                    format!(
                        "the file ends (at {} bytes) inside {what}, which needs {N} bytes here",
                        self.b.len()
                    ),
                )
            })
    }

    fn u8(&self, at: usize, what: &str) -> Result<u8, ParseError> {
        Ok(self.get::<1>(at, what)?[0])
    }

    fn i8(&self, at: usize, what: &str) -> Result<i8, ParseError> {
        Ok(i8::from_ne_bytes(self.get::<1>(at, what)?))
    }

    fn i16(&self, at: usize, what: &str) -> Result<i16, ParseError> {
        let b = self.get::<2>(at, what)?;
        Ok(self.decode_i16(b))
    }

    fn u16(&self, at: usize, what: &str) -> Result<u16, ParseError> {
        Ok(self.i16(at, what)?.cast_unsigned())
    }

    fn f32(&self, at: usize, what: &str) -> Result<f32, ParseError> {
        let b = self.get::<4>(at, what)?;
        Ok(self.decode_f32(b))
    }

    #[inline]
    fn decode_i16(&self, b: [u8; 2]) -> i16 {
        match self.processor {
            Processor::Intel | Processor::Dec => i16::from_le_bytes(b),
            Processor::Mips => i16::from_be_bytes(b),
        }
    }

    #[inline]
    fn decode_f32(&self, b: [u8; 4]) -> f32 {
        match self.processor {
            Processor::Intel => f32::from_le_bytes(b),
            Processor::Mips => f32::from_be_bytes(b),
            Processor::Dec => dec_f32(b),
        }
    }
}

/// A VAX F-float: two little-endian 16-bit words, the first holding sign,
/// exponent and the fraction's top; exponent bias 128 with the hidden bit
/// at 0.1, so the IEEE number with the same bits (words swapped) is 4× it.
#[inline]
fn dec_f32(b: [u8; 4]) -> f32 {
    let bits = u32::from_le_bytes([b[2], b[3], b[0], b[1]]);
    f32::from_bits(bits) / 4.0
}

/// A parameter: its type, dimensions and where its data lies.
#[derive(Clone, Debug)]
struct Param {
    kind: i8,
    dims: Vec<usize>,
    data: usize,
    /// Byte offset of the parameter's record, for messages.
    at: usize,
}

impl Param {
    fn elem_size(&self) -> usize {
        usize::from(self.kind.unsigned_abs())
    }

    /// Elements: 1 for a scalar (no dimensions), else their product
    /// (saturating: a lying product fails the bounds check that follows).
    fn count(&self) -> usize {
        self.dims.iter().fold(1usize, |a, &d| a.saturating_mul(d))
    }
}

/// The parameter section, by `GROUP:NAME` in upper case.
struct Params {
    map: HashMap<String, Param>,
}

impl Params {
    fn get(&self, group: &str, name: &str) -> Option<&Param> {
        self.map.get(&format!("{group}:{name}"))
    }

    /// The parameter's values as numbers, whatever their stored type.
    fn numbers(&self, f: &Bytes<'_>, group: &str, name: &str) -> Option<Vec<f64>> {
        let p = self.get(group, name)?;
        (0..p.count())
            .map(|k| {
                let at = p.data + k * p.elem_size();
                match p.kind {
                    1 => f.u8(at, "a parameter").ok().map(f64::from),
                    2 => f.i16(at, "a parameter").ok().map(f64::from),
                    4 => f.f32(at, "a parameter").ok().map(f64::from),
                    _ => None,
                }
            })
            .collect()
    }

    fn number(&self, f: &Bytes<'_>, group: &str, name: &str) -> Option<f64> {
        self.numbers(f, group, name)?.first().copied()
    }

    /// A 16-bit count that writers store as signed: read as unsigned.
    fn count16(&self, f: &Bytes<'_>, group: &str, name: &str) -> Option<u64> {
        let p = self.get(group, name)?;
        match p.kind {
            2 => f.u16(p.data, "a parameter").ok().map(u64::from),
            _ => self
                .number(f, group, name)
                .filter(|v| v.is_finite() && *v >= 0.0)
                .map(|v| {
                    #[expect(
                        clippy::cast_possible_truncation,
                        clippy::cast_sign_loss,
                        reason = "checked finite and not negative; saturates"
                    )]
                    let n = v as u64;
                    n
                }),
        }
    }

    /// A character parameter as strings: dims `[len, n]` give n strings.
    fn strings(&self, f: &Bytes<'_>, group: &str, name: &str) -> Option<Vec<String>> {
        let p = self.get(group, name)?;
        if p.kind != -1 {
            return None;
        }
        let (len, n) = match p.dims[..] {
            [] => (1, 1),
            [len] => (len, 1),
            [len, n, ..] => (len, n),
        };
        (0..n)
            .map(|k| {
                let at = p.data + k * len;
                let raw = f.b.get(at..at.checked_add(len)?)?;
                let text: String = match std::str::from_utf8(raw) {
                    Ok(s) => s.to_owned(),
                    Err(_) => raw.iter().map(|&c| char::from(c)).collect(),
                };
                Some(text.trim_end_matches(['\0', ' ']).trim_start().to_owned())
            })
            .collect()
    }
}

fn read_params(
    f: &Bytes<'_>,
    start: usize,
    warnings: &mut Vec<Warning>,
) -> Result<Params, ParseError> {
    let mut groups: HashMap<u8, String> = HashMap::new();
    let mut raw: Vec<(u8, String, Param)> = Vec::new();
    let mut at = start + 4;
    loop {
        // A zero name length, the file's end, or a zero offset ends it.
        let Ok(name_len) = f.i8(at, "a parameter record") else {
            warnings.push(warning(
                WarningCode::HeaderValue,
                Some(at),
                "the parameter section runs to the end of the file without its terminator; the parameters read so far are used".to_owned(),
            ));
            break;
        };
        if name_len == 0 {
            break;
        }
        let id = f.i8(at + 1, "a parameter record")?;
        let name_len = usize::from(name_len.unsigned_abs());
        let name_bytes =
            f.b.get(at + 2..at + 2 + name_len)
                .ok_or_else(|| err(at + 2, "the file ends inside a parameter name"))?;
        let name: String = name_bytes
            .iter()
            .map(|&c| char::from(c).to_ascii_uppercase())
            .collect();
        let next_at = at + 2 + name_len;
        let offset = f.i16(next_at, "a parameter record's offset")?;
        if id < 0 {
            groups.insert(id.unsigned_abs(), name);
        } else if id > 0 {
            let kind = f.i8(next_at + 2, "a parameter's type")?;
            if !matches!(kind, -1 | 1 | 2 | 4) {
                return Err(err(
                    next_at + 2,
                    format!(
                        "parameter {name}: expected a data type of -1 (char), 1 (byte), 2 (integer) or 4 (float), found {kind}"
                    ),
                ));
            }
            let ndims = usize::from(f.u8(next_at + 3, "a parameter's dimensions")?);
            let dims_at = next_at + 4;
            let dims: Vec<usize> =
                f.b.get(dims_at..dims_at + ndims)
                    .ok_or_else(|| {
                        err(
                            dims_at,
                            format!("parameter {name}: the file ends inside its dimensions"),
                        )
                    })?
                    .iter()
                    .map(|&d| usize::from(d))
                    .collect();
            let param = Param {
                kind,
                dims,
                data: dims_at + ndims,
                at,
            };
            let size = param.count().saturating_mul(param.elem_size());
            if param.data.saturating_add(size) > f.b.len() {
                return Err(err(
                    param.data,
                    format!(
                        "parameter {name}: its {size} bytes of data run past the end of the file"
                    ),
                ));
            }
            raw.push((id.unsigned_abs(), name, param));
        }
        if offset <= 0 {
            // 0 marks the last record; a negative offset would loop.
            if offset < 0 {
                warnings.push(warning(
                    WarningCode::HeaderValue,
                    Some(next_at),
                    format!("a parameter record points backwards (offset {offset}); the parameters read so far are used"),
                ));
            }
            break;
        }
        at = next_at + usize::from(offset.cast_unsigned());
    }
    let mut map = HashMap::new();
    for (id, name, param) in raw {
        let group = groups
            .get(&id)
            .cloned()
            .unwrap_or_else(|| format!("GROUP{id}"));
        map.insert(format!("{group}:{name}"), param);
    }
    Ok(Params { map })
}

/// Reads a C3D file from its bytes.
///
/// # Errors
/// A [`ParseError`] at the byte where the file stops making sense.
#[expect(
    clippy::too_many_lines,
    reason = "one pass over the header and parameters, in file order"
)]
pub fn read(bytes: &[u8], options: &ReadOptions) -> Result<C3dFile, ParseError> {
    let mut warnings = Vec::new();
    if bytes.len() < BLOCK {
        return Err(err(
            bytes.len(),
            format!(
                "the file ends at {} bytes, inside the 512-byte C3D header",
                bytes.len()
            ),
        ));
    }
    if bytes[1] != 0x50 {
        return Err(err(
            1,
            format!(
                "expected the C3D key 0x50 at byte 1, found 0x{:02x}; this is not a C3D file",
                bytes[1]
            ),
        ));
    }
    let param_block = usize::from(bytes[0]);
    if param_block == 0 {
        return Err(err(
            0,
            "the header's parameter block number is 0; expected 1 or more",
        ));
    }
    let param_start = (param_block - 1) * BLOCK;
    let processor_at = param_start + 3;
    let processor = match bytes.get(processor_at) {
        Some(84) => Processor::Intel,
        Some(85) => Processor::Dec,
        Some(86) => Processor::Mips,
        Some(other) => {
            return Err(err(
                processor_at,
                format!(
                    "expected the processor type 84 (Intel), 85 (DEC) or 86 (MIPS), found {other}"
                ),
            ));
        }
        None => {
            return Err(err(
                param_start,
                format!(
                    "the parameter section should start at byte {param_start}, past the file's end"
                ),
            ));
        }
    };
    let f = Bytes {
        b: bytes,
        processor,
    };
    let header_points = f.u16(2, "the header")?;
    let analog_per_frame = usize::from(f.u16(4, "the header")?);
    let header_first = f.u16(6, "the header")?;
    let header_last = f.u16(8, "the header")?;
    let header_scale = f.f32(12, "the header")?;
    let header_data_block = f.u16(16, "the header")?;
    let header_rate = f.f32(20, "the header")?;

    let params = read_params(&f, param_start, &mut warnings)?;

    // Points.
    let points = match params.count16(&f, "POINT", "USED") {
        Some(n) => {
            if n != u64::from(header_points) {
                warnings.push(warning(
                    WarningCode::HeaderMarkerCount,
                    params.get("POINT", "USED").map(|p| p.at),
                    format!("POINT:USED is {n} but the header says {header_points} points; POINT:USED is used"),
                ));
            }
            usize::try_from(n).unwrap_or(usize::MAX)
        }
        None => usize::from(header_points),
    };
    // Scale and value format.
    let scale = match params.number(&f, "POINT", "SCALE") {
        Some(s) if s.is_finite() && s != 0.0 => s,
        _ => f64::from(header_scale),
    };
    if !scale.is_finite() || scale == 0.0 {
        return Err(err(
            12,
            format!("expected a non-zero POINT:SCALE, found {scale}"),
        ));
    }
    let float_data = scale < 0.0;
    let value_size = if float_data { 4 } else { 2 };
    // Rate.
    let rate = match params.number(&f, "POINT", "RATE") {
        Some(r) if r.is_finite() && r > 0.0 => r,
        _ => f64::from(header_rate),
    };
    if !(rate.is_finite() && rate > 0.0) {
        return Err(err(
            20,
            format!("expected a positive point rate in POINT:RATE or the header, found {rate}"),
        ));
    }
    // Where the frames are.
    let data_block = match params.count16(&f, "POINT", "DATA_START") {
        Some(b) if b > 0 => {
            if b != u64::from(header_data_block) {
                warnings.push(warning(
                    WarningCode::HeaderValue,
                    Some(16),
                    format!("POINT:DATA_START is block {b} but the header says {header_data_block}; POINT:DATA_START is used"),
                ));
            }
            usize::try_from(b).unwrap_or(usize::MAX)
        }
        _ => usize::from(header_data_block),
    };
    if data_block == 0 {
        return Err(err(
            16,
            "the header's data block number is 0; expected 1 or more",
        ));
    }
    let data_start = (data_block - 1).saturating_mul(BLOCK);
    // First frame and frame count: the header's 16-bit fields, or the
    // TRIAL parameters that hold them as two 16-bit words past 65 535.
    let long_field = |name: &str| -> Option<u64> {
        let p = params.get("TRIAL", name)?;
        if p.kind != 2 || p.count() < 2 {
            return None;
        }
        let lo = u64::from(f.u16(p.data, "a parameter").ok()?);
        let hi = u64::from(f.u16(p.data + 2, "a parameter").ok()?);
        Some(lo + (hi << 16))
    };
    let header_range = (u64::from(header_first), u64::from(header_last));
    let (first, last) = match (
        long_field("ACTUAL_START_FIELD"),
        long_field("ACTUAL_END_FIELD"),
    ) {
        (Some(a), Some(b)) if b >= a && a > 0 => {
            // The header's 16-bit fields saturate past 65 535; below that
            // the two should agree.
            if (a, b) != header_range && header_range.1 < 65_535 {
                warnings.push(warning(
                    WarningCode::HeaderFrameCount,
                    params.get("TRIAL", "ACTUAL_END_FIELD").map(|p| p.at),
                    format!(
                        "TRIAL:ACTUAL_START_FIELD/END_FIELD give frames {a}–{b} but the header {}–{}; the TRIAL fields are used",
                        header_range.0, header_range.1
                    ),
                ));
            }
            (a, b)
        }
        _ => header_range,
    };
    let mut frames = if last >= first { last - first + 1 } else { 0 };
    if let Some(n) = params.count16(&f, "POINT", "FRAMES")
        && n != frames
        && !(frames > 65_535 && n == (frames & 0xFFFF))
    {
        // POINT:FRAMES (written as a float past 32 767 by some writers) is
        // often the better count when the header's last frame wrapped.
        if last < first || n > frames {
            warnings.push(warning(
                WarningCode::HeaderFrameCount,
                Some(8),
                format!("the header's frames {first}–{last} give {frames} frames but POINT:FRAMES is {n}; POINT:FRAMES is used"),
            ));
            frames = n;
        } else {
            warnings.push(warning(
                WarningCode::HeaderFrameCount,
                Some(8),
                format!("POINT:FRAMES is {n} but the header's frames {first}–{last} give {frames}; the header is used"),
            ));
        }
    }
    if points == 0 {
        // Nothing to read per frame, so no count to trust either.
        frames = 0;
    }
    let per_frame = points
        .saturating_mul(4)
        .saturating_add(analog_per_frame)
        .saturating_mul(value_size);
    let available = bytes
        .len()
        .saturating_sub(data_start)
        .checked_div(per_frame)
        .map_or(frames, |n| n as u64);
    if points > 0 && available < frames {
        warnings.push(warning(
            WarningCode::HeaderFrameCount,
            Some(bytes.len()),
            format!(
                "the header says {frames} frames but the file holds {available} complete frames from byte {data_start}; the {available} are read"
            ),
        ));
        frames = available;
    }
    let frames = usize::try_from(frames).unwrap_or(usize::MAX);
    if points > 0 && data_start >= bytes.len() && frames > 0 {
        return Err(err(
            data_start,
            "the data section starts past the end of the file",
        ));
    }

    // Labels.
    let mut labels = params.strings(&f, "POINT", "LABELS").unwrap_or_default();
    for k in 2.. {
        if labels.len() >= points {
            break;
        }
        match params.strings(&f, "POINT", &format!("LABELS{k}")) {
            Some(more) => labels.extend(more),
            None => break,
        }
    }
    if labels.len() < points {
        warnings.push(warning(
            WarningCode::HeaderMarkerCount,
            params.get("POINT", "LABELS").map(|p| p.at),
            format!(
                "{points} points but {} labels; the rest are named M001, M002, …",
                labels.len()
            ),
        ));
    }
    labels.truncate(points);
    let mut names: Vec<String> = (0..points)
        .map(|k| match labels.get(k) {
            Some(l) if !l.is_empty() => l.clone(),
            _ => format!("M{:03}", k + 1),
        })
        .collect();
    if let Some(w) = crate::report::make_unique(&mut names, None) {
        warnings.push(w);
    }
    // Units.
    let units = match params
        .strings(&f, "POINT", "UNITS")
        .and_then(|u| u.into_iter().next())
    {
        Some(u) if !u.is_empty() => Units::new(&u),
        _ => {
            warnings.push(warning(
                WarningCode::UnknownUnits,
                None,
                "POINT:UNITS is missing; positions are taken as mm".to_owned(),
            ));
            Units::new("mm")
        }
    };
    if units.metres_per_unit().is_none() {
        warnings.push(warning(
            WarningCode::UnknownUnits,
            params.get("POINT", "UNITS").map(|p| p.at),
            format!(
                "units \"{}\" are not recognised; positions are kept as written, and errors and the root's curvature are computed taking them as mm",
                units.name
            ),
        ));
    }
    if analog_per_frame > 0 {
        let channels = params
            .count16(&f, "ANALOG", "USED")
            .map_or_else(String::new, |n| format!(" ({n} channels)"));
        warnings.push(warning(
            WarningCode::AnalogSkipped,
            None,
            format!("the file holds {analog_per_frame} analog samples per frame{channels}; Mokey reads the 3D points only"),
        ));
    }

    // The frames.
    let mut positions = Vec::with_capacity(frames.saturating_mul(points));
    let mut missing = vec![0usize; points];
    let (mut zeros, mut first_zero) = (0usize, None);
    let (mut non_finite, mut first_non_finite) = (0usize, None);
    let abs_scale = scale.abs();
    for frame in 0..frames {
        let row = data_start + frame * per_frame;
        for (m, count) in missing.iter_mut().enumerate() {
            let at = row + m * 4 * value_size;
            let (xyz, residual) = if float_data {
                let chunk = f.get::<16>(at, "a frame")?;
                let v = |k: usize| {
                    f64::from(f.decode_f32([
                        chunk[4 * k],
                        chunk[4 * k + 1],
                        chunk[4 * k + 2],
                        chunk[4 * k + 3],
                    ]))
                };
                ([v(0), v(1), v(2)], v(3))
            } else {
                let chunk = f.get::<8>(at, "a frame")?;
                let v = |k: usize| f64::from(f.decode_i16([chunk[2 * k], chunk[2 * k + 1]]));
                ([v(0) * abs_scale, v(1) * abs_scale, v(2) * abs_scale], v(3))
            };
            let p = if residual < 0.0 {
                MISSING
            } else if !xyz.iter().all(|v| v.is_finite()) {
                non_finite += 1;
                first_non_finite.get_or_insert(at);
                MISSING
            } else if xyz == [0.0; 3] {
                zeros += 1;
                first_zero.get_or_insert(at);
                if options.zeros_are_missing {
                    MISSING
                } else {
                    DVec3::ZERO
                }
            } else {
                DVec3::from_array(xyz)
            };
            *count += usize::from(!crate::motion::is_present(p));
            positions.push(p);
        }
    }
    if non_finite > 0 {
        warnings.push(warning(
            WarningCode::NonFinite,
            first_non_finite,
            format!("{non_finite} samples hold a value that is not a finite number; they are read as missing"),
        ));
    }
    if zeros > 0 {
        let message = if options.zeros_are_missing {
            format!("{zeros} samples at exactly (0, 0, 0) are read as missing, as asked")
        } else {
            format!(
                "{zeros} samples are exactly (0, 0, 0) with a valid residual, which some writers use for a gap; they are kept as positions (ask for zeros as missing if they are gaps)"
            )
        };
        warnings.push(warning(WarningCode::ZeroSamples, first_zero, message));
    }
    let first_frame = i64::try_from(first.max(1)).unwrap_or(1);
    let frame_numbers: Vec<i64> = (0..frames).map(|k| first_frame + k as i64).collect();
    #[expect(
        clippy::cast_precision_loss,
        reason = "frame indices are far below 2^53"
    )]
    let times: Vec<f64> = (0..frames).map(|k| k as f64 / rate).collect();
    let motion = Motion::counted(names, rate, units, frame_numbers, times, positions, missing);
    warnings.extend(crate::motion::missing_warnings(&motion));
    Ok(C3dFile {
        motion,
        processor,
        float_data,
        analog_per_frame,
        warnings,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dec_floats_decode() {
        // 1.0 as a VAX F-float: exponent 129, fraction 0 → bytes 80 40 00 00.
        assert_eq!(dec_f32([0x80, 0x40, 0x00, 0x00]), 1.0);
        // -2.5: sign, exponent 130, fraction .25 → 0xC120 0x0000.
        assert_eq!(dec_f32([0x20, 0xC1, 0x00, 0x00]), -2.5);
    }

    #[test]
    fn short_or_foreign_input_is_an_error_at_a_byte() {
        assert!(matches!(
            read(b"", &ReadOptions::default()).unwrap_err().location,
            Location::Byte(0)
        ));
        let mut block = vec![0u8; 512];
        block[0] = 2;
        let e = read(&block, &ReadOptions::default()).unwrap_err();
        assert_eq!(e.location, Location::Byte(1));
        block[1] = 0x50;
        let e = read(&block, &ReadOptions::default()).unwrap_err();
        assert_eq!(e.location, Location::Byte(512));
    }
}
