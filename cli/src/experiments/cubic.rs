//! Cubic recovery against the linear optimum (issue 25): at the same key
//! count (the linear optimum's own key frames recovered by the curve, the
//! cubic near-optimum and optimum) and at the same payload (the most cubic
//! key frames whose key-frame file is no larger than the linear optimum's).

use std::fmt::Write as _;

use anyhow::Result;
use mokey_core::extract::{Algorithm, Params};
use mokey_core::keyfile::KeyFile;
use mokey_core::measure::measure;
use mokey_core::pipeline::{CachedTable, Outcome, Target};
use mokey_core::recover::Recovery;

use super::{Grid, Loaded4, MotionResults, request, run_one};

/// One motion at one rate.
#[derive(Debug, Clone)]
pub(super) struct CubicRow {
    pub(super) rate: f64,
    pub(super) keyframes: usize,
    pub(super) linear_optimum_mm: f64,
    pub(super) linear_optimum_bytes: usize,
    /// The curve through the linear optimum's key frames.
    pub(super) at_linear_keys_mm: f64,
    pub(super) near_mm: f64,
    pub(super) optimum_mm: f64,
    pub(super) near_bytes: usize,
    /// The most key frames whose cubic near-optimum's file is no larger
    /// than the linear optimum's, and its error.
    pub(super) same_payload_keys: usize,
    pub(super) same_payload_bytes: usize,
    pub(super) same_payload_mm: f64,
    /// Marker rigs: the C¹ model ([`super::c1`]) through the cubic
    /// near-optimum's key frames, and at the linear optimum's payload
    /// (keys, estimated bytes, mm).
    pub(super) c1: Option<(f64, usize, usize, f64)>,
}

/// The C¹ model's payload at a selection, estimated: the linear file of
/// those key frames plus half the per-segment model's tangents.
fn c1_bytes(m: &Loaded4, o: &Outcome) -> usize {
    let linear = KeyFile::new(
        &m.poses,
        &o.selection,
        1,
        0.0,
        "",
        "c1",
        Recovery::Linear,
        "",
    );
    let linear = linear.to_bytes().len();
    linear + o.payload_bytes.saturating_sub(linear) / 2
}

fn run(
    m: &Loaded4,
    algorithm: Algorithm,
    count: usize,
    recovery: Recovery,
    cache: &mut Option<CachedTable>,
) -> Result<Outcome> {
    let r = request(
        algorithm,
        Target::Count(count),
        Params::default(),
        recovery,
        false,
    );
    run_one(m, &r, cache)
}

/// Every rate of the grid.
pub(super) fn measure_cubic(m: &Loaded4, grid: Grid) -> Result<Vec<CubicRow>> {
    let (mut linear, mut optimum, mut near) = (None, None, None);
    let mut rows = Vec::new();
    let frames = m.poses.frame_count();
    for &rate in grid.rates() {
        let count = Target::Rate(rate).count(frames).unwrap_or(2);
        let line = run(m, Algorithm::Optimal, count, Recovery::Linear, &mut linear)?;
        let file = KeyFile::new(
            &m.poses,
            &line.selection,
            1,
            0.0,
            "",
            "optimal",
            Recovery::Cubic,
            "",
        );
        let at_keys = measure(&m.poses, &file.recover(), count, 0).mean_error_mm;
        let best = run(m, Algorithm::Optimal, count, Recovery::Cubic, &mut optimum)?;
        let default = run(m, Algorithm::NearOptimal, count, Recovery::Cubic, &mut near)?;
        // The payload grows with the count: from the ratio of the two
        // files at this count, step to the last count that fits.
        let budget = line.payload_bytes;
        let mut keys = ((count as f64) * budget as f64 / default.payload_bytes as f64) as usize;
        keys = keys.clamp(2, frames.max(2));
        let mut fit = run(m, Algorithm::NearOptimal, keys, Recovery::Cubic, &mut near)?;
        while fit.payload_bytes > budget && keys > 2 {
            keys -= 1;
            fit = run(m, Algorithm::NearOptimal, keys, Recovery::Cubic, &mut near)?;
        }
        while keys < frames {
            let next = run(
                m,
                Algorithm::NearOptimal,
                keys + 1,
                Recovery::Cubic,
                &mut near,
            )?;
            if next.payload_bytes > budget {
                break;
            }
            keys += 1;
            fit = next;
        }
        let c1 = if m.poses.rig().local {
            None
        } else {
            let same = super::c1::c1_error_mm(&m.poses, &default.selection);
            // The most key frames (the cubic near-optimum's) whose
            // estimated C¹ file fits the budget: a binary search up from
            // the per-segment model's count.
            let (mut lo, mut hi) = (keys, (2 * keys).min(frames));
            while lo < hi {
                let mid = (lo + hi).div_ceil(2);
                let o = run(m, Algorithm::NearOptimal, mid, Recovery::Cubic, &mut near)?;
                if c1_bytes(m, &o) <= budget {
                    lo = mid;
                } else {
                    hi = mid - 1;
                }
            }
            let o = run(m, Algorithm::NearOptimal, lo, Recovery::Cubic, &mut near)?;
            Some((
                same,
                lo,
                c1_bytes(m, &o),
                super::c1::c1_error_mm(&m.poses, &o.selection),
            ))
        };
        rows.push(CubicRow {
            rate,
            keyframes: count,
            linear_optimum_mm: line.measures.mean_error_mm,
            linear_optimum_bytes: budget,
            at_linear_keys_mm: at_keys,
            near_mm: default.measures.mean_error_mm,
            optimum_mm: best.measures.mean_error_mm,
            near_bytes: default.payload_bytes,
            same_payload_keys: keys,
            same_payload_bytes: fit.payload_bytes,
            same_payload_mm: fit.measures.mean_error_mm,
            c1,
        });
    }
    Ok(rows)
}

/// How many motions the curve wins at 5 % and at equal payload (≤ 0.85×
/// the linear optimum), and the ratios.
pub(super) fn payload_wins(results: &[MotionResults]) -> (usize, Vec<f64>) {
    let ratios: Vec<f64> = results
        .iter()
        .filter_map(|r| r.cubic.iter().find(|c| (c.rate - 0.05).abs() < 1e-12))
        .map(|c| c.same_payload_mm / c.linear_optimum_mm)
        .collect();
    (ratios.iter().filter(|r| **r <= 0.85).count(), ratios)
}

/// The section: both tables and what they say.
pub(super) fn section(md: &mut String, results: &[MotionResults]) {
    let _ = writeln!(md, "\n## Cubic recovery against the linear optimum\n");
    let _ = writeln!(
        md,
        "Cubic recovery puts every marker on a Hermite segment between key frames, its two tangents fitted by least squares to the frames between and stored in the key-frame file (f32); linear is the thesis' recovery. Mean error (mm) and the ratio to the linear optimum at the same count. \"At its keys\": the curve through the linear optimum's own key frames; near-optimal and optimal choose the key frames for the curve.\n"
    );
    let _ = writeln!(
        md,
        "| motion | rate | keys | linear optimum (file bytes) | cubic at its keys | cubic near-optimal (file bytes) | cubic optimal | near ÷ linear |\n| --- | --- | --- | --- | --- | --- | --- | --- |"
    );
    for r in results {
        for c in &r.cubic {
            let _ = writeln!(
                md,
                "| {} | {:.0}% | {} | {:.3} ({}) | {:.3} ({:.2}×) | {:.3} ({}) | {:.3} | {:.3} |",
                r.spec.kind,
                c.rate * 100.0,
                c.keyframes,
                c.linear_optimum_mm,
                c.linear_optimum_bytes,
                c.at_linear_keys_mm,
                c.at_linear_keys_mm / c.linear_optimum_mm,
                c.near_mm,
                c.near_bytes,
                c.optimum_mm,
                c.near_mm / c.linear_optimum_mm,
            );
        }
    }
    let _ = writeln!(
        md,
        "\nAt the same payload: a cubic key frame also stores its segments' tangents, so at the same count its file is larger. Here the cubic near-optimum with the most key frames whose key-frame file is no larger than the linear optimum's.\n"
    );
    let _ = writeln!(
        md,
        "| motion | rate | linear optimum: keys, bytes, mm | cubic: keys, bytes, mm | cubic ÷ linear |\n| --- | --- | --- | --- | --- |"
    );
    for r in results {
        for c in &r.cubic {
            let _ = writeln!(
                md,
                "| {} | {:.0}% | {}, {}, {:.3} | {}, {}, {:.3} | {:.3} |",
                r.spec.kind,
                c.rate * 100.0,
                c.keyframes,
                c.linear_optimum_bytes,
                c.linear_optimum_mm,
                c.same_payload_keys,
                c.same_payload_bytes,
                c.same_payload_mm,
                c.same_payload_mm / c.linear_optimum_mm,
            );
        }
    }
    let _ = writeln!(
        md,
        "\nThe other tangent model, measured and not shipped: C¹, one tangent per key shared by the two segments that meet there, fitted jointly by least squares (a tridiagonal system per marker), through the per-segment model's key frames; and at the linear optimum's payload, its file estimated as the key values plus half the per-segment tangents (so more key frames fit). Marker motions only. Mean error (mm), and ÷ the linear optimum.\n"
    );
    let _ = writeln!(
        md,
        "| motion | rate | per-segment, same count | C¹, same count | per-segment, same payload | C¹, same payload: keys, bytes (est.), mm |\n| --- | --- | --- | --- | --- | --- |"
    );
    for r in results {
        for c in &r.cubic {
            let Some((same, keys, bytes, mm)) = c.c1 else {
                continue;
            };
            let _ = writeln!(
                md,
                "| {} | {:.0}% | {:.3} | {:.3} | {:.3} ({:.2}×) | {keys}, {bytes}, {mm:.3} ({:.2}×) |",
                r.spec.kind,
                c.rate * 100.0,
                c.near_mm,
                same,
                c.same_payload_mm,
                c.same_payload_mm / c.linear_optimum_mm,
                mm / c.linear_optimum_mm,
            );
        }
    }
    let (wins, ratios) = payload_wins(results);
    let _ = writeln!(
        md,
        "\nAt 5 % and equal payload the curve is at most 0.85× the linear optimum on {wins} of {} motions ({}).\n",
        ratios.len(),
        ratios
            .iter()
            .zip(results)
            .map(|(x, r)| format!("{} {x:.2}×", r.spec.kind))
            .collect::<Vec<_>>()
            .join(", ")
    );
}
