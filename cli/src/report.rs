//! `mokey report`: the thesis' experiments (ch. 10) on four real captures,
//! reproduced and carried further, written as a Markdown page with SVG
//! figures and a CSV of every number (`docs/experiments/`).
//!
//! Deterministic: no timings and no randomness reach the page, so a rerun
//! on any machine writes the same bytes.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context as _, Result};
use mokey_core::extract::{Algorithm, Params};
use mokey_core::pipeline::{self, OptimalCache, Outcome, Request, Target};
use mokey_core::pose::Poses;
use mokey_core::recover::Recovery;
use mokey_core::{Loaded, Motion};

use crate::plot::{self, Series};
use crate::{InputError, ReadArgs, load};

/// One motion of the experiments.
#[derive(Debug, Clone, Copy)]
pub struct MotionSpec {
    /// The thesis' name for its type of motion.
    pub kind: &'static str,
    /// Path under the fixtures folder.
    pub path: &'static str,
    /// Zeros are gaps (a MATLAB export writes missing markers as 0, 0, 0).
    pub zeros_missing: bool,
    pub why: &'static str,
}

/// The four motions, one per type in the thesis' ch. 10.
pub const MOTIONS: [MotionSpec; 4] = [
    MotionSpec {
        kind: "stand",
        path: "bmc/static_run.trc",
        zeros_missing: false,
        why: "a 10 s static trial, 78 markers at 150 Hz (1 500 frames): long enough that 2 % is 30 key frames; `init100.trc` has 120 frames, 2 key frames at 2 %",
    },
    MotionSpec {
        kind: "walk",
        path: "opensim-core/test_walking.trc",
        zeros_missing: true,
        why: "a Vicon Nexus gait trial, 40 markers at 250 Hz (806 frames), exported by MATLAB with gaps written as 0, 0, 0 (read as gaps)",
    },
    MotionSpec {
        kind: "turn over",
        path: "mass-snu/backflip.bvh",
        zeros_missing: false,
        why: "a standing backflip, 37 joints at 120 Hz (199 frames): the root inverts 177°; skeletal mode (joint rotations), as for any BVH",
    },
    MotionSpec {
        kind: "swing",
        path: "kineticstoolkit/kinematics_tennis_serve.c3d",
        zeros_missing: false,
        why: "a tennis serve, 39 markers (1 092 frames, Motive): the nearest to the thesis' golf swing among the fixtures",
    },
];

/// How much of the grid to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Grid {
    Full,
    /// CI's reduced grid: the rates of the summary tables only.
    Quick,
}

impl Grid {
    fn rates(self) -> &'static [f64] {
        match self {
            Self::Full => &[0.02, 0.03, 0.05, 0.07, 0.1, 0.15, 0.2],
            Self::Quick => &[0.02, 0.05, 0.1],
        }
    }

    fn thetas(self) -> Vec<f64> {
        let n = match self {
            Self::Full => 14,
            Self::Quick => 5,
        };
        (0..n)
            .map(|k| 0.5 * 120f64.powf(f64::from(k) / f64::from(n - 1)))
            .collect()
    }

    fn weights(self) -> &'static [f64] {
        match self {
            Self::Full => &[0.0, 1.0, 3.0, 5.0, 10.0, 30.0, 100.0],
            Self::Quick => &[0.0, 5.0, 30.0],
        }
    }
}

/// A method of the comparison: an algorithm, optionally refined, optionally
/// with Cluster 4's weights chosen per motion.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Method {
    algorithm: Algorithm,
    refine: bool,
    /// Cluster 4 with A and B searched on the grid at each rate.
    auto_weights: bool,
}

impl Method {
    const fn plain(algorithm: Algorithm) -> Self {
        Self {
            algorithm,
            refine: false,
            auto_weights: false,
        }
    }

    const fn refined(algorithm: Algorithm) -> Self {
        Self {
            algorithm,
            refine: true,
            auto_weights: false,
        }
    }

    fn name(self) -> String {
        let mut s = self.algorithm.as_str().to_owned();
        if self.auto_weights {
            s.push_str("+auto");
        }
        if self.refine {
            s.push_str("+refine");
        }
        s
    }

    /// Whether it is one pass over the frames (the optimum and simplify
    /// look at the whole take at once).
    fn single_pass(self) -> bool {
        self.algorithm.is_clustering() || self.algorithm == Algorithm::Window
    }
}

const METHODS: [Method; 12] = [
    Method::plain(Algorithm::Cluster3),
    Method::plain(Algorithm::Cluster4),
    Method {
        algorithm: Algorithm::Cluster4,
        refine: false,
        auto_weights: true,
    },
    Method::refined(Algorithm::Cluster3),
    Method::refined(Algorithm::Cluster4),
    Method::plain(Algorithm::Window),
    Method::refined(Algorithm::Window),
    Method::plain(Algorithm::Uniform),
    Method::refined(Algorithm::Uniform),
    Method::plain(Algorithm::Simplify),
    Method::plain(Algorithm::NearOptimal),
    Method::plain(Algorithm::Optimal),
];

/// One measured point.
#[derive(Debug, Clone)]
struct Point {
    motion: &'static str,
    method: String,
    recovery: Recovery,
    rate: f64,
    keyframes: usize,
    reference_frames: usize,
    mean_mm: f64,
    max_mm: f64,
    /// θ (clusterings) or A, B (auto weights), as text.
    knobs: String,
    /// The optimum's mean error over as many anchors (key frames and
    /// reference frames), for selections with reference frames.
    optimal_at_anchors_mm: Option<f64>,
}

struct Loaded4 {
    spec: MotionSpec,
    motion: Motion,
    poses: Poses,
    mode: mokey_core::Mode,
}

fn load_motion(fixtures: &Path, spec: MotionSpec) -> Result<Loaded4> {
    let path = fixtures.join(spec.path);
    let loaded: Loaded = load(
        &path,
        ReadArgs {
            zeros_missing: spec.zeros_missing,
            threads: Some(1),
        },
    )?;
    let (poses, mode, _) = loaded
        .poses(None)
        .map_err(|e| InputError(format!("{}: {e}", path.display())))?;
    Ok(Loaded4 {
        spec,
        motion: loaded.motion,
        poses,
        mode,
    })
}

fn run_one(m: &Loaded4, request: &Request, cache: &mut Option<OptimalCache>) -> Result<Outcome> {
    pipeline::run_cached(&m.poses, &m.motion, request, cache)
        .map_err(|e| InputError(format!("{}: {e}", m.spec.path)).into())
}

fn request(
    algorithm: Algorithm,
    target: Target,
    params: Params,
    recovery: Recovery,
    refine: bool,
) -> Request {
    Request {
        algorithm,
        target,
        params,
        recovery,
        refine,
    }
}

fn weights_params(a: f64, b: f64) -> Params {
    Params {
        curvature_weight: a,
        torsion_weight: b,
        ..Params::default()
    }
}

/// Cluster 4 at `rate` for every (A, B) of the grid: mean errors, row A.
fn weight_grid(
    m: &Loaded4,
    weights: &[f64],
    rate: f64,
    recovery: Recovery,
) -> Result<Vec<Vec<f64>>> {
    let mut rows = Vec::new();
    for &a in weights {
        let mut row = Vec::new();
        for &b in weights {
            let r = request(
                Algorithm::Cluster4,
                Target::Rate(rate),
                weights_params(a, b),
                recovery,
                false,
            );
            row.push(run_one(m, &r, &mut None)?.measures.mean_error_mm);
        }
        rows.push(row);
    }
    Ok(rows)
}

fn point(
    m: &Loaded4,
    method: String,
    recovery: Recovery,
    rate: f64,
    o: &Outcome,
    knobs: String,
) -> Point {
    Point {
        motion: m.spec.kind,
        method,
        recovery,
        rate,
        keyframes: o.measures.keyframes,
        reference_frames: o.measures.reference_frames,
        mean_mm: o.measures.mean_error_mm,
        max_mm: o.measures.max_error_mm,
        knobs,
        optimal_at_anchors_mm: None,
    }
}

/// Everything measured on one motion.
struct MotionResults {
    spec: MotionSpec,
    frames: usize,
    nodes: usize,
    mode: mokey_core::Mode,
    points: Vec<Point>,
    /// θ sweep: (θ, algorithm, rate, mean, max), linear recovery.
    thetas: Vec<(f64, Algorithm, f64, f64, f64)>,
    /// Mean error at 5 % for A × B, linear.
    heat: Vec<Vec<f64>>,
    /// Cluster 4 with no low-pass / 2 Hz / 6 Hz, and Cluster 3, at 5 and 10 %.
    smoothing: Vec<(String, f64, f64)>,
}

fn measure_motion(m: &Loaded4, grid: Grid) -> Result<MotionResults> {
    let mut points = Vec::new();
    let weights = grid.weights();
    for recovery in [Recovery::Linear, Recovery::Slerp] {
        // One table per kind: the optimum's and the near-optimum's grids
        // differ, and one slot would rebuild them in turn.
        let (mut cache, mut near_cache) = (None, None);
        for &rate in grid.rates() {
            for method in METHODS {
                let started = std::time::Instant::now();
                let (o, knobs) = if method.auto_weights {
                    // A and B searched on the grid, the least mean error wins.
                    let mut best: Option<(f64, f64, f64)> = None;
                    for &a in weights {
                        for &b in weights {
                            let r = request(
                                Algorithm::Cluster4,
                                Target::Rate(rate),
                                weights_params(a, b),
                                recovery,
                                false,
                            );
                            let e = run_one(m, &r, &mut None)?.measures.mean_error_mm;
                            if best.is_none_or(|(_, _, be)| e < be) {
                                best = Some((a, b, e));
                            }
                        }
                    }
                    let (a, b, _) = best.unwrap_or((5.0, 3.0, 0.0));
                    let r = request(
                        Algorithm::Cluster4,
                        Target::Rate(rate),
                        weights_params(a, b),
                        recovery,
                        method.refine,
                    );
                    (run_one(m, &r, &mut None)?, format!("A={a} B={b}"))
                } else {
                    let r = request(
                        method.algorithm,
                        Target::Rate(rate),
                        Params::default(),
                        recovery,
                        method.refine,
                    );
                    let slot = if method.algorithm == Algorithm::NearOptimal {
                        &mut near_cache
                    } else {
                        &mut cache
                    };
                    let o = run_one(m, &r, slot)?;
                    let knobs = o
                        .threshold_deg
                        .map_or_else(String::new, |t| format!("θ={t:.4}"));
                    (o, knobs)
                };
                if std::env::var_os("MOKEY_REPORT_TIMES").is_some() {
                    eprintln!(
                        "  {} {} {rate}: {:.0} ms",
                        method.name(),
                        recovery.as_str(),
                        started.elapsed().as_secs_f64() * 1e3
                    );
                }
                let mut p = point(m, method.name(), recovery, rate, &o, knobs);
                if o.measures.reference_frames > 0 {
                    let anchors = o.measures.keyframes + o.measures.reference_frames;
                    let r = request(
                        Algorithm::Optimal,
                        Target::Count(anchors),
                        Params::default(),
                        recovery,
                        false,
                    );
                    p.optimal_at_anchors_mm =
                        Some(run_one(m, &r, &mut cache)?.measures.mean_error_mm);
                }
                points.push(p);
            }
        }
    }
    let mut thetas = Vec::new();
    for theta in grid.thetas() {
        for algorithm in [Algorithm::Cluster3, Algorithm::Cluster4] {
            let r = request(
                algorithm,
                Target::Threshold(theta),
                Params::default(),
                Recovery::Linear,
                false,
            );
            let o = run_one(m, &r, &mut None)?;
            thetas.push((
                theta,
                algorithm,
                o.measures.keyframe_rate,
                o.measures.mean_error_mm,
                o.measures.max_error_mm,
            ));
        }
    }
    let heat = weight_grid(m, weights, 0.05, Recovery::Linear)?;
    let mut smoothing = Vec::new();
    for (label, algorithm, hz) in [
        ("cluster3", Algorithm::Cluster3, None),
        ("cluster4, raw root path", Algorithm::Cluster4, None),
        (
            "cluster4, 2 Hz low-pass (default)",
            Algorithm::Cluster4,
            Some(2.0),
        ),
        ("cluster4, 6 Hz low-pass", Algorithm::Cluster4, Some(6.0)),
    ] {
        let mut at = [0.0; 2];
        for (k, rate) in [0.05, 0.1].into_iter().enumerate() {
            let params = Params {
                smoothing_hz: hz,
                ..Params::default()
            };
            let r = request(
                algorithm,
                Target::Rate(rate),
                params,
                Recovery::Linear,
                false,
            );
            at[k] = run_one(m, &r, &mut None)?.measures.mean_error_mm;
        }
        smoothing.push((label.to_owned(), at[0], at[1]));
    }
    Ok(MotionResults {
        spec: m.spec,
        frames: m.poses.frame_count(),
        nodes: m.poses.node_count(),
        mode: m.mode,
        points,
        thetas,
        heat,
        smoothing,
    })
}

/// Runs the experiments on the fixtures under `fixtures` and writes the page
/// into `out`. Returns the page's path.
pub fn run(fixtures: &Path, out: &Path, grid: Grid) -> Result<PathBuf> {
    std::fs::create_dir_all(out).with_context(|| format!("{}: cannot create", out.display()))?;
    let mut results = Vec::new();
    for spec in MOTIONS {
        eprintln!("mokey report: {} ({})", spec.kind, spec.path);
        let m = load_motion(fixtures, spec)?;
        results.push(measure_motion(&m, grid)?);
    }
    let page = write_page(&results, out, grid)?;
    Ok(page)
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

fn mean_at(r: &MotionResults, method: &str, recovery: Recovery, rate: f64) -> f64 {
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

#[expect(clippy::too_many_lines, reason = "one page, written top to bottom")]
fn write_page(results: &[MotionResults], out: &Path, grid: Grid) -> Result<PathBuf> {
    let write = |name: &str, text: &str| -> Result<()> {
        let p = out.join(name);
        std::fs::write(&p, text).with_context(|| format!("{}: cannot write", p.display()))
    };
    let mut md = String::new();
    let (best, best_ratio) = best_single_pass(results);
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
    // Summary.
    let _ = writeln!(md, "\n## Summary at 5 % key frames (linear recovery)\n");
    let _ = writeln!(
        md,
        "Mean error (mm). \"Best of ours\" is the single-pass method whose worst ratio to the optimum, over the four motions, both recoveries and 2 / 5 / 10 %, is the lowest: **{best}** ({best_ratio:.3}× at worst).\n"
    );
    md.push_str("<!-- summary -->\n");
    let _ = writeln!(
        md,
        "| motion | cluster3 | cluster4 | best of ours ({best}) | default ({}) | optimal |\n| --- | --- | --- | --- | --- | --- |",
        pipeline::DEFAULT_ALGORITHM.as_str()
    );
    for r in results {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} |",
            r.spec.kind,
            fmt_mm(mean_at(r, "cluster3", Recovery::Linear, 0.05)),
            fmt_mm(mean_at(r, "cluster4", Recovery::Linear, 0.05)),
            fmt_mm(mean_at(r, &best, Recovery::Linear, 0.05)),
            fmt_mm(mean_at(
                r,
                pipeline::DEFAULT_ALGORITHM.as_str(),
                Recovery::Linear,
                0.05
            )),
            fmt_mm(mean_at(r, "optimal", Recovery::Linear, 0.05)),
        );
    }
    md.push_str("<!-- /summary -->\n");
    // The answers, one line each, from the numbers below.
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
                mean_at(r, &best, rec, rate) <= mean_at(r, "uniform", rec, rate) * (1.0 + 1e-9)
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
    for recovery in [Recovery::Linear, Recovery::Slerp] {
        let mut line = format!("| {} |", recovery.as_str());
        for r in results {
            let count = Target::Rate(0.02).count(r.frames).unwrap_or(2);
            let (bound, stride) =
                mokey_core::extract::near_table(r.frames, r.nodes, recovery, count);
            let _ = write!(line, " {bound}, {stride} |");
        }
        let _ = writeln!(md, "{line}");
    }
    // Ratio to the optimum.
    let _ = writeln!(md, "\n## How far from the optimum\n");
    let _ = writeln!(
        md,
        "Mean error ÷ the optimum's at the same key-frame count; ≤ 1.25 is issue 6's bar for a single pass, and a method worse than uniform is marked ✗.\n"
    );
    for recovery in [Recovery::Linear, Recovery::Slerp] {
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
    // Open questions.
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
        write(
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
    // Figures per motion.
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
        write(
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
            write(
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
    // The CSV.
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
    write("results.csv", &csv)?;
    write("README.md", &md)?;
    Ok(out.join("README.md"))
}
