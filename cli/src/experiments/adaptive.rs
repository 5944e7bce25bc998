//! The thesis' threshold adjustment toward a target rate (§7.1.2, issue
//! 28): on each motion at 2, 5 and 10 %, schemes 1 and 2 on Cluster 1 with
//! seeds 1–5; how many key frames each lands on, and at seed 1 its mean
//! error against Cluster 1's θ search and the optimum at the count it
//! reached (linear recovery, the thesis').

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context as _, Result};
use mokey_core::extract::{Adapt, AdaptScheme, Algorithm, Params};
use mokey_core::pipeline::Target;
use mokey_core::recover::Recovery;

use super::{Loaded4, MotionResults, request, run_one};
use crate::plot;

const RATES: [f64; 3] = [0.02, 0.05, 0.1];
const SEEDS: [u64; 5] = [1, 2, 3, 4, 5];

/// One motion, one rate, one scheme.
#[derive(Debug, Clone)]
pub(super) struct AdaptiveRow {
    pub(super) rate: f64,
    pub(super) target: usize,
    pub(super) scheme: AdaptScheme,
    /// Key frames reached per seed.
    pub(super) reached: Vec<usize>,
    /// At seed 1: its mean error, Cluster 1's θ search and the optimum at
    /// its count (mm).
    pub(super) mean_mm: f64,
    pub(super) searched_mm: f64,
    pub(super) optimum_mm: f64,
}

pub(super) fn measure_adaptive(m: &Loaded4) -> Result<Vec<AdaptiveRow>> {
    let frames = m.poses.frame_count();
    let mut rows = Vec::new();
    for rate in RATES {
        let target = Target::Rate(rate).count(frames).unwrap_or(2);
        for scheme in [AdaptScheme::One, AdaptScheme::Two] {
            let mut reached = Vec::new();
            let mut mean_mm = f64::NAN;
            for seed in SEEDS {
                let params = Params {
                    adapt: Some(Adapt { scheme, seed }),
                    ..Params::default()
                };
                let r = request(
                    Algorithm::Cluster1,
                    Target::Rate(rate),
                    params,
                    Recovery::Linear,
                    false,
                );
                let o = run_one(m, &r, &mut None)?;
                reached.push(o.measures.keyframes);
                if seed == SEEDS[0] {
                    mean_mm = o.measures.mean_error_mm;
                }
            }
            let at = Target::Count(reached[0]);
            let linear =
                |algorithm| request(algorithm, at, Params::default(), Recovery::Linear, false);
            let searched_mm = run_one(m, &linear(Algorithm::Cluster1), &mut None)?
                .measures
                .mean_error_mm;
            let optimum_mm = run_one(m, &linear(Algorithm::Optimal), &mut None)?
                .measures
                .mean_error_mm;
            rows.push(AdaptiveRow {
                rate,
                target,
                scheme,
                reached,
                mean_mm,
                searched_mm,
                optimum_mm,
            });
        }
    }
    Ok(rows)
}

/// The smallest and largest of `values`.
fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    })
}

pub(super) fn section(md: &mut String, results: &[MotionResults], out: &Path) -> Result<()> {
    let _ = writeln!(md, "\n## Adaptive thresholds (thesis §7.1.2)\n");
    let _ = writeln!(
        md,
        "The thesis' two adjustment algorithms on Cluster 1, as written (θ from 0.1°, grown or shrunk by half of itself; scheme 1's \"far above\" is 2θ), reaching for the target count in one pass with seeded draws (`--algorithm cluster1 --adaptive 1|2 --seed N`). Key frames reached at seeds 1–5, and at seed 1 the mean error (mm, linear recovery) against Cluster 1's θ search and the optimum at the count it reached. The thesis found them \"basically infeasible\".\n"
    );
    let rows = || results.iter().flat_map(|r| &r.adaptive);
    for scheme in [AdaptScheme::One, AdaptScheme::Two] {
        let of = || rows().filter(move |a| a.scheme == scheme);
        let (lo, hi) =
            range(of().flat_map(|a| a.reached.iter().map(|&k| k as f64 / a.target as f64)));
        let (elo, ehi) = range(of().map(|a| a.mean_mm / a.searched_mm));
        let _ = writeln!(
            md,
            "Scheme {}: {lo:.2}–{hi:.2}× the target count; at the count it reached, {elo:.1}–{ehi:.1}× the θ search's mean error.\n",
            scheme.as_str()
        );
    }
    let _ = writeln!(
        md,
        "| motion | rate | target | scheme | reached (seeds 1–5) | mean error | θ search at that count | optimum at that count |\n| --- | --- | --- | --- | --- | --- | --- | --- |"
    );
    for r in results {
        for a in &r.adaptive {
            let reached: Vec<String> = a.reached.iter().map(ToString::to_string).collect();
            let _ = writeln!(
                md,
                "| {} | {:.0}% | {} | {} | {} | {:.2} | {:.2} | {:.2} |",
                r.spec.kind,
                a.rate * 100.0,
                a.target,
                a.scheme.as_str(),
                reached.join(", "),
                a.mean_mm,
                a.searched_mm,
                a.optimum_mm,
            );
        }
    }
    // The figure: the count reached over the target, per motion and scheme
    // (the seeds' mean).
    let mut series = Vec::new();
    for scheme in [AdaptScheme::One, AdaptScheme::Two] {
        for r in results {
            let points = r
                .adaptive
                .iter()
                .filter(|a| a.scheme == scheme)
                .map(|a| {
                    let mean = a.reached.iter().sum::<usize>() as f64 / a.reached.len() as f64;
                    (a.rate * 100.0, mean / a.target as f64)
                })
                .collect();
            series.push(plot::Series::new(
                format!("scheme {}: {}", scheme.as_str(), r.spec.kind),
                points,
            ));
        }
    }
    let svg = plot::lines(
        &series,
        "Adaptive thresholds: key frames reached over the target (mean of seeds 1-5)",
        "target rate (%)",
        "reached ÷ target, log",
        false,
        true,
    );
    let path = out.join("adaptive.svg");
    std::fs::write(&path, svg).with_context(|| format!("{}: cannot write", path.display()))?;
    let _ = writeln!(
        md,
        "
![key frames reached over the target](adaptive.svg)"
    );
    Ok(())
}
