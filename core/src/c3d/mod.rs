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

use glam::DVec3;

use crate::diagnostics::{ParseError, Warning, WarningCode};
use crate::motion::{MISSING, Motion, Units};

mod bytes;
pub use bytes::Processor;
use bytes::{BLOCK, Bytes, err, warning};

mod params;
use params::read_params;

/// Choices the file cannot settle by itself.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ReadOptions {
    /// Treat a valid sample at exactly (0, 0, 0) as missing (some writers
    /// mark gaps with zeros but a non-negative residual).
    pub zeros_are_missing: bool,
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
    if let Some(w) = crate::diagnostics::make_unique(&mut names, None) {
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
    use super::bytes::dec_f32;
    use super::*;
    use crate::diagnostics::Location;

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
