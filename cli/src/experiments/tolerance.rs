//! Reduction to a tolerance (issue 27): at 1, 2, 5 and 10 mm on each
//! frame's worst marker, with the default recovery (cubic), the exact
//! minimum's key count, the default's single pass and the plain opening
//! window, and each one's worst sample (never above the tolerance).

use std::fmt::Write as _;

use anyhow::Result;
use mokey_core::extract::Algorithm;
use mokey_core::measure::Norm;
use mokey_core::pipeline::Target;
use mokey_core::recover::Recovery;

use super::{Loaded4, MotionResults, request, run_one};

/// The tolerances of the table (mm).
const TOLERANCES: [f64; 4] = [1.0, 2.0, 5.0, 10.0];

/// One motion at one tolerance: per method (optimal, near-optimal,
/// window), the key count and the worst sample (mm).
#[derive(Debug, Clone)]
pub(super) struct ToleranceRow {
    pub(super) mm: f64,
    pub(super) methods: [(usize, f64); 3],
}

pub(super) fn measure_tolerance(m: &Loaded4) -> Result<Vec<ToleranceRow>> {
    let mut rows = Vec::new();
    for mm in TOLERANCES {
        let target = Target::MaxError {
            mm,
            norm: Norm::Worst,
        };
        let mut methods = [(0, 0.0); 3];
        for (slot, algorithm) in methods.iter_mut().zip([
            Algorithm::Optimal,
            Algorithm::NearOptimal,
            Algorithm::Window,
        ]) {
            let r = request(
                algorithm,
                target,
                Default::default(),
                Recovery::Cubic,
                false,
            );
            let o = run_one(m, &r, &mut None)?;
            *slot = (
                o.measures.keyframes,
                o.measures.worst.map_or(0.0, |w| w.error_mm),
            );
        }
        rows.push(ToleranceRow { mm, methods });
    }
    Ok(rows)
}

pub(super) fn section(md: &mut String, results: &[MotionResults]) {
    let _ = writeln!(md, "\n## Reduction to a tolerance\n");
    let _ = writeln!(
        md,
        "The fewest key frames such that every sample recovers within the tolerance (each frame's worst marker; cubic recovery): the exact minimum (`--algorithm optimal`, a shortest path over the segments within it), the default's single pass (the opening window with one segment of look-ahead) and the plain opening window (`--algorithm window`). Key frames, the ratio to the minimum, and the worst sample (mm).\n"
    );
    let _ = writeln!(
        md,
        "| motion | tolerance | minimum | single pass | window | worst sample (minimum, single pass, window) |\n| --- | --- | --- | --- | --- | --- |"
    );
    for r in results {
        for t in &r.tolerance {
            let [(k, e), (k1, e1), (kw, ew)] = t.methods;
            let ratio = |n: usize| n as f64 / k.max(1) as f64;
            let _ = writeln!(
                md,
                "| {} | {} mm | {k} | {k1} ({:.2}×) | {kw} ({:.2}×) | {e:.3}, {e1:.3}, {ew:.3} |",
                r.spec.kind,
                t.mm,
                ratio(k1),
                ratio(kw),
            );
        }
    }
}
