//! The thesis' sequential C-means (§7.1.2, issue 28): on each motion at 2,
//! 5 and 10 %, its mean error (linear recovery) beside the clusterings'
//! at the same rate (their θ searched for the count) and the optimum's.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context as _, Result};
use mokey_core::extract::{Algorithm, Params, cmeans_partition};
use mokey_core::pipeline::Target;
use mokey_core::recover::Recovery;

use super::{Loaded4, MotionResults, request, run_one};
use crate::plot;

const RATES: [f64; 3] = [0.02, 0.05, 0.1];

/// One motion at one rate.
#[derive(Debug, Clone)]
pub(super) struct CMeansRow {
    pub(super) rate: f64,
    pub(super) keyframes: usize,
    pub(super) passes: usize,
    pub(super) mean_mm: f64,
    /// Cluster 1 at the same rate (its θ searched for the count): C-means'
    /// own kind, time playing no part (not among the report's methods).
    pub(super) cluster1_mm: f64,
}

pub(super) fn measure_cmeans(m: &Loaded4) -> Result<Vec<CMeansRow>> {
    let mut rows = Vec::new();
    for rate in RATES {
        let r = request(
            Algorithm::CMeans,
            Target::Rate(rate),
            Params::default(),
            Recovery::Linear,
            false,
        );
        let o = run_one(m, &r, &mut None)?;
        let count = Target::Rate(rate).count(m.poses.frame_count()).unwrap_or(2);
        let (_, passes) =
            cmeans_partition(&m.poses, &Params::default(), count.saturating_sub(2).max(1));
        let c1 = request(
            Algorithm::Cluster1,
            Target::Rate(rate),
            Params::default(),
            Recovery::Linear,
            false,
        );
        rows.push(CMeansRow {
            rate,
            keyframes: o.measures.keyframes,
            passes,
            mean_mm: o.measures.mean_error_mm,
            cluster1_mm: run_one(m, &c1, &mut None)?.measures.mean_error_mm,
        });
    }
    Ok(rows)
}

pub(super) fn section(md: &mut String, results: &[MotionResults], out: &Path) -> Result<()> {
    let _ = writeln!(md, "\n## C-means (thesis §7.1.2)\n");
    let _ = writeln!(
        md,
        "The thesis' sequential C-means on the pose vectors (the bones' swing quaternions, sign-aligned and weighted as the clusterings weigh them; no root term), C = the count − 2 clusters from an even split in time, each cluster's member nearest its mean a key frame with the first and the last frames (`--algorithm cmeans`). The thesis gives it without an experiment. Mean error (mm, linear recovery) beside the clusterings at the same rate and the optimum.\n"
    );
    let _ = writeln!(
        md,
        "| motion | rate | C-means keys (passes) | C-means | cluster1 | cluster3 | cluster4 | optimal | C-means ÷ best clustering |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- |"
    );
    for r in results {
        for c in &r.cmeans {
            let at = |name: &str| super::page::mean_at(r, name, Recovery::Linear, c.rate);
            let best = ["cluster3", "cluster4"]
                .iter()
                .map(|n| at(n))
                .fold(c.cluster1_mm, f64::min);
            let _ = writeln!(
                md,
                "| {} | {:.0}% | {} ({}) | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} |",
                r.spec.kind,
                c.rate * 100.0,
                c.keyframes,
                c.passes,
                c.mean_mm,
                c.cluster1_mm,
                at("cluster3"),
                at("cluster4"),
                at("optimal"),
                c.mean_mm / best,
            );
        }
    }
    // The figure: each method's error over the optimum's, per motion.
    let mut series = Vec::new();
    for r in results {
        let ratio = |mm: &dyn Fn(&CMeansRow) -> f64| -> Vec<(f64, f64)> {
            r.cmeans
                .iter()
                .map(|c| {
                    let opt = super::page::mean_at(r, "optimal", Recovery::Linear, c.rate);
                    (c.rate * 100.0, mm(c) / opt)
                })
                .collect()
        };
        series.push(plot::Series::new(
            format!("{}: C-means", r.spec.kind),
            ratio(&|c| c.mean_mm),
        ));
        series.push(plot::Series::new(
            format!("{}: cluster1", r.spec.kind),
            ratio(&|c| c.cluster1_mm),
        ));
    }
    let svg = plot::lines(
        &series,
        "C-means and Cluster 1 against the optimum (linear)",
        "key-frame rate (%)",
        "mean error ÷ the optimum's, log",
        false,
        true,
    );
    let path = out.join("cmeans.svg");
    std::fs::write(&path, svg).with_context(|| format!("{}: cannot write", path.display()))?;
    let _ = writeln!(
        md,
        "
![C-means and Cluster 1 over the optimum](cmeans.svg)"
    );
    Ok(())
}
