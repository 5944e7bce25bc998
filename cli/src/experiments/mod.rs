//! `mokey report`: the thesis' experiments (ch. 10) on four real captures,
//! reproduced and carried further, written as a Markdown page with SVG
//! figures and a CSV of every number (`docs/experiments/`).
//!
//! Deterministic: no timings and no randomness reach the page, so a rerun
//! on any machine writes the same bytes.

use std::path::{Path, PathBuf};

use anyhow::{Context as _, Result};
use mokey_core::extract::{Algorithm, Params};
use mokey_core::pipeline::{self, CachedTable, Outcome, Request, Target};
use mokey_core::pose::Poses;
use mokey_core::recover::Recovery;
use mokey_core::{Loaded, Motion};

use crate::args::ReadArgs;
use crate::input::{InputError, load};

mod adaptive;
mod c1;
mod cmeans;
mod cubic;
mod page;
mod similar;
mod tolerance;
use page::write_page;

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

fn run_one(m: &Loaded4, request: &Request, cache: &mut Option<CachedTable>) -> Result<Outcome> {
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
        contact_keys: false,
        weights: mokey_core::weights::Weights::default(),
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
    /// Cubic recovery against the linear optimum, per rate.
    cubic: Vec<cubic::CubicRow>,
    /// Reduction to a tolerance, per tolerance.
    tolerance: Vec<tolerance::ToleranceRow>,
    /// The thesis' adaptive thresholds, per rate and scheme.
    adaptive: Vec<adaptive::AdaptiveRow>,
    /// The thesis' C-means, per rate.
    cmeans: Vec<cmeans::CMeansRow>,
}

fn measure_motion(m: &Loaded4, grid: Grid) -> Result<MotionResults> {
    let mut points = Vec::new();
    let weights = grid.weights();
    for recovery in [Recovery::Linear, Recovery::Slerp, Recovery::Cubic] {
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
        cubic: cubic::measure_cubic(m, grid)?,
        tolerance: tolerance::measure_tolerance(m)?,
        adaptive: adaptive::measure_adaptive(m)?,
        cmeans: cmeans::measure_cmeans(m)?,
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
    eprintln!("mokey report: similar takes (every labelled fixture)");
    let retrieval = similar::measure(fixtures)?;
    let page = write_page(&results, &retrieval, out, grid)?;
    Ok(page)
}
