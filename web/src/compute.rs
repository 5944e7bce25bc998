//! The work and when it runs: jobs off the UI thread on the desktop, the
//! segment-cost table, the θ search, refinement and the sweep in slices
//! across frames (the browser has no threads), and how long a slice may take.

use std::sync::{Arc, Mutex};

use eframe::egui::{self};
use mokey_core::extract::{self, Algorithm};
use mokey_core::pipeline::{self, Outcome, Request, Target};
use mokey_core::pose::Poses;
use mokey_core::recover::Recovery;
use mokey_core::search::CountSearch;
use mokey_core::{Mode, Motion};

use crate::app::MokeyApp;
use crate::doc::{Computed, Doc, SweepPoint};
use crate::platform;

pub(crate) type Slot<T> = Arc<Mutex<Option<T>>>;

/// Work that runs off the UI thread on the desktop (and in place on the
/// web, where there are no threads).
pub(crate) struct Job<T> {
    pub(crate) slot: Slot<T>,
    pub(crate) started_s: f64,
}

impl<T: Send + 'static> Job<T> {
    pub(crate) fn spawn(ctx: &egui::Context, work: impl FnOnce() -> T + Send + 'static) -> Self {
        let slot: Slot<T> = Arc::new(Mutex::new(None));
        let started_s = ctx.input(|i| i.time);
        let out = Arc::clone(&slot);
        let ctx = ctx.clone();
        platform::spawn(move || {
            let value = work();
            if let Ok(mut s) = out.lock() {
                *s = Some(value);
            }
            ctx.request_repaint();
        });
        Self { slot, started_s }
    }

    pub(crate) fn take(&self) -> Option<T> {
        self.slot.lock().ok().and_then(|mut s| s.take())
    }
}

/// The algorithms and rates of the rate-distortion plot.
pub(crate) const SWEEP_ALGORITHMS: [Algorithm; 6] = [
    Algorithm::Cluster3,
    Algorithm::Cluster4,
    Algorithm::Window,
    Algorithm::Uniform,
    Algorithm::Simplify,
    Algorithm::Optimal,
];
pub(crate) const SWEEP_RATES: [f64; 4] = [0.02, 0.05, 0.1, 0.2];

/// Where one point of a sliced sweep stands.
pub(crate) enum PointStage {
    Search(Box<CountSearch>),
    Table(Recovery, extract::CostsBuilder),
    Direct,
}

/// The sweep one small step at a time: a clustering's θ search one run
/// after another, the optimum's table a few rows at a time, so the page
/// stays live while every point is computed.
pub(crate) struct SlicedSweep {
    /// Requests still to run, the next last.
    pub(crate) todo: Vec<Request>,
    pub(crate) current: Option<(Request, PointStage)>,
    pub(crate) out: Vec<SweepPoint>,
    pub(crate) total: usize,
}

impl SlicedSweep {
    pub(crate) fn new(base: &Request) -> Self {
        let mut todo = Vec::new();
        for algorithm in SWEEP_ALGORITHMS {
            for rate in SWEEP_RATES {
                todo.push(Request {
                    algorithm,
                    target: Target::Rate(rate),
                    ..base.clone()
                });
            }
        }
        todo.reverse();
        let total = todo.len();
        Self {
            todo,
            current: None,
            out: Vec::new(),
            total,
        }
    }

    pub(crate) fn progress(&self) -> f32 {
        (self.total - self.todo.len() - usize::from(self.current.is_some())) as f32
            / self.total.max(1) as f32
    }

    /// Works for about `budget_ms`; returns whether every point is done.
    pub(crate) fn advance(&mut self, doc: &Doc, budget_ms: f64) -> bool {
        let start = platform::now_ms();
        let poses = &doc.poses;
        loop {
            if self.current.is_none() {
                let Some(request) = self.todo.pop() else {
                    return true;
                };
                let stage = if let Some(search) = pipeline::search_for(poses, &request) {
                    PointStage::Search(Box::new(search))
                } else if let Some(need) = pipeline::table_need(&request, poses)
                    && !doc.tables.lock().is_ok_and(|c| c.fits(&request, &need))
                {
                    PointStage::Table(need.recovery, need.builder(poses))
                } else {
                    PointStage::Direct
                };
                self.current = Some((request, stage));
            }
            let Some((request, mut stage)) = self.current.take() else {
                continue;
            };
            let outcome = match &mut stage {
                PointStage::Search(search) => {
                    if search.step(poses) {
                        let PointStage::Search(search) = stage else {
                            unreachable!("matched above")
                        };
                        let (knob, selection) = search.finish(poses);
                        let theta = request.algorithm.is_clustering().then_some(knob);
                        Some(Ok(pipeline::finish(
                            poses,
                            &doc.motion,
                            &request,
                            selection,
                            theta,
                        )))
                    } else {
                        self.current = Some((request.clone(), stage));
                        None
                    }
                }
                PointStage::Table(recovery, builder) => {
                    if builder.advance(poses, 4) {
                        let recovery = *recovery;
                        let PointStage::Table(_, builder) = stage else {
                            unreachable!("matched above")
                        };
                        if let (Some(table), Ok(mut cache)) = (builder.finish(), doc.tables.lock())
                        {
                            cache.insert(&request, pipeline::CachedTable::new(recovery, table));
                        }
                        self.current = Some((request.clone(), PointStage::Direct));
                    } else {
                        self.current = Some((request.clone(), stage));
                    }
                    None
                }
                PointStage::Direct => Some(match doc.tables.lock() {
                    Ok(mut cache) => {
                        pipeline::run_cached(poses, &doc.motion, &request, cache.slot(&request))
                    }
                    Err(_) => pipeline::run(poses, &doc.motion, &request),
                }),
            };
            if let Some(Ok(o)) = outcome {
                self.out.push(sweep_point(request.algorithm, &o));
            }
            if platform::now_ms() - start > budget_ms {
                return self.todo.is_empty() && self.current.is_none();
            }
        }
    }
}

pub(crate) fn sweep_point(algorithm: Algorithm, o: &Outcome) -> SweepPoint {
    let m = &o.measures;
    SweepPoint {
        algorithm,
        rate: m.keyframe_rate,
        anchors_rate: (m.keyframes + m.reference_frames) as f64 / m.frames.max(1) as f64,
        mean_error_mm: m.mean_error_mm,
        max_error_mm: m.max_error_mm,
    }
}

/// Where a clustering's search for its rate stands.
pub(crate) enum SearchState {
    NotNeeded,
    Running,
    Done(f64, extract::Selection),
}

/// A finished computation: what was asked, in which mode, what came of it
/// and how long it took (ms).
pub(crate) type Finished = (Request, Mode, Result<Outcome, String>, f64);

/// The least time long work gets per frame.
pub(crate) const SLICE_MS: f64 = 20.0;
/// The most: the page still answers about four times a second.
pub(crate) const SLICE_MAX_MS: f64 = 250.0;

impl MokeyApp {
    /// Starts (or, when synchronous, runs) a computation if the settings
    /// ask for something other than what is shown or running.
    pub(crate) fn schedule(&mut self, ctx: &egui::Context) {
        let Some(doc) = &self.doc else { return };
        // The mode is part of the document: rebuild it when switched.
        let want_mode = self.settings.mode_for(&doc.loaded);
        if want_mode != doc.mode
            && let Some(doc) = self.doc.take()
        {
            let name = doc.name.clone();
            match Doc::from_loaded(name, doc.loaded, &self.settings) {
                Ok(d) => self.doc = Some(d),
                Err(e) => self.error = Some(e),
            }
            self.computed = None;
            self.sweep.clear();
        }
        let request = self.settings.request();
        if let Some(job) = &self.job {
            if let Some(finished) = job.take() {
                self.job = None;
                self.accept(finished);
            } else {
                return; // Still running; the newest settings go next.
            }
        }
        let Some(doc) = &self.doc else { return };
        let current = self
            .computed
            .as_ref()
            .is_some_and(|c| c.request == request && c.mode == doc.mode);
        if current {
            return;
        }
        if !self.precompute_optimal(ctx, &request) {
            return; // The table is on its way; the pipeline runs after it.
        }
        let selected = match self.step_search(ctx, &request) {
            SearchState::Running => return,
            SearchState::NotNeeded => None,
            SearchState::Done(knob, selection) => {
                Some((request.algorithm.is_clustering().then_some(knob), selection))
            }
        };
        let Some((selected, refined)) = self.step_refine(ctx, &request, selected) else {
            return; // Refining; the rest follows.
        };
        let Some(doc) = &self.doc else { return };
        let poses = Arc::clone(&doc.poses);
        let motion = Arc::clone(&doc.motion);
        let cache = Arc::clone(&doc.tables);
        let mode = doc.mode;
        let work = move || {
            if let Some((theta, selection)) = selected {
                let t0 = platform::now_ms();
                let outcome =
                    pipeline::finish_with(&poses, &motion, &request, selection, theta, refined);
                return (request, mode, Ok(outcome), platform::now_ms() - t0);
            }
            let t0 = platform::now_ms();
            let result = match cache.lock() {
                Ok(mut cache) => {
                    pipeline::run_cached(&poses, &motion, &request, cache.slot(&request))
                }
                Err(_) => pipeline::run(&poses, &motion, &request),
            }
            .map_err(|e| e.to_string());
            (request, mode, result, platform::now_ms() - t0)
        };
        if self.synchronous {
            self.accept(work());
        } else {
            self.job = Some(Job::spawn(ctx, work));
        }
    }

    /// For the optimum and the near-optimum: makes sure the document's segment-cost table serves
    /// `request`, computing it in slices of about 20 ms per frame, so the
    /// page never freezes and a progress bar can show. Returns whether the
    /// table is ready (or not needed).
    pub(crate) fn precompute_optimal(&mut self, ctx: &egui::Context, request: &Request) -> bool {
        let Some(doc) = &self.doc else { return true };
        let Some(need) = pipeline::table_need(request, &doc.poses) else {
            self.precompute = None;
            return true;
        };
        let fits = doc
            .tables
            .lock()
            .map(|c| c.fits(request, &need))
            .unwrap_or(false);
        if fits {
            self.precompute = None;
            return true;
        }
        let poses = Arc::clone(&doc.poses);
        let stale = self
            .precompute
            .as_ref()
            .is_none_or(|(building, _)| !building.serves(&need));
        if stale {
            self.precompute = Some((need, need.builder(&poses)));
        }
        let Some((_, builder)) = self.precompute.as_mut() else {
            return true;
        };
        let start = platform::now_ms();
        let rows = if self.sliced { 4 } else { usize::MAX };
        while !builder.advance(&poses, rows) && platform::now_ms() - start < self.slice_ms {}
        if !builder.is_done() {
            ctx.request_repaint();
            return false;
        }
        if let Some((need, builder)) = self.precompute.take()
            && let Some(table) = builder.finish()
            && let Ok(mut cache) = doc.tables.lock()
        {
            cache.insert(request, pipeline::CachedTable::new(need.recovery, table));
        }
        true
    }

    /// For a clustering or the window aimed at a rate: the search for the
    /// θ (or tolerance) that gives it, one run after another for about
    /// 20 ms per frame, so a long take never freezes the page.
    pub(crate) fn step_search(&mut self, ctx: &egui::Context, request: &Request) -> SearchState {
        let Some(doc) = &self.doc else {
            return SearchState::NotNeeded;
        };
        if !self.sliced {
            return SearchState::NotNeeded;
        }
        let poses = Arc::clone(&doc.poses);
        if self.search.as_ref().is_none_or(|(r, _)| r != request) {
            self.search = pipeline::search_for(&poses, request).map(|s| (request.clone(), s));
        }
        let Some((_, search)) = self.search.as_mut() else {
            return SearchState::NotNeeded;
        };
        let start = platform::now_ms();
        while !search.step(&poses) {
            if platform::now_ms() - start > self.slice_ms {
                ctx.request_repaint();
                return SearchState::Running;
            }
        }
        match self.search.take() {
            Some((_, search)) => {
                let (knob, selection) = search.finish(&poses);
                SearchState::Done(knob, selection)
            }
            None => SearchState::NotNeeded,
        }
    }

    /// Refinement, when asked, a few key frames per frame for about 20 ms
    /// (sliced mode). `None` while it runs; else the selection to finish
    /// (if any) and whether it is already refined.
    #[expect(clippy::type_complexity, reason = "a selection with its θ, or none")]
    pub(crate) fn step_refine(
        &mut self,
        ctx: &egui::Context,
        request: &Request,
        selected: Option<(Option<f64>, extract::Selection)>,
    ) -> Option<(Option<(Option<f64>, extract::Selection)>, bool)> {
        let Some(doc) = &self.doc else {
            return Some((selected, false));
        };
        if !self.sliced || !request.refine || request.algorithm == Algorithm::Optimal {
            self.refining = None;
            return Some((selected, false));
        }
        let poses = Arc::clone(&doc.poses);
        if self.refining.as_ref().is_none_or(|(r, _, _)| r != request) {
            let (theta, selection) = match selected {
                Some(s) => s,
                None => {
                    let mut cache = None;
                    match pipeline::select(&poses, request, &mut cache) {
                        Ok((s, theta)) => (theta, s),
                        // The usual path reports the error.
                        Err(_) => return Some((None, false)),
                    }
                }
            };
            let refiner = mokey_core::refine::Refiner::new(&poses, request.recovery, &selection);
            self.refining = Some((request.clone(), theta, refiner));
        }
        let Some((_, _, refiner)) = self.refining.as_mut() else {
            return Some((None, false));
        };
        let start = platform::now_ms();
        while !refiner.step(&poses, 1) {
            if platform::now_ms() - start > self.slice_ms {
                ctx.request_repaint();
                return None;
            }
        }
        let (_, theta, refiner) = self.refining.take()?;
        Some((Some((theta, refiner.finish())), true))
    }

    /// Shows a finished computation (or its error).
    pub(crate) fn accept(&mut self, (request, mode, result, elapsed_ms): Finished) {
        match result {
            Ok(outcome) => {
                let red_mm = outcome.measures.worst.map_or(1.0, |w| w.error_mm.max(1.0));
                self.computed = Some(Computed {
                    request,
                    mode,
                    outcome,
                    elapsed_ms,
                    red_mm,
                });
            }
            Err(e) => self.error = Some(e),
        }
    }

    /// The rate-distortion sweep for the current recovery and mode.
    pub(crate) fn start_sweep(&mut self, ctx: &egui::Context) {
        let Some(doc) = &self.doc else { return };
        let poses = Arc::clone(&doc.poses);
        let motion = Arc::clone(&doc.motion);
        let base = self.settings.request();
        let cache = Arc::clone(&doc.tables);
        if self.synchronous && self.sliced {
            self.sliced_sweep = Some(SlicedSweep::new(&base));
            ctx.request_repaint();
            return;
        }
        let work = move || sweep(&poses, &motion, &base, &cache);
        if self.synchronous {
            self.sweep = work();
        } else {
            self.sweep_job = Some(Job::spawn(ctx, work));
        }
    }
}

/// Mean and max error against key-frame rate for every algorithm.
/// The rate-distortion points; the optimum's table is the document's, built
/// once at the lowest rate (the longest bound) and reused for the others.
pub(crate) fn sweep(
    poses: &Poses,
    motion: &Motion,
    base: &Request,
    cache: &Mutex<pipeline::Tables>,
) -> Vec<SweepPoint> {
    let mut out = Vec::new();
    for algorithm in SWEEP_ALGORITHMS {
        for rate in SWEEP_RATES {
            let request = Request {
                algorithm,
                target: Target::Rate(rate),
                ..base.clone()
            };
            let result = match cache.lock() {
                Ok(mut c) => pipeline::run_cached(poses, motion, &request, c.slot(&request)),
                Err(_) => pipeline::run(poses, motion, &request),
            };
            if let Ok(o) = result {
                out.push(sweep_point(algorithm, &o));
            }
        }
    }
    out
}

impl MokeyApp {
    /// The time long work may take this frame: at least [`SLICE_MS`]; while
    /// work goes on from frame to frame, as long as the rest of the last
    /// frame took (drawing, the browser), up to [`SLICE_MAX_MS`]. Where
    /// drawing is slow (a software GPU) the work still gets about half the
    /// time instead of a sliver of it.
    pub(crate) fn plan_slice(&mut self) {
        let now = platform::now_ms();
        self.slice_ms = match self.last_end {
            Some((end, true)) => (now - end).clamp(SLICE_MS, SLICE_MAX_MS),
            _ => SLICE_MS,
        };
    }
}
