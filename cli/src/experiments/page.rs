//! The experiments page: Markdown with the thesis' tables and answers, the
//! SVG figures beside it and the CSV of every number, written from the
//! measured results (`super::measure_motion`), section by section.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context as _, Result};
use mokey_core::extract::Algorithm;
use mokey_core::pipeline::{self, Target};
use mokey_core::recover::Recovery;

use super::{Grid, METHODS, MotionResults, Point};
use crate::plot::{self, Series};

/// Writes the page, its figures and `results.csv` into `out`.
pub(super) fn write_page(
    results: &[MotionResults],
    retrieval: &super::similar::Retrieval,
    out: &Path,
    grid: Grid,
) -> Result<PathBuf> {
    let mut md = String::new();
    let (best, best_ratio) = best_single_pass(results);
    intro(&mut md, results, grid);
    summary(&mut md, results, &best, best_ratio);
    answers(&mut md, results, grid, &best, best_ratio);
    against_optimum(&mut md, results);
    super::cubic::section(&mut md, results);
    super::tolerance::section(&mut md, results);
    super::adaptive::section(&mut md, results, out)?;
    super::cmeans::section(&mut md, results, out)?;
    super::similar::section(&mut md, retrieval, out)?;
    open_questions(&mut md, results, grid, out)?;
    figures(&mut md, results, out)?;
    write_file(out, "results.csv", &csv(results))?;
    write_file(out, "README.md", &md)?;
    Ok(out.join("README.md"))
}

fn write_file(out: &Path, name: &str, text: &str) -> Result<()> {
    let p = out.join(name);
    std::fs::write(&p, text).with_context(|| format!("{}: cannot write", p.display()))
}

/// The title, what the numbers are, and the motions.
fn intro(md: &mut String, results: &[MotionResults], grid: Grid) {
    let _ = writeln!(md, "# The thesis' experiments on real captures\n");
    let _ = writeln!(
        md,
        "Written by `scripts/experiments.sh` (`mokey report --out docs/experiments{}`); every number below is in `results.csv`. Mean error is the mean over frames of the mean marker distance (mm) between the original and the recovery; max is the largest per-frame error. Default parameters (A = 5, B = 3, the sample mean as centre, 2 Hz root low-pass) unless a table says otherwise.\n",
        if grid == Grid::Quick { " --quick" } else { "" }
    );
    let _ = writeln!(md, "## The motions\n");
    let _ = writeln!(
        md,
        "| type | file | frames | bones / joints | mode | why |\n| --- | --- | --- | --- | --- | --- |"
    );
    for r in results {
        let _ = writeln!(
            md,
            "| {} | `{}` | {} | {} | {} | {} |",
            r.spec.kind,
            r.spec.path,
            r.frames,
            r.nodes,
            r.mode.as_str(),
            r.spec.why
        );
    }
}

/// The summary at 5 %: the clusterings, the best single pass, the default and the optimum.
fn summary(md: &mut String, results: &[MotionResults], best: &str, best_ratio: f64) {
    let _ = writeln!(
        md,
        "\n## Summary at 5 % key frames (linear recovery; the last column cubic)\n"
    );
    let _ = writeln!(
        md,
        "Mean error (mm). \"Best of ours\" is the single-pass method whose worst ratio to the optimum, over the four motions, both recoveries and 2 / 5 / 10 %, is the lowest: **{best}** ({best_ratio:.3}× at worst).\n"
    );
    md.push_str("<!-- summary -->\n");
    let _ = writeln!(
        md,
        "| motion | cluster3 | cluster4 | best of ours ({best}) | default ({}) | optimal | cubic near-optimal |\n| --- | --- | --- | --- | --- | --- | --- |",
        pipeline::DEFAULT_ALGORITHM.as_str()
    );
    for r in results {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} |",
            r.spec.kind,
            fmt_mm(mean_at(r, "cluster3", Recovery::Linear, 0.05)),
            fmt_mm(mean_at(r, "cluster4", Recovery::Linear, 0.05)),
            fmt_mm(mean_at(r, best, Recovery::Linear, 0.05)),
            fmt_mm(mean_at(
                r,
                pipeline::DEFAULT_ALGORITHM.as_str(),
                Recovery::Linear,
                0.05
            )),
            fmt_mm(mean_at(r, "optimal", Recovery::Linear, 0.05)),
            fmt_mm(mean_at(r, "near-optimal", Recovery::Cubic, 0.05)),
        );
    }
    md.push_str("<!-- /summary -->\n");
}

/// The answers, one line each, from the numbers below them.
fn answers(md: &mut String, results: &[MotionResults], grid: Grid, best: &str, best_ratio: f64) {
    let _ = writeln!(md, "\n## The answers\n");
    let mut c4_wins = 0;
    let mut parts = Vec::new();
    for r in results {
        let mut cells = Vec::new();
        for rate in [0.05, 0.1] {
            let (c3, c4) = (
                mean_at(r, "cluster3", Recovery::Linear, rate),
                mean_at(r, "cluster4", Recovery::Linear, rate),
            );
            if c4 < c3 {
                c4_wins += 1;
            }
            cells.push(format!("{:+.0} %", (c4 / c3 - 1.0) * 100.0));
        }
        parts.push(format!("{} {} / {}", r.spec.kind, cells[0], cells[1]));
    }
    let _ = writeln!(
        md,
        "- **Cluster 4 against Cluster 3** (mean error, linear, at 5 % / 10 %): better in {c4_wins} of {} cases — {}.",
        2 * results.len(),
        parts.join("; ")
    );
    if let Some(walk) = results.iter().find(|r| r.spec.kind == "walk") {
        let cells: Vec<String> = walk
            .smoothing
            .iter()
            .map(|(label, a, _)| format!("{label} {}", fmt_mm(*a)))
            .collect();
        let c3 = walk.smoothing[0].1;
        let best_c4 = walk.smoothing[1..]
            .iter()
            .map(|t| t.1)
            .fold(f64::INFINITY, f64::min);
        let verdict = if best_c4 <= c3 {
            "the loss goes away"
        } else {
            "the loss stays"
        };
        let _ = writeln!(
            md,
            "- **Walking and the low-pass** (mean mm at 5 %): {} — {verdict}.",
            cells.join(", ")
        );
    }
    let parts: Vec<String> = results
        .iter()
        .map(|r| {
            let (mut lo, mut hi, mut at) = (f64::INFINITY, 0.0f64, (0.0, 0.0));
            for (i, row) in r.heat.iter().enumerate() {
                for (j, &v) in row.iter().enumerate() {
                    if v < lo {
                        lo = v;
                        at = (grid.weights()[i], grid.weights()[j]);
                    }
                    hi = hi.max(v);
                }
            }
            format!(
                "{} {:.2}× (best A = {}, B = {})",
                r.spec.kind,
                hi / lo,
                at.0,
                at.1
            )
        })
        .collect();
    let _ = writeln!(
        md,
        "- **Sensitivity to A and B** (worst ÷ best mean error over the grid at 5 %): {}.",
        parts.join("; ")
    );
    let mut slerp_wins = 0;
    let mut cases = 0;
    let mut slerp_motions = Vec::new();
    for r in results {
        let mut here = 0;
        for method in METHODS {
            for rate in grid.rates() {
                let (sl, li) = (
                    mean_at(r, &method.name(), Recovery::Slerp, *rate),
                    mean_at(r, &method.name(), Recovery::Linear, *rate),
                );
                if sl.is_finite() && li.is_finite() {
                    cases += 1;
                    if sl < li {
                        slerp_wins += 1;
                        here += 1;
                    }
                }
            }
        }
        slerp_motions.push(format!("{} {here}", r.spec.kind));
    }
    let _ = writeln!(
        md,
        "- **Slerp or linear**: slerp has the lower mean error in {slerp_wins} of {cases} (method, rate, motion) cases — per motion: {}.",
        slerp_motions.join(", ")
    );
    let mut parts = Vec::new();
    for method in METHODS {
        let name = method.name();
        let (worst, _) = worst_ratio(results, &name);
        if name != "optimal" {
            parts.push(format!("{name} {worst:.2}×"));
        }
    }
    let _ = writeln!(
        md,
        "- **Distance from the optimum** (worst mean-error ratio over motions, recoveries and 2 / 5 / 10 %): {}.",
        parts.join(", ")
    );
    let never_worse = results.iter().all(|r| {
        [Recovery::Linear, Recovery::Slerp].into_iter().all(|rec| {
            [0.02, 0.05, 0.1].into_iter().all(|rate| {
                mean_at(r, best, rec, rate) <= mean_at(r, "uniform", rec, rate) * (1.0 + 1e-9)
            })
        })
    });
    let default = pipeline::DEFAULT_ALGORITHM.as_str();
    let (default_ratio, _) = worst_ratio(results, default);
    let _ = writeln!(
        md,
        "- **The default** (`mokey extract` with no `--algorithm`, and the app) is `{default}`: {default_ratio:.4}× the optimum at worst (issue 6 asks 1.02×); its segment-cost table holds key frames on every `stride`-th frame only (below). **The best single pass** is {best}, {best_ratio:.3}× the optimum at worst, {} uniform.",
        if never_worse {
            "never worse than"
        } else {
            "sometimes worse than"
        }
    );
    let _ = writeln!(
        md,
        "\nThe default's table, one per file and recovery, serves every rate from 2 % up (`extract::near_table`): segments up to `bound` frames, key frames on every `stride`-th frame, then moved frame by frame with exact costs.\n"
    );
    let head = header("recovery", results, |kind| {
        vec![format!("{kind} bound, stride")]
    });
    let _ = writeln!(md, "{head}");
    for recovery in [Recovery::Linear, Recovery::Slerp, Recovery::Cubic] {
        let mut line = format!("| {} |", recovery.as_str());
        for r in results {
            let count = Target::Rate(0.02).count(r.frames).unwrap_or(2);
            let (bound, stride) = mokey_core::extract::near_table(
                r.frames,
                r.nodes,
                recovery,
                r.mode == mokey_core::Mode::Skeletal,
                count,
            );
            let _ = write!(line, " {bound}, {stride} |");
        }
        let _ = writeln!(md, "{line}");
    }
}

/// How far each method is from the optimum, per recovery and rate; the clusterings over as many anchors.
fn against_optimum(md: &mut String, results: &[MotionResults]) {
    let _ = writeln!(md, "\n## How far from the optimum\n");
    let _ = writeln!(
        md,
        "Mean error ÷ the optimum's at the same key-frame count; ≤ 1.25 is issue 6's bar for a single pass, and a method worse than uniform is marked ✗.\n"
    );
    for recovery in [Recovery::Linear, Recovery::Slerp, Recovery::Cubic] {
        let _ = writeln!(md, "### {} recovery\n", recovery.as_str());
        let head = header("method", results, |kind| {
            [0.02, 0.05, 0.1]
                .iter()
                .map(|rate| format!("{kind} {}%", rate * 100.0))
                .collect()
        });
        let _ = writeln!(md, "{head}");
        for method in METHODS {
            let name = method.name();
            let mut line = format!("| {name} |");
            for r in results {
                for rate in [0.02, 0.05, 0.1] {
                    let e = mean_at(r, &name, recovery, rate);
                    let ratio = e / mean_at(r, "optimal", recovery, rate);
                    let worse = e > mean_at(r, "uniform", recovery, rate) * (1.0 + 1e-9);
                    let _ = write!(
                        line,
                        " {ratio:.3}{} |",
                        if worse && name != "uniform" {
                            " ✗"
                        } else {
                            ""
                        }
                    );
                }
            }
            let _ = writeln!(md, "{line}");
        }
        md.push('\n');
    }
    let _ = writeln!(
        md,
        "### The clusterings against the optimum over as many anchors\n"
    );
    let _ = writeln!(
        md,
        "The clusterings also store reference frames (a cluster id and a root position each), which recovery passes through; so below 1 above is possible. Here each clustering's mean error (mm) at 5 %, linear, against the optimum's with as many key frames as the clustering has anchors (key + reference frames, in brackets):\n"
    );
    let _ = writeln!(
        md,
        "{}",
        header("method", results, |kind| vec![kind.to_owned()])
    );
    for method in METHODS.iter().filter(|m| m.algorithm.is_clustering()) {
        let name = method.name();
        let mut line = format!("| {name} |");
        for r in results {
            let cell = find(r, &name, Recovery::Linear, 0.05).map_or_else(
                || "–".to_owned(),
                |p| {
                    let o = p
                        .optimal_at_anchors_mm
                        .unwrap_or_else(|| mean_at(r, "optimal", Recovery::Linear, 0.05));
                    format!(
                        "{} against {} ({} + {})",
                        fmt_mm(p.mean_mm),
                        fmt_mm(o),
                        p.keyframes,
                        p.reference_frames
                    )
                },
            );
            let _ = write!(line, " {cell} |");
        }
        let _ = writeln!(md, "{line}");
    }
    md.push('\n');
}

/// The open questions: Cluster 4 against Cluster 3, the root low-pass, A and B, slerp or linear.
fn open_questions(
    md: &mut String,
    results: &[MotionResults],
    grid: Grid,
    out: &Path,
) -> Result<()> {
    let _ = writeln!(md, "## The open questions\n");
    let _ = writeln!(md, "### Does Cluster 4 beat Cluster 3?\n");
    let _ = writeln!(
        md,
        "Mean error (mm), linear recovery; the change is Cluster 4 against Cluster 3 (negative: Cluster 4 better). Why it mostly loses: at one θ, Cluster 4 opens exactly Cluster 3's key frames (both open a cluster only when no centre is within θ) and the same centres; the root-geometry term only turns frames that would be interpolated into reference frames of the latest cluster, and a reference frame is recovered as its cluster's centre pose, up to θ away from the real one, where interpolating between key frames was often closer. The anchors table above shows how many more reference frames it stores.\n"
    );
    let _ = writeln!(
        md,
        "| motion | cluster3 5% | cluster4 5% | change | cluster3 10% | cluster4 10% | change |\n| --- | --- | --- | --- | --- | --- | --- |"
    );
    for r in results {
        let mut line = format!("| {} |", r.spec.kind);
        for rate in [0.05, 0.1] {
            let (c3, c4) = (
                mean_at(r, "cluster3", Recovery::Linear, rate),
                mean_at(r, "cluster4", Recovery::Linear, rate),
            );
            let _ = write!(
                line,
                " {} | {} | {:+.1} % |",
                fmt_mm(c3),
                fmt_mm(c4),
                (c4 / c3 - 1.0) * 100.0
            );
        }
        let _ = writeln!(md, "{line}");
    }
    let _ = writeln!(
        md,
        "\n### Does the walking loss go away with the root low-pass?\n"
    );
    let _ = writeln!(
        md,
        "Mean error (mm) at 5 % and 10 %, linear recovery. The thesis blamed Cluster 4's loss on walking on noisy derivatives; the low-pass (zero-lag, on the root path before differencing) is the test.\n"
    );
    let head = header("setting", results, |kind| {
        vec![format!("{kind} 5%"), format!("{kind} 10%")]
    });
    let _ = writeln!(md, "{head}");
    for k in 0..results[0].smoothing.len() {
        let mut line = format!("| {} |", results[0].smoothing[k].0);
        for r in results {
            let (_, a, b) = &r.smoothing[k];
            let _ = write!(line, " {} | {} |", fmt_mm(*a), fmt_mm(*b));
        }
        let _ = writeln!(md, "{line}");
    }
    let _ = writeln!(md, "\n### How sensitive is Cluster 4 to A and B?\n");
    let _ = writeln!(
        md,
        "Mean error at 5 % key frames (linear) over A (curvature weight, rows) × B (torsion weight, columns), θ searched for the count at each cell. Darker is lower.\n"
    );
    let weights = grid.weights();
    for r in results {
        let name = format!("{}-weights.svg", slug(r.spec.kind));
        write_file(
            out,
            &name,
            &plot::heat_map(
                &r.heat,
                weights,
                weights,
                &format!("{}: cluster4 mean error (mm) at 5 %", r.spec.kind),
                "A (1/m weight of curvature)",
                "B (1/m weight of |torsion|)",
            ),
        )?;
        let (lo, hi) = r
            .heat
            .iter()
            .flatten()
            .fold((f64::INFINITY, 0.0f64), |(lo, hi), &v| {
                (lo.min(v), hi.max(v))
            });
        let _ = writeln!(
            md,
            "![{} A×B]({name})\n\n{}: from {} to {} mm over the grid ({:.2}×).\n",
            r.spec.kind,
            r.spec.kind,
            fmt_mm(lo),
            fmt_mm(hi),
            hi / lo
        );
    }
    let _ = writeln!(md, "### Slerp or linear?\n");
    let _ = writeln!(
        md,
        "Mean error, slerp ÷ linear, per method at 5 % (below 1: slerp wins).\n"
    );
    let _ = writeln!(
        md,
        "{}",
        header("method", results, |kind| vec![kind.to_owned()])
    );
    for method in METHODS {
        let name = method.name();
        let mut line = format!("| {name} |");
        for r in results {
            let ratio = mean_at(r, &name, Recovery::Slerp, 0.05)
                / mean_at(r, &name, Recovery::Linear, 0.05);
            let _ = write!(line, " {ratio:.3} |");
        }
        let _ = writeln!(md, "{line}");
    }
    Ok(())
}

/// The thesis' figures, remade: θ against rate and error, error against rate (SVG files beside the page).
fn figures(md: &mut String, results: &[MotionResults], out: &Path) -> Result<()> {
    let _ = writeln!(md, "\n## The thesis' figures, remade\n");
    for r in results {
        let s = slug(r.spec.kind);
        let _ = writeln!(md, "### {}\n", r.spec.kind);
        let theta_name = format!("{s}-threshold.svg");
        let mut series = Vec::new();
        for algorithm in [Algorithm::Cluster3, Algorithm::Cluster4] {
            let pts = |f: fn(&(f64, Algorithm, f64, f64, f64)) -> f64| -> Vec<(f64, f64)> {
                r.thetas
                    .iter()
                    .filter(|t| t.1 == algorithm)
                    .map(|t| (t.0, f(t)))
                    .collect()
            };
            series.push(Series::new(
                format!("{} rate (%)", algorithm.as_str()),
                pts(|t| t.2 * 100.0),
            ));
            series.push(Series::new(
                format!("{} mean (mm)", algorithm.as_str()),
                pts(|t| t.3),
            ));
            series.push(Series::new(
                format!("{} max (mm)", algorithm.as_str()),
                pts(|t| t.4),
            ));
        }
        write_file(
            out,
            &theta_name,
            &plot::lines(
                &series,
                &format!(
                    "{}: threshold against key-frame rate and error (linear)",
                    r.spec.kind
                ),
                "θ (degrees, log)",
                "rate (%) / error (mm), log",
                true,
                true,
            ),
        )?;
        let _ = writeln!(md, "![{} threshold]({theta_name})\n", r.spec.kind);
        for recovery in [Recovery::Linear, Recovery::Slerp] {
            let name = format!("{s}-rate-{}.svg", recovery.as_str());
            let series: Vec<Series> = METHODS
                .iter()
                .map(|m| {
                    let n = m.name();
                    Series::new(
                        n.clone(),
                        r.points
                            .iter()
                            .filter(|p| p.method == n && p.recovery == recovery)
                            .map(|p| (p.keyframes as f64 / r.frames as f64 * 100.0, p.mean_mm))
                            .collect(),
                    )
                })
                .collect();
            write_file(
                out,
                &name,
                &plot::lines(
                    &series,
                    &format!(
                        "{}: mean error against key-frame rate ({})",
                        r.spec.kind,
                        recovery.as_str()
                    ),
                    "key-frame rate (%)",
                    "mean error (mm), log",
                    false,
                    true,
                ),
            )?;
            let _ = writeln!(md, "![{} {}]({name})\n", r.spec.kind, recovery.as_str());
        }
    }
    Ok(())
}

/// Every number of the page, one row per point.
fn csv(results: &[MotionResults]) -> String {
    let mut csv = String::from(
        "motion,method,recovery,target_rate,keyframes,reference_frames,mean_error_mm,max_error_mm,optimal_at_anchors_mm,knobs\n",
    );
    for r in results {
        for p in &r.points {
            let _ = writeln!(
                csv,
                "{},{},{},{},{},{},{:.6},{:.6},{},{}",
                p.motion,
                p.method,
                p.recovery.as_str(),
                p.rate,
                p.keyframes,
                p.reference_frames,
                p.mean_mm,
                p.max_mm,
                p.optimal_at_anchors_mm
                    .map_or_else(String::new, |v| format!("{v:.6}")),
                p.knobs
            );
        }
    }
    csv
}

fn slug(kind: &str) -> String {
    kind.replace(' ', "-")
}

fn find<'a>(
    r: &'a MotionResults,
    method: &str,
    recovery: Recovery,
    rate: f64,
) -> Option<&'a Point> {
    r.points
        .iter()
        .find(|p| p.method == method && p.recovery == recovery && (p.rate - rate).abs() < 1e-12)
}

pub(super) fn mean_at(r: &MotionResults, method: &str, recovery: Recovery, rate: f64) -> f64 {
    find(r, method, recovery, rate).map_or(f64::NAN, |p| p.mean_mm)
}

/// The single-pass method whose worst ratio to the optimum, over every
/// motion, both recoveries and 2 / 5 / 10 %, is the lowest, preferring
/// those never worse than uniform there.
fn best_single_pass(results: &[MotionResults]) -> (String, f64) {
    let mut best: Option<(bool, f64, String)> = None;
    for method in METHODS.iter().filter(|m| m.single_pass()) {
        let name = method.name();
        let (worst, beats_uniform) = worst_ratio(results, &name);
        let better = best
            .as_ref()
            .is_none_or(|(b, w, _)| (beats_uniform && !*b) || (beats_uniform == *b && worst < *w));
        if better {
            best = Some((beats_uniform, worst, name));
        }
    }
    best.map_or((String::new(), f64::NAN), |(_, w, n)| (n, w))
}

/// A method's worst mean-error ratio to the optimum over every motion,
/// both recoveries and 2 / 5 / 10 %, and whether it is never worse than
/// uniform there.
fn worst_ratio(results: &[MotionResults], name: &str) -> (f64, bool) {
    let mut worst: f64 = 0.0;
    let mut beats_uniform = true;
    for r in results {
        for recovery in [Recovery::Linear, Recovery::Slerp] {
            for rate in [0.02, 0.05, 0.1] {
                let e = mean_at(r, name, recovery, rate);
                let ratio = e / mean_at(r, "optimal", recovery, rate);
                if ratio.is_finite() {
                    worst = worst.max(ratio);
                }
                if e > mean_at(r, "uniform", recovery, rate) * (1.0 + 1e-9) {
                    beats_uniform = false;
                }
            }
        }
    }
    (worst, beats_uniform)
}

/// A table's header and rule: `first`, then per motion the cells
/// `columns` names (the motion's kind is passed in).
fn header(first: &str, results: &[MotionResults], columns: impl Fn(&str) -> Vec<String>) -> String {
    let mut head = format!("| {first} |");
    let mut rule = "| --- |".to_owned();
    for r in results {
        for c in columns(r.spec.kind) {
            let _ = write!(head, " {c} |");
            rule.push_str(" --- |");
        }
    }
    format!("{head}\n{rule}")
}

fn fmt_mm(v: f64) -> String {
    if !v.is_finite() {
        "–".to_owned()
    } else if v < 0.005 {
        format!("{v:.1e}")
    } else if v >= 100.0 {
        format!("{v:.0}")
    } else if v >= 10.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.2}")
    }
}
