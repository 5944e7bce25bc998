//! Numbers as the rows write them: the general value parser, and the fast
//! path for the common tab-separated plain-decimal row (the reader's hot
//! loop).

use super::*;

/// One value field of a data row.
#[derive(Clone, Copy)]
pub(super) enum Value {
    Number(f64),
    /// Blank, or NaN in any spelling.
    Missing,
    /// `inf` and the like.
    Infinite,
}

/// Powers of ten that are exact in an `f64`.
pub(super) const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

#[inline]
pub(super) fn parse_value(field: &[u8]) -> Option<Value> {
    if field.is_empty() {
        return Some(Value::Missing);
    }
    match fast_float2::parse::<f64, _>(field) {
        Ok(v) if v.is_finite() => Some(Value::Number(v)),
        Ok(v) if v.is_nan() => Some(Value::Missing),
        Ok(_) => Some(Value::Infinite),
        Err(_) => {
            // MSVC's spellings of NaN, as old Windows exporters write them.
            let lower = field.to_ascii_lowercase();
            let unsigned = lower.strip_prefix(b"-").unwrap_or(&lower);
            matches!(
                unsigned,
                b"1.#qnan" | b"1.#snan" | b"1.#ind" | b"nan(ind)" | b"1.#inf"
            )
            .then_some(Value::Missing)
        }
    }
}

pub(super) fn parse_integer(field: &[u8]) -> Option<i64> {
    if let Some(v) = std::str::from_utf8(field)
        .ok()
        .and_then(|s| s.parse::<i64>().ok())
    {
        return Some(v);
    }
    match fast_float2::parse::<f64, _>(field) {
        Ok(v) if v.is_finite() && v.fract() == 0.0 && v.abs() < 9.0e15 =>
        {
            #[expect(
                clippy::cast_possible_truncation,
                reason = "checked integral and in range"
            )]
            Some(v as i64)
        }
        _ => None,
    }
}

/// The value of 8 ASCII digits read little-endian (fast_float's SWAR).
#[inline]
pub(super) fn eight_digits(mut v: u64) -> u64 {
    const MASK: u64 = 0x0000_00FF_0000_00FF;
    const MUL1: u64 = 0x000F_4240_0000_0064;
    const MUL2: u64 = 0x0000_2710_0000_0001;
    v = v.wrapping_sub(0x3030_3030_3030_3030);
    v = v.wrapping_mul(10).wrapping_add(v >> 8);
    ((v & MASK)
        .wrapping_mul(MUL1)
        .wrapping_add(((v >> 16) & MASK).wrapping_mul(MUL2)))
        >> 32
}

/// Digits from `i`, eight at a time: adds them to `mantissa`, returns the
/// new index and how many digits there were. Gives up (`None`) past 19.
#[inline(always)]
pub(super) fn digits(
    line: &[u8],
    mut i: usize,
    mantissa: &mut u64,
    count: &mut usize,
) -> Option<usize> {
    loop {
        let v = word(line, i);
        let n = (non_digits(v).trailing_zeros() / 8) as usize;
        if n == 0 {
            return Some(i);
        }
        if *count + n > 19 {
            return None;
        }
        *mantissa = mantissa
            .wrapping_mul(POW10_INT[n])
            .wrapping_add(leading_digits(v, n));
        *count += n;
        i += n;
        if n < 8 {
            return Some(i);
        }
    }
}

/// A tab-separated field that is blank or a plain decimal, parsed where it
/// stands: the value and the index of the tab (or the line's end) after it.
/// `None` sends the field to the full parser (exponents, NaN, long
/// mantissas, anything odd), which gives the same value for what this takes.
#[inline(always)]
pub(super) fn fast_tab_field(line: &[u8], start: usize) -> Option<(Value, usize)> {
    let mut i = start;
    while line.get(i) == Some(&b' ') {
        i += 1;
    }
    let negative = match line.get(i) {
        None | Some(b'\t') => return Some((Value::Missing, i)),
        Some(b'-') => {
            i += 1;
            true
        }
        Some(b'+') => {
            i += 1;
            false
        }
        Some(_) => false,
    };
    let mut mantissa = 0u64;
    let mut count = 0usize;
    i = digits(line, i, &mut mantissa, &mut count)?;
    let mut fraction = 0usize;
    if line.get(i) == Some(&b'.') {
        let before = count;
        i = digits(line, i + 1, &mut mantissa, &mut count)?;
        fraction = count - before;
    }
    if count == 0 || mantissa >= 1 << 53 || fraction >= POW10.len() {
        return None;
    }
    while line.get(i) == Some(&b' ') {
        i += 1;
    }
    if i < line.len() && line[i] != b'\t' {
        return None;
    }
    #[expect(clippy::cast_precision_loss, reason = "mantissa < 2^53 is exact")]
    let v = mantissa as f64 / POW10[fraction];
    Some((Value::Number(if negative { -v } else { v }), i))
}

/// Eight bytes from `i`, little-endian, padded with NUL (a non-digit, and
/// not a tab) past the end of `buf`.
#[inline(always)]
pub(super) fn word(buf: &[u8], i: usize) -> u64 {
    match buf.get(i..).and_then(|b| b.first_chunk::<8>()) {
        Some(bytes) => u64::from_le_bytes(*bytes),
        None => word_at_end(buf, i),
    }
}

/// [`word`] within eight bytes of the end (once per row at most).
#[cold]
pub(super) fn word_at_end(buf: &[u8], i: usize) -> u64 {
    let mut w = [0u8; 8];
    for (w, b) in w.iter_mut().zip(buf.get(i..).unwrap_or_default()) {
        *w = *b;
    }
    u64::from_le_bytes(w)
}

/// The high bit of each byte of `v` that is not an ASCII digit. After
/// `^ '0'` digits are 0..=9 and `+ 0x76` reaches 0x80 from 10 on; a carry
/// only leaves a byte that is flagged already, so the lowest flag is exact,
/// which is all that is used.
#[inline(always)]
pub(super) fn non_digits(v: u64) -> u64 {
    let x = v ^ 0x3030_3030_3030_3030;
    (x.wrapping_add(0x7676_7676_7676_7676) | x) & 0x8080_8080_8080_8080
}

/// The value of the first `n` (0..=8) ASCII digits of `v` (little-endian:
/// the first byte is the most significant digit).
#[inline(always)]
pub(super) fn leading_digits(v: u64, n: usize) -> u64 {
    // Keep the n digits, move them to the top and fill the low (most
    // significant) places with '0', so the 8-digit SWAR gives their value.
    let shift = 64 - 8 * n as u32;
    let aligned = v.checked_shl(shift).unwrap_or(0)
        | 0x3030_3030_3030_3030u64
            .checked_shr(8 * n as u32)
            .unwrap_or(0);
    eight_digits(aligned)
}

/// Powers of ten to 10¹⁹ as integers.
pub(super) const POW10_INT: [u64; 20] = {
    let mut p = [1u64; 20];
    let mut k = 1;
    while k < 20 {
        p[k] = p[k - 1] * 10;
        k += 1;
    }
    p
};

/// The field at `s` of the row `buf` (`len` bytes long), when it
/// is a plain decimal — an optional `-`, at most 7 integer digits, an
/// optional `.` and at most 16 fraction digits, 19 digits at most and one
/// at least, mantissa below 2⁵³ (Clinger's fast path: divided by an exact
/// power of ten, correctly rounded) — ended by a tab or the row's end:
/// the value and the end. `None` for anything else.
#[inline(always)]
pub(super) fn plain_decimal(buf: &[u8], s: usize, len: usize) -> Option<(f64, usize)> {
    let negative = buf.get(s) == Some(&b'-');
    let p = s + usize::from(negative);
    let w = word(buf, p);
    let ip = (non_digits(w).trailing_zeros() / 8) as usize;
    if ip == 8 {
        return None;
    }
    let dot = p + ip;
    let (f, frac, e) = if buf.get(dot) == Some(&b'.') {
        let q = dot + 1;
        let lo = word(buf, q);
        let n1 = (non_digits(lo).trailing_zeros() / 8) as usize;
        if n1 < 8 {
            (n1, leading_digits(lo, n1), q + n1)
        } else {
            let hi = word(buf, q + 8);
            let n2 = (non_digits(hi).trailing_zeros() / 8) as usize;
            if n2 == 8 {
                return None;
            }
            let value = eight_digits(lo) * POW10_INT[n2] + leading_digits(hi, n2);
            (8 + n2, value, q + 8 + n2)
        }
    } else {
        (0, 0, dot)
    };
    if (e < len && buf.get(e) != Some(&b'\t')) || ip + f == 0 || ip + f > 19 {
        return None;
    }
    let mantissa = leading_digits(w, ip) * POW10_INT[f] + frac;
    if mantissa >= 1 << 53 {
        return None;
    }
    #[expect(clippy::cast_precision_loss, reason = "mantissa < 2^53 is exact")]
    let v = mantissa as f64 / POW10[f];
    Some((if negative { -v } else { v }, e))
}

/// `0\t0\t0` read little-endian, and the mask of its five bytes.
pub(super) const ZEROS: u64 = u64::from_le_bytes(*b"0\t0\t0\0\0\0");
pub(super) const ZEROS_MASK: u64 = 0xFF_FFFF_FFFF;

/// The markers of a tab-separated row from byte `pos`, when every value is
/// blank or a number and the row holds exactly the fields the markers need
/// (trailing blank fields allowed). Plain decimals go through
/// [`plain_decimal`], other numbers (exponents, long mantissas) through the
/// full parser, field by field. Pushes one sample per marker and returns
/// true; returns false, having pushed some, for anything else (NaN, spaces,
/// a partial or short row), which the general path then reads.
#[inline]
#[expect(
    clippy::too_many_arguments,
    reason = "the hot loop's state, passed apart so it borrows disjointly"
)]
pub(super) fn fast_row(
    line: &[u8],
    pos: usize,
    markers: usize,
    out: &mut Vec<DVec3>,
    missing: &mut [usize],
    zeros: &mut LineTally,
    n: usize,
    options: ReadOptions,
) -> bool {
    let Some(buf) = line.get(pos..) else {
        return false;
    };
    let len = buf.len();
    let mut s = 0usize;
    for count in missing.iter_mut().take(markers) {
        // `0 0 0`, as many exporters write a marker they lost, in one
        // comparison instead of three fields' parses.
        let w = word(buf, s);
        if w & ZEROS_MASK == ZEROS && (s + 5 == len || (w >> 40) & 0xFF == u64::from(b'\t')) {
            out.push(zero_sample(DVec3::ZERO, options, count, zeros, n));
            s += 6;
            continue;
        }
        let mut xyz = [0.0f64; 3];
        let mut blanks = 0;
        for slot in &mut xyz {
            if s > len {
                return false; // The row ended before this field.
            }
            if s == len || buf.get(s) == Some(&b'\t') {
                blanks += 1;
                s += 1;
                continue;
            }
            if let Some((v, e)) = plain_decimal(buf, s, len) {
                *slot = v;
                s = e + 1;
                continue;
            }
            // Another number (an exponent, a long mantissa): the full
            // parser, on this field alone.
            let e = memchr::memchr(b'\t', &buf[s..len]).map_or(len, |k| s + k);
            match fast_float2::parse::<f64, _>(&buf[s..e]) {
                Ok(v) if v.is_finite() => *slot = v,
                _ => return false,
            }
            s = e + 1;
        }
        out.push(match blanks {
            0 => {
                if xyz == [0.0; 3] {
                    zero_sample(DVec3::from_array(xyz), options, count, zeros, n)
                } else {
                    DVec3::from_array(xyz)
                }
            }
            3 => {
                *count += 1;
                MISSING
            }
            _ => return false, // A partial sample: the general path reports it.
        });
    }
    // What is left must be blank fields (trailing tabs, spaces).
    s >= len || buf[s..len].iter().all(|&b| b == b'\t' || b == b' ')
}

/// A sample read as (0, 0, 0) (signs of zero kept as written) on line `n`
/// by [`fast_row`]: tallied, and missing when the user asks, which adds to
/// the marker's `count`.
#[inline]
pub(super) fn zero_sample(
    p: DVec3,
    options: ReadOptions,
    count: &mut usize,
    zeros: &mut LineTally,
    n: usize,
) -> DVec3 {
    zeros.add(n);
    if options.zeros_are_missing {
        *count += 1;
        MISSING
    } else {
        p
    }
}

/// One marker's sample from its three value fields (missing where the row
/// was cut short).
#[inline]
pub(super) fn sample(
    triple: [Value; 3],
    options: ReadOptions,
    line: usize,
    tallies: &mut Tallies,
) -> DVec3 {
    let mut xyz = [0.0; 3];
    let mut numbers = 0;
    let mut infinite = false;
    for (k, v) in triple.iter().enumerate() {
        match v {
            Value::Number(x) => {
                xyz[k] = *x;
                numbers += 1;
            }
            Value::Infinite => infinite = true,
            Value::Missing => {}
        }
    }
    if infinite {
        tallies.infinite.add(line);
        return MISSING;
    }
    match numbers {
        3 => {
            if xyz == [0.0; 3] {
                tallies.zeros.add(line);
                if options.zeros_are_missing {
                    return MISSING;
                }
            }
            DVec3::from_array(xyz)
        }
        0 => MISSING,
        _ => {
            tallies.partial.add(line);
            MISSING
        }
    }
}
