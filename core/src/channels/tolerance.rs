//! Per-channel keys to a tolerance (issue 29, part 1, with issue 27's
//! reduction): each channel's fewest keys such that every one of its
//! samples recovers within the tolerance, its own shortest path over its
//! samples. Segments are at most the bound long unless the source has no
//! sample inside (a gap: nothing to hold within anything). Among the
//! fewest keys, the least summed error.

use glam::DVec3;

use super::ChannelKeys;
use crate::cubic::{Normal, at};
use crate::motion::{Motion, is_present};
use crate::recover::Recovery;

/// Each marker's fewest keys with every sample within `tolerance_mm` of
/// the source under `recovery` (linear or cubic), segments up to `bound`
/// frames.
#[must_use]
pub fn within(motion: &Motion, recovery: Recovery, tolerance_mm: f64, bound: usize) -> ChannelKeys {
    let frames = motion.frame_count();
    let mm = motion.units.metres_per_unit().unwrap_or(1e-3) * 1e3;
    let tolerance = tolerance_mm / mm;
    let cubic = recovery == Recovery::Cubic;
    let bound = bound.max(1);
    let mut out = ChannelKeys {
        markers: Vec::new(),
        keys: Vec::new(),
        errors: Vec::new(),
    };
    for m in 0..motion.marker_count() {
        let positions: Vec<DVec3> = (0..frames).map(|f| motion.frame(f)[m]).collect();
        let present: Vec<usize> = (0..frames).filter(|&f| is_present(positions[f])).collect();
        if present.is_empty() {
            continue;
        }
        let (keys, error) = fewest(&positions, &present, cubic, tolerance, bound);
        out.markers.push(m);
        out.keys.push(keys);
        out.errors.push(error * mm);
    }
    out
}

/// One channel's fewest keys (and their summed error, file units).
fn fewest(
    positions: &[DVec3],
    present: &[usize],
    cubic: bool,
    tolerance: f64,
    bound: usize,
) -> (Vec<usize>, f64) {
    let n = present.len();
    // Per present sample: the fewest keys to reach it as a key, the error
    // so far, and the key before.
    let mut best: Vec<(usize, f64, usize)> = vec![(usize::MAX, f64::INFINITY, 0); n];
    best[0] = (1, 0.0, 0);
    for j in 1..n {
        let b = present[j];
        for i in (0..j).rev() {
            let a = present[i];
            if b - a > bound && i + 1 < j {
                break; // Longer still, with samples inside.
            }
            let Some(error) = segment(positions, &present[i + 1..j], a, b, cubic, tolerance) else {
                continue;
            };
            let candidate = (best[i].0 + 1, best[i].1 + error, i);
            if (candidate.0, candidate.1) < (best[j].0, best[j].1) {
                best[j] = candidate;
            }
        }
    }
    let mut keys = vec![present[n - 1]];
    let mut j = n - 1;
    while j > 0 {
        j = best[j].2;
        keys.push(present[j]);
    }
    keys.reverse();
    (keys, best[n - 1].1)
}

/// The segment a–b's summed error over its samples `inside`, or `None`
/// when one of them is past the tolerance.
fn segment(
    positions: &[DVec3],
    inside: &[usize],
    a: usize,
    b: usize,
    cubic: bool,
    tolerance: f64,
) -> Option<f64> {
    let (xa, xb) = (positions[a], positions[b]);
    let inv = 1.0 / (b - a) as f64;
    let tangents = if cubic && !inside.is_empty() {
        let mut normal = Normal::<DVec3>::default();
        for &t in inside {
            let u = (t - a) as f64 * inv;
            normal.add(u, xa.lerp(xb, u), positions[t]);
        }
        normal.solve()
    } else {
        [DVec3::ZERO; 2]
    };
    let mut total = 0.0;
    for &t in inside {
        let u = (t - a) as f64 * inv;
        let e = (positions[t] - at(xa, xb, &tangents, u)).length();
        if e > tolerance {
            return None;
        }
        total += e;
    }
    Some(total)
}
