//! A data row checked without converting its numbers, for a reader that
//! keeps no positions ([`super::SummaryParser`], behind `mokey info`).
//!
//! The row's bytes are classified 64 at a time into bit masks (tab, digit,
//! `0`, `.`, `-`), and the grammar of every field is checked on the masks
//! with a few carries, as simdjson checks its structure: a `-` only at a
//! field's start, at least one digit in a non-empty field, at most one `.`,
//! at most 20 bytes. A row that passes holds only plain decimals, so a
//! sample is missing exactly when its three fields are empty and (0, 0, 0)
//! exactly when none of its digits is non-zero (20 bytes cannot under- or
//! overflow an `f64`). Anything else — spaces, exponents, NaN, a partial
//! sample, extra values, a short row — is left to the reader's own path,
//! which is the reference: [`scan_row`] either counts exactly what that path
//! would count or counts nothing and says so.

use crate::diagnostics::LineTally;

/// The masks of a row, block by block, kept between rows so a row costs no
/// allocation.
#[derive(Debug, Default)]
pub(super) struct RowScan {
    /// Tabs, with a virtual one at the row's end.
    tabs: Vec<u64>,
    /// Field starts: the byte after each tab, and the row's first byte.
    starts: Vec<u64>,
    /// The tab that ends each field holding no non-zero digit.
    zero_ends: Vec<u64>,
    /// (marker, whether blank) of each missing or zero sample.
    events: Vec<(usize, bool)>,
}

/// The longest field the scan takes; longer ones go to the reader's path.
const MAX_FIELD: u8 = 20;

/// Tab, digit, `0`, `.` and `-` masks of 64 bytes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
struct Classes {
    tab: u64,
    digit: u64,
    zero: u64,
    dot: u64,
    minus: u64,
}

#[cfg(all(target_arch = "x86_64", target_feature = "sse2"))]
#[inline(always)]
fn classify(b: &[u8; 64]) -> Classes {
    use safe_arch::{
        cmp_eq_mask_i8_m128i, load_unaligned_m128i, m128i, max_u8_m128i, move_mask_i8_m128i,
        set_splat_i8_m128i, sub_i8_m128i,
    };
    #[expect(clippy::cast_possible_wrap, reason = "ASCII bytes as the i8 lanes")]
    let splat = |c: u8| set_splat_i8_m128i(c as i8);
    let (tab, zero, dot, minus, nine) = (
        splat(b'\t'),
        splat(b'0'),
        splat(b'.'),
        splat(b'-'),
        splat(9),
    );
    let mut c = Classes::default();
    for (k, lane) in b.chunks_exact(16).enumerate() {
        let mut bytes = [0u8; 16];
        bytes.copy_from_slice(lane);
        let v = load_unaligned_m128i(&bytes);
        #[expect(clippy::cast_sign_loss, reason = "movemask's 16 bits")]
        let mask = |x: m128i| u64::from(move_mask_i8_m128i(x) as u16) << (16 * k);
        c.tab |= mask(cmp_eq_mask_i8_m128i(v, tab));
        c.zero |= mask(cmp_eq_mask_i8_m128i(v, zero));
        c.dot |= mask(cmp_eq_mask_i8_m128i(v, dot));
        c.minus |= mask(cmp_eq_mask_i8_m128i(v, minus));
        // A digit: byte − '0' ≤ 9 as unsigned, i.e. max(byte − '0', 9) = 9.
        let above = max_u8_m128i(sub_i8_m128i(v, zero), nine);
        c.digit |= mask(cmp_eq_mask_i8_m128i(above, nine));
    }
    c
}

/// The masks on other targets (wasm32, aarch64).
#[cfg(not(all(target_arch = "x86_64", target_feature = "sse2")))]
#[inline(always)]
fn classify(b: &[u8; 64]) -> Classes {
    classify_bytes(b)
}

/// The same masks a byte at a time.
#[cfg_attr(
    all(target_arch = "x86_64", target_feature = "sse2", not(test)),
    expect(
        dead_code,
        reason = "the SSE2 masks are used here; tested against these"
    )
)]
#[inline(always)]
fn classify_bytes(b: &[u8; 64]) -> Classes {
    let mut c = Classes::default();
    for (i, &x) in b.iter().enumerate() {
        c.tab |= u64::from(x == b'\t') << i;
        c.digit |= u64::from(x.is_ascii_digit()) << i;
        c.zero |= u64::from(x == b'0') << i;
        c.dot |= u64::from(x == b'.') << i;
        c.minus |= u64::from(x == b'-') << i;
    }
    c
}

/// `a + b + carry` over 64 bits, the carry passed on to the next block.
#[inline(always)]
fn add_carry(a: u64, b: u64, carry: &mut bool) -> u64 {
    let (s, o1) = a.overflowing_add(b);
    let (s, o2) = s.overflowing_add(u64::from(*carry));
    *carry = o1 | o2;
    s
}

/// `x << k` with the top `k` bits of the block before shifted in.
#[inline(always)]
fn shl(x: u64, before: u64, k: u32) -> u64 {
    (x << k) | (before >> (64 - k))
}

/// Checks the marker fields of a tab-separated row (`buf` starts at the
/// first marker's X) and, when every field is blank or a plain decimal of at
/// most [`MAX_FIELD`] bytes and every sample is whole or wholly blank, counts
/// its missing samples into `missing` and its (0, 0, 0) samples into `zeros`
/// (missing too where `zeros_are_missing`) as the reader's own path would,
/// and returns true. Returns false, having counted nothing, otherwise.
pub(super) fn scan_row(
    buf: &[u8],
    missing: &mut [usize],
    zeros: &mut LineTally,
    line: usize,
    zeros_are_missing: bool,
    scan: &mut RowScan,
) -> bool {
    let markers = missing.len();
    let len = buf.len();
    let blocks = (len + 1).div_ceil(64);
    scan.tabs.clear();
    scan.starts.clear();
    scan.zero_ends.clear();
    // Bits carried from the block before: a tab in its last byte (the row's
    // start counts as one), a dot there, the carries of three sums and the
    // run-length masks.
    let mut tab_top = 1u64;
    let mut dot_top = 0u64;
    let (mut c_digit, mut c_dot, mut c_zero) = (false, false, false);
    let (mut p1, mut p2, mut p4, mut p8) = (0u64, 0u64, 0u64, 0u64);
    let mut bad = 0u64;
    for k in 0..blocks {
        let at = 64 * k;
        let mut pad = [0u8; 64];
        let bytes: &[u8; 64] = match buf.get(at..).and_then(|b| b.first_chunk::<64>()) {
            Some(b) => b,
            None => {
                let rest = buf.get(at..).unwrap_or_default();
                pad[..rest.len()].copy_from_slice(rest);
                &pad
            }
        };
        let valid = if at + 64 <= len {
            u64::MAX
        } else {
            (1u64 << (len - at)) - 1
        };
        let c = classify(bytes);
        let mut tab = c.tab & valid;
        if (at..at + 64).contains(&len) {
            tab |= 1u64 << (len - at);
        }
        let (digit, dot, minus) = (c.digit & valid, c.dot & valid, c.minus & valid);
        let inside = valid | tab;
        let start = (tab << 1) | tab_top;
        tab_top = tab >> 63;
        // Only tabs, digits, dots and minus signs; a minus only at a start.
        bad |= (valid & !(tab | digit | dot | minus)) | (minus & !start);
        // From each field's start, the first tab or digit: a tab there that
        // is not itself a start ends a non-empty field without a digit.
        let r = add_carry(start, inside & !(tab | digit), &mut c_digit);
        bad |= r & tab & !start;
        // From the byte after each dot, the first tab or dot must be a tab.
        let after_dot = (dot << 1) | dot_top;
        dot_top = dot >> 63;
        bad |= add_carry(after_dot, inside & !(tab | dot), &mut c_dot) & dot;
        // No run of more than MAX_FIELD (16 + 4) bytes without a tab.
        let q1 = inside & !tab;
        let q2 = q1 & shl(q1, p1, 1);
        let q4 = q2 & shl(q2, p2, 2);
        let q8 = q4 & shl(q4, p4, 4);
        let q16 = q8 & shl(q8, p8, 8);
        bad |= q16 & shl(q4, p4, 16) & shl(q1, p1, u32::from(MAX_FIELD));
        (p1, p2, p4, p8) = (q1, q2, q4, q8);
        // From each start, the first tab or non-zero digit: a tab there ends
        // a field with no non-zero digit (blank, or a zero).
        let nonzero = digit & !c.zero;
        let r = add_carry(start, inside & !(tab | nonzero), &mut c_zero);
        scan.tabs.push(tab);
        scan.starts.push(start);
        scan.zero_ends.push(r & tab);
    }
    if bad != 0 {
        return false;
    }
    let need = 3 * markers;
    let mut before = 0usize;
    scan.events.clear();
    // The sample being gathered: its marker, its fields without a non-zero
    // digit, and how many of those are blank.
    let (mut marker, mut count, mut blank) = (usize::MAX, 0usize, 0usize);
    let close = |marker: usize, count: usize, blank: usize, events: &mut Vec<(usize, bool)>| {
        match (count, blank) {
            (_, 0) if count < 3 => true,
            (3, 0) => {
                events.push((marker, false));
                true
            }
            (3, 3) => {
                events.push((marker, true));
                true
            }
            _ => false, // A partial sample.
        }
    };
    for k in 0..blocks {
        let (tab, start, mut ends) = (scan.tabs[k], scan.starts[k], scan.zero_ends[k]);
        let here = tab.count_ones() as usize;
        if before + here > need {
            // Tabs past the last marker's must end blank fields.
            let mut past = tab;
            for _ in 0..need.saturating_sub(before) {
                past &= past.wrapping_sub(1);
            }
            if past & !start != 0 {
                return false;
            }
        }
        while ends != 0 {
            let bit = ends & ends.wrapping_neg();
            ends &= ends - 1;
            let field = before + (tab & (bit - 1)).count_ones() as usize;
            if field >= need {
                break;
            }
            if field / 3 != marker {
                if marker != usize::MAX && !close(marker, count, blank, &mut scan.events) {
                    return false;
                }
                (marker, count, blank) = (field / 3, 0, 0);
            }
            count += 1;
            blank += usize::from(bit & start != 0);
        }
        before += here;
    }
    if before < need || (marker != usize::MAX && !close(marker, count, blank, &mut scan.events)) {
        return false;
    }
    for &(m, is_blank) in &scan.events {
        if is_blank {
            missing[m] += 1;
        } else {
            zeros.add(line);
            if zeros_are_missing {
                missing[m] += 1;
            }
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn the_masks_are_the_bytes_classes(
            bytes in proptest::collection::vec(
                prop_oneof![Just(b'\t'), Just(b'0'), Just(b'.'), Just(b'-'), b'0'..=b'9', any::<u8>()],
                64,
            )
        ) {
            let b: [u8; 64] = bytes.try_into().map_err(|_| TestCaseError::fail("64 bytes"))?;
            prop_assert_eq!(classify(&b), classify_bytes(&b));
        }
    }
}
