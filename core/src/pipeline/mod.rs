//! One call from a pose sequence to key frames, recovered motion and
//! measures: what the command line's `extract` and the app's knobs run.

use glam::DVec3;

use crate::extract::{self, Algorithm, Params, Selection};
use crate::keyfile::KeyFile;
use crate::measure::{Measures, Norm, Tally};
use crate::motion::Motion;
use crate::pose::Poses;
use crate::recover::Recovery;

mod tables;
pub use tables::{CachedTable, TableNeed, Tables, table_need};

/// How many key frames to aim for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Target {
    /// θ in degrees (clusterings only).
    Threshold(f64),
    /// A number of key frames.
    Count(usize),
    /// Key frames / frames.
    Rate(f64),
    /// The fewest key frames such that every frame recovers within this
    /// many mm under the norm ([`crate::tolerance`]): the optimum (and the
    /// default) take the exact minimum, the window the single pass.
    MaxError { mm: f64, norm: Norm },
}

impl Target {
    /// The key-frame count a target means for `frames` frames (at least 2,
    /// at most all); `None` for a threshold.
    #[must_use]
    pub fn count(self, frames: usize) -> Option<usize> {
        let lo = 2.min(frames);
        match self {
            Self::Threshold(_) | Self::MaxError { .. } => None,
            Self::Count(k) => Some(k.clamp(lo, frames)),
            Self::Rate(r) => Some(((r * frames as f64).round() as usize).clamp(lo, frames)),
        }
    }
}

/// The product's default algorithm (`mokey extract` with no `--algorithm`).
pub const DEFAULT_ALGORITHM: Algorithm = Algorithm::NearOptimal;
/// The default target when none is given: 5 % key frames.
pub const DEFAULT_TARGET: Target = Target::Rate(0.05);

/// What to run.
#[derive(Clone, Debug, PartialEq)]
pub struct Request {
    pub algorithm: Algorithm,
    pub target: Target,
    pub params: Params,
    pub recovery: Recovery,
    /// Move the chosen key frames while the error falls
    /// ([`crate::refine::refine`]).
    pub refine: bool,
    /// Key frames at every foot contact's first and last frame
    /// ([`crate::contact::events`]), so a planted foot stays planted
    /// ([`holds`]).
    pub contact_keys: bool,
    /// With a tolerance ([`Target::MaxError`]): weights by marker or joint
    /// name, and the hands-and-feet preset (a weight w holds its marker to
    /// the tolerance / w under the worst norm; [`crate::weights`]); empty:
    /// every weight 1.
    pub weights: crate::weights::Weights,
}

/// The frames a request must keep as key frames: the foot contact events
/// when it asks for contact keys, else none. Every method holds them: the
/// optimum and the tolerance searches never span one; the near-optimum
/// and the rest put each in the place of the nearest key frame
/// ([`Selection::holding`]), so the count stays unless the events outnumber
/// it; refinement does not move them.
#[must_use]
pub fn holds(poses: &Poses, request: &Request) -> Vec<usize> {
    if request.contact_keys {
        let (_, feet) = crate::contact::feet_of(poses);
        crate::contact::events(&feet, poses.frame_count())
    } else {
        Vec::new()
    }
}

impl Default for Request {
    fn default() -> Self {
        Self {
            algorithm: DEFAULT_ALGORITHM,
            target: DEFAULT_TARGET,
            params: Params::default(),
            recovery: Recovery::default(),
            refine: false,
            contact_keys: false,
            weights: crate::weights::Weights::default(),
        }
    }
}

/// A request that cannot be run.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum RequestError {
    #[error("{0} takes a key-frame count or rate, not a threshold")]
    ThresholdForBaseline(&'static str),
    #[error(
        "{0} takes a key-frame count, rate or threshold, not --max-error (which the optimum, near-optimal and the window take)"
    )]
    ToleranceFor(&'static str),
    #[error("the motion has no frames")]
    NoFrames,
    /// A knob out of its range; `knob` is its command-line name (without
    /// the dashes), which the app maps to its widget.
    #[error("--{knob}: {message}")]
    Knob { knob: &'static str, message: String },
    /// The work would take more memory or time than allowed.
    #[error("{0}")]
    TooCostly(String),
}

impl RequestError {
    fn knob(knob: &'static str, message: impl Into<String>) -> Self {
        Self::Knob {
            knob,
            message: message.into(),
        }
    }
}

impl Request {
    /// Checks every knob against its range, for a motion sampled at
    /// `rate_hz`: θ finite and > 0; weights finite and ≥ 0, the level
    /// weights with at least one > 0; η in (0, 1]; a rate in (0, 1]; a
    /// count ≥ 2; a low-pass cut-off finite, > 0 and below Nyquist
    /// (`rate_hz / 2`).
    ///
    /// # Errors
    /// The first knob out of range, named as on the command line.
    pub fn validate(&self, rate_hz: f64) -> Result<(), RequestError> {
        let finite_pos = |v: f64| v.is_finite() && v > 0.0;
        match self.target {
            Target::Threshold(t) if !finite_pos(t) => {
                return Err(RequestError::knob(
                    "threshold",
                    format!("θ must be a finite number of degrees above 0, found {t}"),
                ));
            }
            Target::Rate(r) if !(r.is_finite() && r > 0.0 && r <= 1.0) => {
                return Err(RequestError::knob(
                    "rate",
                    format!("the key-frame rate must be in (0, 1], found {r}"),
                ));
            }
            Target::Count(k) if k < 2 => {
                return Err(RequestError::knob(
                    "count",
                    format!("at least 2 key frames (the first and the last), found {k}"),
                ));
            }
            Target::MaxError { mm, .. } if !finite_pos(mm) => {
                return Err(RequestError::knob(
                    "max-error",
                    format!("the tolerance must be a finite number of mm above 0, found {mm}"),
                ));
            }
            Target::MaxError { .. } if self.refine => {
                return Err(RequestError::knob(
                    "refine",
                    "refinement keeps the count, not the tolerance: it cannot go with --max-error",
                ));
            }
            Target::MaxError { .. }
                if !matches!(
                    self.algorithm,
                    Algorithm::Optimal | Algorithm::NearOptimal | Algorithm::Window
                ) =>
            {
                return Err(RequestError::ToleranceFor(self.algorithm.as_str()));
            }
            _ => {}
        }
        if self.params.adapt.is_some()
            && (self.algorithm != Algorithm::Cluster1
                || !matches!(self.target, Target::Rate(_) | Target::Count(_)))
        {
            return Err(RequestError::knob(
                "adaptive",
                "the thesis' adjustment is written for Cluster 1 at a target rate or count (--algorithm cluster1 --rate R or --count K)",
            ));
        }
        if !self.weights.is_empty() && !matches!(self.target, Target::MaxError { .. }) {
            return Err(RequestError::knob(
                "weights",
                "per-marker weights bound a tolerance: they go with --max-error",
            ));
        }
        let p = &self.params;
        for (knob, v) in [
            ("curvature-weight", p.curvature_weight),
            ("torsion-weight", p.torsion_weight),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(RequestError::knob(
                    knob,
                    format!("a weight must be finite and at least 0, found {v}"),
                ));
            }
        }
        if let Some(w) = p
            .level_weights
            .iter()
            .find(|w| !(w.is_finite() && **w >= 0.0))
        {
            return Err(RequestError::knob(
                "level-weights",
                format!("every weight must be finite and at least 0, found {w}"),
            ));
        }
        if !p.level_weights.is_empty() && p.level_weights.iter().all(|w| *w == 0.0) {
            return Err(RequestError::knob(
                "level-weights",
                "at least one level must weigh more than 0",
            ));
        }
        if let extract::CentreUpdate::LearningRate(eta) = p.centre
            && !(eta.is_finite() && eta > 0.0 && eta <= 1.0)
        {
            return Err(RequestError::knob(
                "eta",
                format!("the learning rate must be in (0, 1], found {eta}"),
            ));
        }
        if let Some(hz) = p.smoothing_hz {
            let nyquist = rate_hz / 2.0;
            if !(finite_pos(hz) && hz < nyquist) {
                return Err(RequestError::knob(
                    "smoothing",
                    format!(
                        "the low-pass cut-off must be above 0 and below the Nyquist frequency \
                         ({nyquist} Hz at {rate_hz} Hz), found {hz} Hz"
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// What came of it.
#[derive(Clone, Debug)]
pub struct Outcome {
    pub selection: Selection,
    /// θ used (given, or found by the search), for the clusterings.
    pub threshold_deg: Option<f64>,
    pub keyfile: KeyFile,
    /// Recovered positions, frame-major, file units: every sample, the
    /// source's gaps filled as the representation fills them (what the
    /// app draws). Outputs go through [`Outcome::recovered_as_source`].
    pub recovered: Vec<DVec3>,
    pub measures: Measures,
    /// The key-frame file as written (`payload_bytes` is its length).
    pub keyfile_bytes: Vec<u8>,
    /// Bytes of the key-frame file.
    pub payload_bytes: usize,
    /// Bytes of the raw positions as f32 (frames × markers × 12).
    pub raw_bytes: usize,
}

impl Outcome {
    /// The recovered positions with a sample only where the source had
    /// one: what every output writes unless the user asks to fill gaps.
    #[must_use]
    pub fn recovered_as_source(&self) -> Vec<DVec3> {
        let mut positions = self.recovered.clone();
        if let Some(mask) = &self.keyfile.presence {
            mask.blank(&mut positions);
        }
        positions
    }
}

/// Extracts, recovers from the key-frame file's values, and measures.
///
/// # Errors
/// A threshold for a baseline, or no frames.
pub fn run(poses: &Poses, motion: &Motion, request: &Request) -> Result<Outcome, RequestError> {
    run_cached(poses, motion, request, &mut None)
}

/// [`run`], reusing (and filling) `cache` for the optimum. The table is
/// reused when it was built for the same recovery with a segment bound at
/// least the one this count needs (a longer bound only widens the search,
/// so the result is still the optimum); otherwise it is rebuilt.
///
/// # Errors
/// As [`run`].
pub fn run_cached(
    poses: &Poses,
    motion: &Motion,
    request: &Request,
    cache: &mut Option<CachedTable>,
) -> Result<Outcome, RequestError> {
    let (selection, threshold) = select(poses, request, cache)?;
    Ok(finish(poses, motion, request, selection, threshold))
}

/// The first half of [`run_cached`]: the selection (before refinement)
/// and the θ the clusterings used.
///
/// # Errors
/// As [`run`].
pub fn select(
    poses: &Poses,
    request: &Request,
    cache: &mut Option<CachedTable>,
) -> Result<(Selection, Option<f64>), RequestError> {
    select_reporting(poses, request, cache, &mut |_| {})
}

/// What a long selection reports as it goes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Progress {
    /// The segment-cost table, this share of it done (0–1).
    Table(f64),
    /// A count search, this many runs done.
    Search(usize),
}

/// [`select`], calling `progress` as the work goes (every few rows of a
/// segment-cost table, every run of a count search), for a progress bar.
///
/// # Errors
/// As [`run`], and a knob out of range ([`Request::validate`]).
pub fn select_reporting(
    poses: &Poses,
    request: &Request,
    cache: &mut Option<CachedTable>,
    progress: &mut dyn FnMut(Progress),
) -> Result<(Selection, Option<f64>), RequestError> {
    let frames = poses.frame_count();
    if frames == 0 {
        return Err(RequestError::NoFrames);
    }
    request.validate(poses.rate_hz())?;
    let algorithm = request.algorithm;
    let holds = holds(poses, request);
    let (selection, threshold) = match (algorithm.is_clustering(), request.target) {
        (true, Target::Threshold(theta)) => {
            let p = Params {
                threshold_deg: theta,
                ..request.params.clone()
            };
            (extract::cluster(poses, algorithm, &p), Some(theta))
        }
        (true, target) if request.params.adapt.is_some() => {
            // The thesis' adjustment toward the count, one pass, no search.
            let count = target.count(frames).unwrap_or(2);
            let adapt = request
                .params
                .adapt
                .unwrap_or_else(|| unreachable!("matched"));
            let a = extract::adaptive::cluster_adaptive(poses, &request.params, adapt, count);
            let theta = a.thetas.last().copied();
            (a.selection, theta)
        }
        (true, target) => {
            let count = target.count(frames).unwrap_or(2);
            let mut search = crate::search::CountSearch::threshold(
                poses,
                algorithm,
                &request.params,
                count,
                None,
            );
            while !search.step(poses) {
                progress(Progress::Search(search.runs()));
            }
            let (theta, s) = search.finish(poses);
            (s, Some(theta))
        }
        (false, Target::Threshold(_)) => {
            return Err(RequestError::ThresholdForBaseline(algorithm.as_str()));
        }
        (_, Target::MaxError { mm, norm }) => {
            // The optimum: the exact minimum; the default: the single pass
            // with one segment of look-ahead (the minimum's count on the
            // four experiment motions at 1–10 mm); the window: the plain
            // opening window (docs/decisions.md).
            let weights = request
                .weights
                .resolve(poses)
                .map_err(|e| RequestError::knob("weights", e.to_string()))?;
            let bound = crate::tolerance::Bound {
                mm,
                norm,
                weights: &weights,
            };
            let reduced = match algorithm {
                Algorithm::Optimal => {
                    crate::tolerance::fewest(poses, request.recovery, &bound, &holds)
                }
                Algorithm::Window => {
                    crate::tolerance::opening_window(poses, request.recovery, &bound, &holds)
                }
                _ => crate::tolerance::single_pass(poses, request.recovery, &bound, &holds),
            };
            (reduced.selection, None)
        }
        (false, target) => {
            let count = target.count(frames).unwrap_or(2);
            let s = match algorithm {
                Algorithm::Uniform => extract::uniform(frames, count),
                Algorithm::CMeans => extract::cmeans(poses, &request.params, count),
                Algorithm::Simplify => {
                    extract::simplify(poses, request.recovery, Some(count), None)
                }
                Algorithm::Window => {
                    let mut search =
                        crate::search::CountSearch::tolerance(poses, request.recovery, count);
                    while !search.step(poses) {
                        progress(Progress::Search(search.runs()));
                    }
                    search.finish(poses).1
                }
                _ => {
                    let need = table_need(request, poses)
                        .unwrap_or_else(|| unreachable!("the optimum by count"));
                    let table = match cache.take() {
                        Some(c) if c.fits(&need) => c.table,
                        _ => {
                            // This count's own table: the same answer as
                            // the whole one's, a fraction of its work.
                            let need = need.first();
                            let mut builder = need.builder(poses);
                            // Rows a step: a few hundred thousand evaluations.
                            let rows = (1 << 18) / (need.bound * poses.node_count()).max(1);
                            while !builder.advance(poses, rows.max(1)) {
                                progress(Progress::Table(builder.progress()));
                            }
                            builder
                                .finish()
                                .unwrap_or_else(|| unreachable!("every row was computed"))
                        }
                    };
                    let (keys, _) = if algorithm == Algorithm::NearOptimal {
                        table.near_optimal_holding(poses, count, &holds)
                    } else {
                        table.optimal_holding(count, extract::default_bound(frames, count), &holds)
                    };
                    *cache = Some(CachedTable {
                        recovery: request.recovery,
                        table,
                    });
                    Selection::from_keyframes(frames, &keys)
                }
            };
            (s, None)
        }
    };
    Ok((selection.holding(&holds), threshold))
}

/// The search a request needs before its selection, when it aims a
/// clustering or the window at a count: a UI runs it one step per frame
/// and hands the result to [`finish`]. `None` for everything else.
#[must_use]
pub fn search_for(poses: &Poses, request: &Request) -> Option<crate::search::CountSearch> {
    // A knob out of range has no search: [`select`] reports it.
    request.validate(poses.rate_hz()).ok()?;
    let count = request.target.count(poses.frame_count())?;
    match request.algorithm {
        // The adaptive thresholds take no search: one pass.
        _ if request.params.adapt.is_some() => None,
        a if a.is_clustering() => Some(crate::search::CountSearch::threshold(
            poses,
            a,
            &request.params,
            count,
            None,
        )),
        Algorithm::Window => Some(crate::search::CountSearch::tolerance(
            poses,
            request.recovery,
            count,
        )),
        _ => None,
    }
}

/// From a selection to the outcome: refinement when asked, the key-frame
/// file, recovery from its values, and the measures. `threshold` is the θ
/// the clusterings used.
#[must_use]
pub fn finish(
    poses: &Poses,
    motion: &Motion,
    request: &Request,
    selection: Selection,
    threshold: Option<f64>,
) -> Outcome {
    finish_with(poses, motion, request, selection, threshold, false)
}

/// [`finish`]; `refined` says the selection was already refined (by a
/// [`crate::refine::Refiner`] stepped elsewhere), so it is not again.
#[must_use]
pub fn finish_with(
    poses: &Poses,
    motion: &Motion,
    request: &Request,
    selection: Selection,
    threshold: Option<f64>,
    refined: bool,
) -> Outcome {
    let algorithm = request.algorithm;
    let frames = poses.frame_count();
    let selection = if request.refine && !refined && algorithm != Algorithm::Optimal {
        let mut r = crate::refine::Refiner::new(poses, request.recovery, &selection)
            .holding(&holds(poses, request));
        while !r.step(poses, usize::MAX) {}
        r.finish()
    } else {
        selection
    };
    let params = describe(request, threshold);
    let keyfile = KeyFile::new(
        poses,
        &selection,
        motion.frame_numbers.first().copied().unwrap_or(1),
        motion.times_secs.first().copied().unwrap_or(0.0),
        &motion.units.name,
        algorithm.as_str(),
        request.recovery,
        &params,
    );
    // Each frame measured as it is recovered, while it is in cache.
    let mut tally = Tally::new(poses);
    let recovered = keyfile.recover_each(|f, row| tally.push(f, row));
    let measures = tally.finish(selection.keyframe_count(), selection.reference_count());
    let keyfile_bytes = keyfile.to_bytes();
    let payload_bytes = keyfile_bytes.len();
    Outcome {
        selection,
        threshold_deg: threshold,
        keyfile,
        recovered,
        measures,
        keyfile_bytes,
        payload_bytes,
        raw_bytes: frames * poses.node_count() * 12,
    }
}

/// The parameters as `key=value;…` for the file's header.
fn describe(request: &Request, threshold: Option<f64>) -> String {
    let p = &request.params;
    let mut parts = vec![format!("recovery={}", request.recovery.as_str())];
    if request.refine {
        parts.push("refine=true".to_owned());
    }
    if request.contact_keys {
        parts.push("contact_keys=true".to_owned());
    }
    if let Some(t) = threshold {
        parts.push(format!("threshold_deg={t}"));
    }
    match request.target {
        Target::Count(k) => parts.push(format!("count={k}")),
        Target::Rate(r) => parts.push(format!("rate={r}")),
        Target::Threshold(_) => {}
        Target::MaxError { mm, norm } => {
            parts.push(format!("max_error_mm={mm};norm={}", norm.as_str()));
        }
    }
    if request.algorithm == Algorithm::Cluster4 {
        parts.push(format!("curvature_weight={}", p.curvature_weight));
        parts.push(format!("torsion_weight={}", p.torsion_weight));
        parts.push(format!(
            "smoothing_hz={}",
            p.smoothing_hz
                .map_or_else(|| "none".to_owned(), |h| h.to_string())
        ));
    }
    if let Some(a) = p.adapt {
        parts.push(format!("adaptive={};seed={}", a.scheme.as_str(), a.seed));
    }
    if request.algorithm.is_clustering() {
        match p.centre {
            extract::CentreUpdate::Mean => parts.push("centre=mean".to_owned()),
            extract::CentreUpdate::LearningRate(eta) => parts.push(format!("eta={eta}")),
        }
        if !p.level_weights.is_empty() {
            let w: Vec<String> = p.level_weights.iter().map(ToString::to_string).collect();
            parts.push(format!("level_weights={}", w.join(",")));
        }
    }
    parts.join(";")
}
