//! The search for a knob (θ of the clusterings, the window's tolerance)
//! that gives a target key-frame count, one run at a time.
//!
//! The count falls as the knob grows (for Cluster 2 not always), and
//! ln(count) is close to linear in ln(knob), so the search brackets the
//! target in ln(knob) and steps by safeguarded interpolation (Illinois): a
//! handful of runs. A run whose count passes the best so far is cut short
//! (its cap): it is no candidate, and the search needs from it only "knob
//! too small", with an estimate of its count from its pace. Where no run
//! landed within one key frame, a geometric grid of 97 values looks for
//! other crossings and the same steps narrow each.
//!
//! [`Stepper`] holds the logic with no runner: ask it for the next knob,
//! run it, feed the result back. [`CountSearch`] drives it on a pose
//! sequence one run per [`CountSearch::step`], so that a UI can spread a
//! long search over frames with a progress bar.

use crate::extract::{self, Algorithm, Params, Selection};
use crate::pose::Poses;
use crate::recover::Recovery;

/// A run's key-frame count, or an estimate when it was cut short.
#[derive(Clone, Copy, Debug)]
enum Count {
    Exact(usize),
    /// Passed the cap; the estimate is above the target.
    Above(usize),
}

impl Count {
    fn value(self) -> usize {
        match self {
            Self::Exact(c) | Self::Above(c) => c,
        }
    }
}

/// A bracket end: the knob and its count.
type End = Option<(f64, f64)>;

/// Illinois steps on ln(count) − ln(target) against ln(knob).
#[derive(Clone, Copy, Debug)]
struct Illinois {
    xl: f64,
    yl: f64,
    xh: f64,
    yh: f64,
    side: i8,
    steps: usize,
}

impl Illinois {
    fn new(lo: (f64, f64), hi: (f64, f64), target: usize) -> Self {
        let y = (target as f64).ln();
        Self {
            xl: lo.0.ln(),
            yl: lo.1.ln() - y,
            xh: hi.0.ln(),
            yh: hi.1.ln() - y,
            side: 0,
            steps: 0,
        }
    }

    fn next(&self) -> Option<f64> {
        if self.xh - self.xl < 1e-9 || self.steps >= 64 {
            return None;
        }
        // yl > 0 > yh; keep the step inside the middle of the bracket.
        let t = (self.yl / (self.yl - self.yh)).clamp(0.02, 0.98);
        Some((self.xl + t * (self.xh - self.xl)).exp())
    }

    fn feed(&mut self, knob: f64, count: usize, target: usize) {
        self.steps += 1;
        let x = knob.ln();
        let yc = (count.max(1) as f64).ln() - (target as f64).ln();
        if yc > 0.0 {
            (self.xl, self.yl) = (x, yc);
            if self.side == -1 {
                self.yh *= 0.5;
            }
            self.side = -1;
        } else {
            (self.xh, self.yh) = (x, yc);
            if self.side == 1 {
                self.yl *= 0.5;
            }
            self.side = 1;
        }
    }
}

#[derive(Clone, Debug)]
enum Phase {
    /// The first run: at the hint, or at the maximum.
    Start,
    /// Growing a bracket from the hint by factors of 1.5; `to_max` when
    /// the next run is the maximum itself.
    Grow {
        x: f64,
        to_max: bool,
    },
    Narrow(Illinois),
    /// Scanning the grid: the counts so far.
    Grid(Vec<Count>),
    /// Narrowing the grid's brackets in turn.
    Brackets {
        brackets: Vec<((f64, f64), (f64, f64))>,
        current: Option<Illinois>,
    },
    Done,
}

/// The search logic with no runner (see the module's documentation).
#[derive(Clone, Debug)]
pub struct Stepper {
    target: usize,
    frames: usize,
    min: f64,
    grid_min: f64,
    max: f64,
    hint: Option<f64>,
    lo: End,
    hi: End,
    phase: Phase,
    /// (gap to the target, knob, selection) of the nearest count so far.
    best: Option<(usize, f64, Selection)>,
    runs: usize,
}

const GRID: usize = 97;

impl Stepper {
    /// A search for `target` key frames among `frames`, the knob between
    /// `min` (taken to keep every frame) and `max`; the grid for counts
    /// that are not monotone starts at `grid_min`.
    #[must_use]
    pub fn new(
        target: usize,
        frames: usize,
        (min, grid_min, max): (f64, f64, f64),
        hint: Option<f64>,
    ) -> Self {
        Self {
            target,
            frames,
            min,
            grid_min,
            max,
            hint: hint.filter(|h| h.is_finite() && *h > min && *h < max),
            lo: None,
            hi: None,
            phase: Phase::Start,
            best: None,
            runs: 0,
        }
    }

    fn gap(&self) -> Option<usize> {
        self.best.as_ref().map(|b| b.0)
    }

    fn grid(&self, k: usize) -> f64 {
        self.grid_min * (self.max / self.grid_min).powf(k as f64 / (GRID - 1) as f64)
    }

    /// The most key frames the next run needs to complete: past the best
    /// count so far it can be cut short.
    #[must_use]
    pub fn cap(&self) -> usize {
        self.gap().map_or(usize::MAX, |g| self.target + g)
    }

    /// Runs so far.
    #[must_use]
    pub fn runs(&self) -> usize {
        self.runs
    }

    /// The knob to run next, or `None` when the search is over.
    #[must_use]
    pub fn next(&self) -> Option<f64> {
        match &self.phase {
            Phase::Start => Some(self.hint.unwrap_or(self.max)),
            Phase::Grow { x, to_max } => Some(if *to_max { self.max } else { *x }),
            Phase::Narrow(ill) => ill.next(),
            Phase::Grid(counts) => Some(self.grid(counts.len())),
            Phase::Brackets { current, .. } => current.and_then(|i| i.next()),
            Phase::Done => None,
        }
    }

    fn place(&mut self, x: f64, count: Count) {
        match count {
            Count::Exact(c) if c < self.target => self.hi = Some((x, c.max(1) as f64)),
            Count::Exact(c) if c == self.target => {}
            Count::Exact(c) | Count::Above(c) => self.lo = Some((x, c as f64)),
        }
    }

    /// Feeds the result of running `knob` (as the runner's
    /// `Err(estimate)` when it was cut short at [`Self::cap`]).
    pub fn feed(&mut self, knob: f64, result: Result<Selection, usize>) {
        self.runs += 1;
        let count = match result {
            Ok(s) => {
                let c = s.keyframe_count();
                let gap = c.abs_diff(self.target);
                if self.gap().is_none_or(|g| gap < g) {
                    self.best = Some((gap, knob, s));
                }
                Count::Exact(c)
            }
            Err(estimate) => Count::Above(estimate.max(self.target + 1)),
        };
        let hit = matches!(count, Count::Exact(c) if c == self.target);
        let phase = std::mem::replace(&mut self.phase, Phase::Done);
        self.phase = match phase {
            Phase::Start => {
                self.place(knob, count);
                if self.hint.is_some() {
                    self.grow(knob)
                } else {
                    // The knob → min keeps every frame.
                    self.lo = Some((self.min, self.frames as f64));
                    self.narrow()
                }
            }
            Phase::Grow { .. } => {
                self.place(knob, count);
                self.grow(knob)
            }
            Phase::Narrow(mut ill) => {
                if hit {
                    self.after_narrow()
                } else {
                    ill.feed(knob, count.value(), self.target);
                    if self.gap() == Some(0) || ill.next().is_none() {
                        self.after_narrow()
                    } else {
                        Phase::Narrow(ill)
                    }
                }
            }
            Phase::Grid(mut counts) => {
                counts.push(count);
                if counts.len() < GRID {
                    Phase::Grid(counts)
                } else {
                    let mut brackets = Vec::new();
                    for k in 0..GRID - 1 {
                        if let (Count::Exact(h), c) = (counts[k + 1], counts[k])
                            && h < self.target
                            && c.value() > self.target
                        {
                            brackets.push((
                                (self.grid(k), c.value() as f64),
                                (self.grid(k + 1), h.max(1) as f64),
                            ));
                        }
                    }
                    brackets.reverse();
                    self.next_bracket(brackets)
                }
            }
            Phase::Brackets {
                brackets,
                current: Some(mut ill),
            } => {
                if hit {
                    Phase::Done
                } else {
                    ill.feed(knob, count.value(), self.target);
                    if self.gap() == Some(0) {
                        Phase::Done
                    } else if ill.next().is_none() {
                        self.next_bracket(brackets)
                    } else {
                        Phase::Brackets {
                            brackets,
                            current: Some(ill),
                        }
                    }
                }
            }
            Phase::Brackets { current: None, .. } | Phase::Done => Phase::Done,
        };
    }

    /// After a run while growing the bracket from the hint.
    fn grow(&mut self, x: f64) -> Phase {
        if self.gap() == Some(0) {
            return Phase::Done;
        }
        match (self.lo, self.hi) {
            (None, _) => {
                let next = x / 1.5;
                if next < self.min {
                    self.lo = Some((self.min, self.frames as f64));
                    self.narrow()
                } else {
                    Phase::Grow {
                        x: next,
                        to_max: false,
                    }
                }
            }
            (_, None) => {
                if x >= self.max {
                    // The maximum itself was run: nothing fewer to find.
                    self.narrow()
                } else {
                    let next = x * 1.5;
                    Phase::Grow {
                        x: next.min(self.max),
                        to_max: next > self.max,
                    }
                }
            }
            _ => self.narrow(),
        }
    }

    fn narrow(&mut self) -> Phase {
        match (self.lo, self.hi) {
            (Some(l), Some(h)) if self.gap() != Some(0) => {
                let ill = Illinois::new(l, h, self.target);
                if ill.next().is_some() {
                    Phase::Narrow(ill)
                } else {
                    self.after_narrow()
                }
            }
            _ => self.after_narrow(),
        }
    }

    fn after_narrow(&self) -> Phase {
        if self.gap().is_some_and(|g| g <= 1) {
            Phase::Done
        } else {
            Phase::Grid(Vec::with_capacity(GRID))
        }
    }

    fn next_bracket(&self, mut brackets: Vec<((f64, f64), (f64, f64))>) -> Phase {
        while let Some((l, h)) = brackets.pop() {
            let ill = Illinois::new(l, h, self.target);
            if ill.next().is_some() {
                return Phase::Brackets {
                    brackets,
                    current: Some(ill),
                };
            }
        }
        Phase::Done
    }

    /// The knob and selection nearest the target, once [`Self::next`] is
    /// `None` (or at any time after the first run).
    #[must_use]
    pub fn finish(self) -> Option<(f64, Selection)> {
        self.best.map(|(_, knob, s)| (knob, s))
    }

    /// Runs the whole search with `run(knob, cap)`.
    pub fn run_all(
        mut self,
        mut run: impl FnMut(f64, usize) -> Result<Selection, usize>,
    ) -> Option<(f64, Selection)> {
        while let Some(x) = self.next() {
            let cap = self.cap();
            let r = run(x, cap);
            self.feed(x, r);
        }
        self.finish()
    }
}

/// What a [`CountSearch`] turns.
#[derive(Clone, Debug)]
enum Knob {
    Threshold {
        algorithm: Algorithm,
        params: Params,
        geometry: Option<(Vec<f64>, Vec<f64>)>,
    },
    /// The recovery, the longest segment, and what the window's checks
    /// need, made once for all the runs.
    Tolerance(
        Recovery,
        usize,
        std::sync::Arc<crate::segment::Reconstructed>,
    ),
}

/// A clustering's θ search (or the window's tolerance search) for a count,
/// one run per [`Self::step`]: pass the same poses each time.
#[derive(Clone, Debug)]
pub struct CountSearch {
    knob: Knob,
    stepper: Stepper,
}

impl CountSearch {
    /// The θ search of clustering `algorithm` for `target` key frames.
    ///
    /// # Panics
    /// If `algorithm` is not a clustering.
    #[must_use]
    pub fn threshold(
        poses: &Poses,
        algorithm: Algorithm,
        params: &Params,
        target: usize,
        hint: Option<f64>,
    ) -> Self {
        assert!(algorithm.is_clustering(), "{algorithm:?} has no θ");
        let geometry =
            (algorithm == Algorithm::Cluster4).then(|| extract::root_geometry(poses, params));
        Self {
            knob: Knob::Threshold {
                algorithm,
                params: params.clone(),
                geometry,
            },
            stepper: Stepper::new(target, poses.frame_count(), (1e-3, 0.01, 180.0), hint),
        }
    }

    /// The window's tolerance search for `target` key frames; segments are
    /// at most the optimum's bound for that count long (4 × the mean
    /// spacing, at least 64 frames), which bounds a stream's buffer and the
    /// work of a run.
    #[must_use]
    pub fn tolerance(poses: &Poses, mode: Recovery, target: usize) -> Self {
        let ceiling = crate::window::window_ceiling_mm(poses, mode);
        Self {
            knob: Knob::Tolerance(
                mode,
                extract::default_bound(poses.frame_count(), target),
                std::sync::Arc::new(crate::segment::Reconstructed::new(poses, mode)),
            ),
            stepper: Stepper::new(
                target,
                poses.frame_count(),
                (ceiling * 1e-9, ceiling * 1e-5, ceiling),
                None,
            ),
        }
    }

    /// One run; returns whether the search is over.
    pub fn step(&mut self, poses: &Poses) -> bool {
        let Some(x) = self.stepper.next() else {
            return true;
        };
        let cap = self.stepper.cap();
        let result = match &self.knob {
            Knob::Threshold {
                algorithm,
                params,
                geometry,
            } => {
                let p = Params {
                    threshold_deg: x,
                    ..params.clone()
                };
                extract::cluster_with(poses, *algorithm, &p, geometry.as_ref(), cap, true)
            }
            Knob::Tolerance(mode, longest, reconstructed) => {
                crate::window::window_capped(poses, *mode, x, cap, *longest, Some(reconstructed))
            }
        };
        self.stepper.feed(x, result);
        self.stepper.next().is_none()
    }

    /// Runs so far.
    #[must_use]
    pub fn runs(&self) -> usize {
        self.stepper.runs()
    }

    /// The target count, and the nearest count found so far.
    #[must_use]
    pub fn nearest(&self) -> (usize, Option<usize>) {
        (
            self.stepper.target,
            self.stepper.best.as_ref().map(|b| b.2.keyframe_count()),
        )
    }

    /// The knob (θ in degrees, or the tolerance in mm) and the selection
    /// nearest the target; runs what is left first.
    #[must_use]
    pub fn finish(mut self, poses: &Poses) -> (f64, Selection) {
        while !self.step(poses) {}
        self.stepper
            .finish()
            .unwrap_or_else(|| unreachable!("the first run has no cap, so it always completes"))
    }
}

/// θ for a target number of key frames (thesis future work 1; its
/// adaptive schemes failed). Returns θ and the selection whose count is
/// nearest the target.
///
/// The count falls as θ grows for Cluster 1, 3 and 4 (Cluster 2 can open
/// more clusters at a larger θ), and ln(count) is close to linear in ln θ,
/// so the search brackets the target in ln θ and steps by safeguarded
/// interpolation (Illinois), a handful of clusterings in all. A run whose
/// count passes the best so far is cut short: it is no candidate, and all
/// the search needs from it is that θ was too small. Where the count is
/// not monotone and no θ hit the target within one frame, a geometric grid
/// over 0.01°–180° looks for other crossings.
#[must_use]
pub fn cluster_to_count(
    poses: &Poses,
    algorithm: Algorithm,
    params: &Params,
    target: usize,
) -> (f64, Selection) {
    cluster_to_count_from(poses, algorithm, params, target, None)
}

/// [`cluster_to_count`] starting from a θ near the answer (the last one
/// found, when a slider moves): the bracket grows from `hint` by factors
/// of 1.5, which saves the first steps from 180°.
#[must_use]
pub fn cluster_to_count_from(
    poses: &Poses,
    algorithm: Algorithm,
    params: &Params,
    target: usize,
    hint: Option<f64>,
) -> (f64, Selection) {
    CountSearch::threshold(poses, algorithm, params, target, hint).finish(poses)
}

/// The opening window ([`crate::window::window`]) at the tolerance whose
/// count is nearest `target`, found as θ is for the clusterings. Returns
/// the tolerance (mm) and the selection.
#[must_use]
pub fn window_to_count(poses: &Poses, mode: Recovery, target: usize) -> (f64, Selection) {
    CountSearch::tolerance(poses, mode, target).finish(poses)
}
