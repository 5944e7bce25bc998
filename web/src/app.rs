//! The app: one eframe program for the desktop and the browser. Load a
//! capture (drop, Open, or a bundled example), watch the original and the
//! recovered skeletons, turn the knobs; every change recomputes (off the UI
//! thread on the desktop) and redraws.

use std::sync::{Arc, Mutex};

use eframe::egui::{self, Color32, RichText};
use glam::{DVec3, Vec3};
use mokey_core::extract::{self, Algorithm, CentreUpdate, FrameKind, Params};
use mokey_core::pipeline::{self, Outcome, Request, Target};
use mokey_core::pose::Poses;
use mokey_core::recover::Recovery;
use mokey_core::search::CountSearch;
use mokey_core::{LoadOptions, Loaded, Mode, Motion};

use crate::examples::EXAMPLES;
use crate::platform;
use crate::render::{Renderer, Scene, SceneCallback};
use crate::view::{self, Camera, UpAxis};

/// The knobs, and how the view is shown: kept between visits.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct Settings {
    /// An algorithm name (`cluster1` ... `optimal`).
    pub algorithm: String,
    /// Clusterings: aim at θ instead of a rate.
    pub by_threshold: bool,
    pub threshold_deg: f64,
    pub rate: f64,
    pub fixed_eta: bool,
    pub eta: f64,
    pub curvature_weight: f64,
    pub torsion_weight: f64,
    pub level_weights: Vec<f64>,
    pub smoothing: bool,
    pub smoothing_hz: f64,
    pub slerp: bool,
    /// Move the key frames while the error falls (not for the optimum).
    pub refine: bool,
    /// Rotation formats: the skeletal mode (else markers).
    pub skeletal: bool,
    pub side_by_side: bool,
    /// `None`: detected from the motion.
    pub up: Option<UpAxis>,
    pub speed: f64,
    pub looping: bool,
    pub follow_root: bool,
    /// The exported recovered motion holds every sample, the source's
    /// gaps filled (else a sample only where the source had one).
    pub export_fill_gaps: bool,
}

impl Default for Settings {
    fn default() -> Self {
        let p = Params::default();
        Self {
            algorithm: pipeline::DEFAULT_ALGORITHM.as_str().to_owned(),
            by_threshold: false,
            threshold_deg: p.threshold_deg,
            rate: 0.05,
            fixed_eta: false,
            eta: 0.1,
            curvature_weight: p.curvature_weight,
            torsion_weight: p.torsion_weight,
            level_weights: Vec::new(),
            smoothing: p.smoothing_hz.is_some(),
            smoothing_hz: p.smoothing_hz.unwrap_or(2.0),
            slerp: false,
            refine: false,
            skeletal: true,
            side_by_side: false,
            up: None,
            speed: 1.0,
            looping: true,
            follow_root: false,
            export_fill_gaps: false,
        }
    }
}

impl Settings {
    #[must_use]
    pub fn algorithm(&self) -> Algorithm {
        Algorithm::from_name(&self.algorithm).unwrap_or(pipeline::DEFAULT_ALGORITHM)
    }

    #[must_use]
    pub fn recovery(&self) -> Recovery {
        if self.slerp {
            Recovery::Slerp
        } else {
            Recovery::Linear
        }
    }

    /// The mode these settings give a file: skeletal when asked and the
    /// file has rotations.
    #[must_use]
    pub fn mode_for(&self, loaded: &Loaded) -> Mode {
        if loaded.figure.is_some() && self.skeletal {
            Mode::Skeletal
        } else {
            Mode::Markers
        }
    }

    /// The request these settings make.
    #[must_use]
    pub fn request(&self) -> Request {
        let algorithm = self.algorithm();
        let target = if self.by_threshold && algorithm.is_clustering() {
            Target::Threshold(self.threshold_deg)
        } else {
            Target::Rate(self.rate)
        };
        let params = Params {
            threshold_deg: self.threshold_deg,
            curvature_weight: self.curvature_weight,
            torsion_weight: self.torsion_weight,
            centre: if self.fixed_eta {
                CentreUpdate::LearningRate(self.eta)
            } else {
                CentreUpdate::Mean
            },
            level_weights: self.level_weights.clone(),
            smoothing_hz: self.smoothing.then_some(self.smoothing_hz),
            ..Params::default()
        };
        Request {
            algorithm,
            target,
            params,
            recovery: self.recovery(),
            refine: self.refine && algorithm != Algorithm::Optimal,
        }
    }
}

/// A loaded file and what is derived from it once.
pub struct Doc {
    pub name: String,
    pub loaded: Loaded,
    pub motion: Arc<Motion>,
    pub poses: Arc<Poses>,
    pub mode: Mode,
    /// The root's curvature and torsion per frame, for the low-pass
    /// cut-off in `geometry_hz` (what Cluster 4 uses with it).
    pub kappa: Vec<f64>,
    pub tau: Vec<f64>,
    geometry_hz: Option<f64>,
    pub detected_up: UpAxis,
    pub lo: Vec3,
    pub hi: Vec3,
    pub depth: usize,
    pub mode_warnings: Vec<String>,
    /// The optimum's segment-cost table, kept while the knobs move.
    optimal_cache: Arc<Mutex<pipeline::Tables>>,
}

impl std::fmt::Debug for Doc {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Doc")
            .field("name", &self.name)
            .finish_non_exhaustive()
    }
}

impl Doc {
    /// Reads a file; the reader's error, naming the file and the place, if
    /// it is not one Mokey can read.
    ///
    /// # Errors
    /// The file does not load.
    pub fn load(name: &str, bytes: &[u8], settings: &Settings) -> Result<Self, String> {
        let loaded = mokey_core::load(name, bytes, None, &LoadOptions::default())
            .map_err(|e| format!("{name}: {e}"))?;
        if loaded.motion.frame_count() == 0 {
            return Err(format!("{name}: the file has no frames"));
        }
        Self::from_loaded(name.to_owned(), loaded, settings)
    }

    fn from_loaded(name: String, loaded: Loaded, settings: &Settings) -> Result<Self, String> {
        let mode = if loaded.figure.is_some() && settings.skeletal {
            Mode::Skeletal
        } else {
            Mode::Markers
        };
        let (poses, mode, warnings) = loaded
            .poses(Some(mode))
            .map_err(|e| format!("{name}: {e}"))?;
        let motion = &loaded.motion;
        let nodes = motion.marker_count();
        let frames = motion.frame_count();
        let detected_up = UpAxis::detect(motion.positions(), nodes, frames);
        let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        for p in motion.positions().iter().filter(|p| p.is_finite()) {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
        let params = settings.request().params;
        let (kappa, tau) = extract::root_geometry(&poses, &params);
        let s = poses.skeleton();
        let depth = (0..s.len()).map(|i| s.depth(i)).max().unwrap_or(0);
        Ok(Self {
            name,
            motion: Arc::new(loaded.motion.clone()),
            poses: Arc::new(poses),
            mode,
            kappa,
            tau,
            geometry_hz: params.smoothing_hz,
            detected_up,
            lo: lo.as_vec3(),
            hi: hi.as_vec3(),
            depth,
            mode_warnings: warnings.iter().map(ToString::to_string).collect(),
            optimal_cache: Arc::new(Mutex::new(pipeline::Tables::default())),
            loaded,
        })
    }

    /// The scene's up axis: the user's, else the detected one.
    #[must_use]
    pub fn up(&self, settings: &Settings) -> UpAxis {
        settings.up.unwrap_or(self.detected_up)
    }

    /// File units per metre (1000 for mm).
    fn units_per_metre(&self) -> f64 {
        1.0 / self.poses.metres_per_unit()
    }
}

/// A result of the pipeline, with what it was asked and what it cost.
#[derive(Debug)]
pub struct Computed {
    pub request: Request,
    pub mode: Mode,
    pub outcome: Outcome,
    pub elapsed_ms: f64,
    /// The largest single-marker error (mm): red on the tint scale.
    pub red_mm: f64,
}

/// One point of the rate-distortion plot.
#[derive(Clone, Debug)]
pub struct SweepPoint {
    pub algorithm: Algorithm,
    pub rate: f64,
    pub anchors_rate: f64,
    pub mean_error_mm: f64,
    pub max_error_mm: f64,
}

type Slot<T> = Arc<Mutex<Option<T>>>;

/// Work that runs off the UI thread on the desktop (and in place on the
/// web, where there are no threads).
struct Job<T> {
    slot: Slot<T>,
    started_s: f64,
}

impl<T: Send + 'static> Job<T> {
    fn spawn(ctx: &egui::Context, work: impl FnOnce() -> T + Send + 'static) -> Self {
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

    fn take(&self) -> Option<T> {
        self.slot.lock().ok().and_then(|mut s| s.take())
    }
}

/// The algorithms and rates of the rate-distortion plot.
const SWEEP_ALGORITHMS: [Algorithm; 6] = [
    Algorithm::Cluster3,
    Algorithm::Cluster4,
    Algorithm::Window,
    Algorithm::Uniform,
    Algorithm::Simplify,
    Algorithm::Optimal,
];
const SWEEP_RATES: [f64; 4] = [0.02, 0.05, 0.1, 0.2];

/// Where one point of a sliced sweep stands.
enum PointStage {
    Search(Box<CountSearch>),
    Table(Recovery, extract::CostsBuilder),
    Direct,
}

/// The sweep one small step at a time: a clustering's θ search one run
/// after another, the optimum's table a few rows at a time, so the page
/// stays live while every point is computed.
struct SlicedSweep {
    /// Requests still to run, the next last.
    todo: Vec<Request>,
    current: Option<(Request, PointStage)>,
    out: Vec<SweepPoint>,
    total: usize,
}

impl SlicedSweep {
    fn new(base: &Request) -> Self {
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

    fn progress(&self) -> f32 {
        (self.total - self.todo.len() - usize::from(self.current.is_some())) as f32
            / self.total.max(1) as f32
    }

    /// Works for about `budget_ms`; returns whether every point is done.
    fn advance(&mut self, doc: &Doc, budget_ms: f64) -> bool {
        let start = platform::now_ms();
        let poses = &doc.poses;
        loop {
            if self.current.is_none() {
                let Some(request) = self.todo.pop() else {
                    return true;
                };
                let stage = if let Some(search) = pipeline::search_for(poses, &request) {
                    PointStage::Search(Box::new(search))
                } else if let Some(need) = pipeline::optimal_needs(&request, poses)
                    && !doc
                        .optimal_cache
                        .lock()
                        .is_ok_and(|c| c.fits(&request, &need))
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
                        if let (Some(table), Ok(mut cache)) =
                            (builder.finish(), doc.optimal_cache.lock())
                        {
                            cache.insert(&request, pipeline::OptimalCache::new(recovery, table));
                        }
                        self.current = Some((request.clone(), PointStage::Direct));
                    } else {
                        self.current = Some((request.clone(), stage));
                    }
                    None
                }
                PointStage::Direct => Some(match doc.optimal_cache.lock() {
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

fn sweep_point(algorithm: Algorithm, o: &Outcome) -> SweepPoint {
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
enum SearchState {
    NotNeeded,
    Running,
    Done(f64, extract::Selection),
}

/// A finished computation: what was asked, in which mode, what came of it
/// and how long it took (ms).
type Finished = (Request, Mode, Result<Outcome, String>, f64);

/// Files on their way in (read asynchronously on the web, or picked).
type Inbox = Arc<Mutex<Vec<(String, Result<Vec<u8>, String>)>>>;

/// The app.
pub struct MokeyApp {
    pub settings: Settings,
    pub doc: Option<Doc>,
    pub computed: Option<Computed>,
    job: Option<Job<Finished>>,
    /// The optimum's segment-cost table, being computed a few rows per
    /// frame (with a progress bar), and for which recovery.
    precompute: Option<(pipeline::TableNeed, extract::CostsBuilder)>,
    /// A clustering's θ search (or the window's) for the rate asked, one
    /// run at a time across frames, for this request.
    search: Option<(Request, CountSearch)>,
    /// Refinement of a selection, a few key frames per frame, with the θ
    /// the selection came with.
    refining: Option<(Request, Option<f64>, mokey_core::refine::Refiner)>,
    sweep_job: Option<Job<Vec<SweepPoint>>>,
    /// The sweep spread over frames (the web, where there are no threads).
    sliced_sweep: Option<SlicedSweep>,
    pub sweep: Vec<SweepPoint>,
    /// The last load error, shown until the next load.
    pub error: Option<String>,
    pub frame: f64,
    pub playing: bool,
    camera: Camera,
    has_gpu: bool,
    inbox: Inbox,
    title: String,
    /// Compute jobs finish before the next frame (tests, and the web).
    pub synchronous: bool,
    /// The optimum's table is computed in slices across frames (the app);
    /// else at once (tests).
    pub sliced: bool,
    /// How long the long work may run in this frame ([`Self::plan_slice`]).
    slice_ms: f64,
    /// When the last frame's `ui` ended, and whether long work was under
    /// way then.
    last_end: Option<(f64, bool)>,
}

/// The least time long work gets per frame.
const SLICE_MS: f64 = 20.0;
/// The most: the page still answers about four times a second.
const SLICE_MAX_MS: f64 = 250.0;

impl std::fmt::Debug for MokeyApp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MokeyApp")
            .field("doc", &self.doc)
            .field("settings", &self.settings)
            .finish_non_exhaustive()
    }
}

impl MokeyApp {
    /// The app for eframe: settings from the last visit, the GPU renderer if
    /// there is a wgpu render state, and the first example loaded.
    #[must_use]
    pub fn new(cc: &eframe::CreationContext<'_>) -> Self {
        let settings: Settings = cc
            .storage
            .and_then(|s| eframe::get_value(s, eframe::APP_KEY))
            .unwrap_or_default();
        let has_gpu = if let Some(state) = cc.wgpu_render_state.as_ref() {
            let renderer = Renderer::new(state);
            state.renderer.write().callback_resources.insert(renderer);
            true
        } else {
            false
        };
        let mut app = Self::with_settings(settings, has_gpu);
        app.synchronous = cfg!(target_arch = "wasm32");
        app.sliced = true;
        app.open_example(0, &cc.egui_ctx);
        app.playing = true;
        app
    }

    /// An app with no file yet (for tests and `new`).
    #[must_use]
    pub fn with_settings(settings: Settings, has_gpu: bool) -> Self {
        Self {
            settings,
            doc: None,
            computed: None,
            job: None,
            precompute: None,
            search: None,
            refining: None,
            sweep_job: None,
            sliced_sweep: None,
            sweep: Vec::new(),
            error: None,
            frame: 0.0,
            playing: false,
            camera: Camera::default(),
            has_gpu,
            inbox: Arc::new(Mutex::new(Vec::new())),
            title: String::new(),
            synchronous: true,
            sliced: false,
            slice_ms: SLICE_MS,
            last_end: None,
        }
    }

    /// Opens bundled example `k` (embedded on the desktop, fetched beside
    /// the page on the web).
    pub fn open_example(&mut self, k: usize, ctx: &egui::Context) {
        let Some(ex) = EXAMPLES.get(k) else { return };
        #[cfg(not(target_arch = "wasm32"))]
        {
            let _ = ctx;
            self.open_bytes(ex.file_name, ex.bytes());
        }
        #[cfg(target_arch = "wasm32")]
        platform::fetch(
            &format!("examples/{}", ex.file_name),
            ex.file_name.to_owned(),
            Arc::clone(&self.inbox),
            ctx.clone(),
        );
    }

    /// Loads a file's bytes; on an error the message is shown and the
    /// motion already loaded stays.
    pub fn open_bytes(&mut self, name: &str, bytes: &[u8]) {
        match Doc::load(name, bytes, &self.settings) {
            Ok(doc) => {
                self.camera = Camera::default();
                self.camera.frame(doc.lo, doc.hi);
                self.camera.pitch = 0.2;
                self.playing = true;
                self.doc = Some(doc);
                self.computed = None;
                self.job = None;
                self.precompute = None;
                self.search = None;
                self.refining = None;
                self.sweep.clear();
                self.sweep_job = None;
                self.sliced_sweep = None;
                self.error = None;
                self.frame = 0.0;
                platform::log(&format!("mokey: loaded {name}"));
            }
            Err(e) => {
                platform::log(&format!("mokey: error: {e}"));
                self.error = Some(e);
            }
        }
    }

    /// The status line the page title and the console carry (what the
    /// browser test reads).
    #[must_use]
    pub fn status(&self) -> String {
        match (&self.doc, &self.computed) {
            (Some(d), Some(c)) => format!(
                "Mokey - {}: {} frames, {} key frames, {}",
                d.name,
                d.poses.frame_count(),
                c.outcome.measures.keyframes,
                c.outcome.measures.mean_error().map_or_else(
                    || "no error measured".to_owned(),
                    |e| format!("mean error {e:.2} mm")
                )
            ),
            (Some(d), None) => format!(
                "Mokey - {}: {} frames, computing",
                d.name,
                d.poses.frame_count()
            ),
            _ => "Mokey".to_owned(),
        }
    }

    /// Starts (or, when synchronous, runs) a computation if the settings
    /// ask for something other than what is shown or running.
    fn schedule(&mut self, ctx: &egui::Context) {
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
        let cache = Arc::clone(&doc.optimal_cache);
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
    fn precompute_optimal(&mut self, ctx: &egui::Context, request: &Request) -> bool {
        let Some(doc) = &self.doc else { return true };
        let Some(need) = pipeline::optimal_needs(request, &doc.poses) else {
            self.precompute = None;
            return true;
        };
        let fits = doc
            .optimal_cache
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
            && let Ok(mut cache) = doc.optimal_cache.lock()
        {
            cache.insert(request, pipeline::OptimalCache::new(need.recovery, table));
        }
        true
    }

    /// For a clustering or the window aimed at a rate: the search for the
    /// θ (or tolerance) that gives it, one run after another for about
    /// 20 ms per frame, so a long take never freezes the page.
    fn step_search(&mut self, ctx: &egui::Context, request: &Request) -> SearchState {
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
    fn step_refine(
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
    fn accept(&mut self, (request, mode, result, elapsed_ms): Finished) {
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
    fn start_sweep(&mut self, ctx: &egui::Context) {
        let Some(doc) = &self.doc else { return };
        let poses = Arc::clone(&doc.poses);
        let motion = Arc::clone(&doc.motion);
        let base = self.settings.request();
        let cache = Arc::clone(&doc.optimal_cache);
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

    fn take_inbox(&mut self) {
        let incoming: Vec<_> = self
            .inbox
            .lock()
            .map(|mut v| std::mem::take(&mut *v))
            .unwrap_or_default();
        for (name, bytes) in incoming {
            match bytes {
                Ok(b) => self.open_bytes(&name, &b),
                Err(e) => self.error = Some(format!("{name}: cannot read: {e}")),
            }
        }
    }

    fn take_dropped(&mut self, ctx: &egui::Context) {
        let dropped = ctx.input(|i| i.raw.dropped_files.clone());
        for file in dropped {
            let name = file.path().file_name().map_or_else(
                || "dropped file".to_owned(),
                |n| n.to_string_lossy().into_owned(),
            );
            platform::read_dropped(file, name, Arc::clone(&self.inbox), ctx.clone());
        }
    }

    fn frame_count(&self) -> usize {
        self.doc.as_ref().map_or(0, |d| d.poses.frame_count())
    }

    fn current_frame(&self) -> usize {
        let n = self.frame_count();
        if n == 0 {
            0
        } else {
            (self.frame.max(0.0) as usize).min(n - 1)
        }
    }

    fn playback(&mut self, ctx: &egui::Context) {
        let n = self.frame_count();
        if n == 0 {
            return;
        }
        let (dt, keys) = ctx.input(|i| {
            (
                f64::from(i.stable_dt).min(0.1),
                (
                    i.key_pressed(egui::Key::Space),
                    i.key_pressed(egui::Key::ArrowRight),
                    i.key_pressed(egui::Key::ArrowLeft),
                    i.key_pressed(egui::Key::Home),
                    i.key_pressed(egui::Key::End),
                ),
            )
        });
        let typing = ctx.egui_wants_keyboard_input();
        if !typing {
            if keys.0 {
                self.playing = !self.playing;
            }
            if keys.1 {
                self.playing = false;
                self.frame = (self.current_frame() + 1).min(n - 1) as f64;
            }
            if keys.2 {
                self.playing = false;
                self.frame = self.current_frame().saturating_sub(1) as f64;
            }
            if keys.3 {
                self.frame = 0.0;
            }
            if keys.4 {
                self.frame = (n - 1) as f64;
            }
        }
        if self.playing {
            let rate = self.doc.as_ref().map_or(60.0, |d| d.poses.rate_hz());
            self.frame += dt * rate * self.settings.speed;
            if self.frame > (n - 1) as f64 {
                if self.settings.looping {
                    self.frame = 0.0;
                } else {
                    self.frame = (n - 1) as f64;
                    self.playing = false;
                }
            }
            ctx.request_repaint();
        }
    }

    fn update_title(&mut self, ctx: &egui::Context) {
        let status = self.status();
        if status != self.title {
            self.title.clone_from(&status);
            platform::set_title(ctx, &status);
        }
    }
}

/// Mean and max error against key-frame rate for every algorithm.
/// The rate-distortion points; the optimum's table is the document's, built
/// once at the lowest rate (the longest bound) and reused for the others.
fn sweep(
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

const ALGORITHMS: [Algorithm; 9] = [
    Algorithm::NearOptimal,
    Algorithm::Cluster1,
    Algorithm::Cluster2,
    Algorithm::Cluster3,
    Algorithm::Cluster4,
    Algorithm::Window,
    Algorithm::Uniform,
    Algorithm::Simplify,
    Algorithm::Optimal,
];

fn algorithm_label(a: Algorithm) -> &'static str {
    match a {
        Algorithm::Cluster1 => "Cluster 1 (thesis, plain)",
        Algorithm::Cluster2 => "Cluster 2 (thesis, merge)",
        Algorithm::Cluster3 => "Cluster 3 (thesis' traditional)",
        Algorithm::Cluster4 => "Cluster 4 (thesis, κ and τ)",
        Algorithm::Uniform => "Uniform",
        Algorithm::Simplify => "Simplify (largest error first)",
        Algorithm::Optimal => "Optimal (least total error)",
        Algorithm::NearOptimal => "Near-optimal (default)",
        Algorithm::Window => "Window (single pass on the error)",
    }
}

/// What each algorithm does, in a sentence, for its tooltip.
fn algorithm_hint(a: Algorithm) -> &'static str {
    match a {
        Algorithm::Cluster1 => {
            "The thesis' Cluster 1: a frame joins the nearest cluster within the threshold, else opens a key frame."
        }
        Algorithm::Cluster2 => {
            "The thesis' Cluster 2: a frame joins the latest cluster when that is the nearest within the threshold, else it is a key frame."
        }
        Algorithm::Cluster3 => {
            "The thesis' traditional clustering: frames near an earlier cluster become reference frames."
        }
        Algorithm::Cluster4 => {
            "The thesis' method: Cluster 3, with the root path's curvature and torsion added to the distance to the latest cluster so that corners stay key frames."
        }
        Algorithm::Uniform => "Every n-th frame: the baseline any method must beat.",
        Algorithm::Simplify => {
            "Starts from the ends and adds the frame with the largest recovery error, one at a time."
        }
        Algorithm::Optimal => {
            "The least total recovery error possible at this count (dynamic programming; slow to precompute on long takes)."
        }
        Algorithm::NearOptimal => {
            "The optimum on a grid of frames, then refined frame by frame: within 2 % of the optimum, one precompute per file."
        }
        Algorithm::Window => {
            "One pass: a key frame wherever the recovery error would pass a tolerance."
        }
    }
}

/// Grid steps for the small plots, each dividing the next so that no two
/// labels crowd each other: a labelled step of 1, 2 or 5 × 10ⁿ at least
/// `labelled` times `base` (egui_plot's 8-point minimum spacing, in plot
/// units; it shows a label only where its step is 60 points wide on x and
/// 20 on y), the largest step of 1, 2, 2.5 or 5 × 10ⁿ below it that divides
/// it, and the finest 1, 2 or 5 × 10ⁿ of at least `base` that divides that
/// (or that step itself). egui_plot's own spacer multiplies by 10, so on a
/// plot 150 points high over 0–75 mm its labelled step was 100 and only 0
/// had a label.
fn grid_steps(base: f64, labelled: f64) -> [f64; 3] {
    if !(base.is_finite() && base > 0.0) {
        return [1.0, 2.0, 5.0];
    }
    let divides = |fine: f64, step: f64| {
        let ratio = step / fine;
        (ratio - ratio.round()).abs() < 1e-6
    };
    // The steps m × 10ⁿ of a ladder of mantissas, in increasing order from
    // the decade below x.
    let ladder = |x: f64, mantissas: &'static [f64]| {
        let decade = x.log10().floor() as i32 - 1;
        (decade..decade + 4).flat_map(move |n| mantissas.iter().map(move |m| m * 10f64.powi(n)))
    };
    let at_least = |x: f64| move |step: &f64| *step >= x * (1.0 - 1e-9);
    let target = base * labelled.max(1.0);
    let large = ladder(target, &[1.0, 2.0, 5.0])
        .find(at_least(target))
        .unwrap_or(target);
    let middle = ladder(large, &[1.0, 2.0, 2.5, 5.0])
        .filter(|&step| step < large * (1.0 - 1e-9) && step >= base * (1.0 - 1e-9))
        .rfind(|&step| divides(step, large))
        .unwrap_or(large);
    let fine = ladder(base, &[1.0, 2.0, 5.0])
        .filter(at_least(base))
        .find(|&step| step <= middle && divides(step, middle))
        .unwrap_or(middle);
    [fine, middle, large]
}

/// A grid label with as many decimals as its step needs (2.5 one, 0.25
/// two): egui_plot's own rounds −log₁₀ of the step, which prints 39.5 on a
/// step of 0.5 as "40".
fn grid_label(mark: egui_plot::GridMark, _range: &std::ops::RangeInclusive<f64>) -> String {
    let decimals = (0..12)
        .find(|&d| {
            let scaled = mark.step_size * 10f64.powi(d);
            (scaled - scaled.round()).abs() < 1e-6 * scaled.max(1.0)
        })
        .unwrap_or(12);
    format!("{:.*}", decimals as usize, mark.value)
}

/// One of the small plots under the 3D view: the grid of [`grid_steps`]
/// (labelled steps at least 60 points apart on x and 30 on y, 8 the
/// finest), labels by [`grid_label`], no scrolling.
fn small_plot(id: &str) -> egui_plot::Plot<'static> {
    use egui_plot::uniform_grid_spacer;
    egui_plot::Plot::new(id)
        .x_grid_spacer(uniform_grid_spacer(|input| {
            grid_steps(input.base_step_size, 7.5)
        }))
        .y_grid_spacer(uniform_grid_spacer(|input| {
            grid_steps(input.base_step_size, 3.75)
        }))
        .x_axis_formatter(grid_label)
        .y_axis_formatter(grid_label)
        .allow_scroll(false)
}

fn sweep_colour(a: Algorithm) -> Color32 {
    match a {
        Algorithm::Cluster3 => Color32::from_rgb(200, 120, 60),
        Algorithm::Cluster4 => Color32::from_rgb(220, 70, 70),
        Algorithm::Uniform => Color32::from_rgb(130, 130, 130),
        Algorithm::Simplify => Color32::from_rgb(90, 160, 220),
        Algorithm::Window => Color32::from_rgb(170, 110, 210),
        _ => Color32::from_rgb(80, 190, 110),
    }
}

impl Doc {
    /// Recomputes κ and τ when the low-pass cut-off has changed since they
    /// were computed (a few milliseconds on a long take), so the plot shows
    /// what Cluster 4 uses.
    pub fn follow_geometry(&mut self, settings: &Settings) {
        let params = settings.request().params;
        if params.smoothing_hz != self.geometry_hz {
            (self.kappa, self.tau) = extract::root_geometry(&self.poses, &params);
            self.geometry_hz = params.smoothing_hz;
        }
    }
}

impl eframe::App for MokeyApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        if let Some(doc) = &mut self.doc {
            doc.follow_geometry(&self.settings);
        }
        self.plan_slice();
        self.frame_ui(ui);
        let busy = self.precompute.is_some()
            || self.search.is_some()
            || self.refining.is_some()
            || self.sliced_sweep.is_some();
        self.last_end = Some((platform::now_ms(), busy));
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        eframe::set_value(storage, eframe::APP_KEY, &self.settings);
    }
}

impl MokeyApp {
    /// The time long work may take this frame: at least [`SLICE_MS`]; while
    /// work goes on from frame to frame, as long as the rest of the last
    /// frame took (drawing, the browser), up to [`SLICE_MAX_MS`]. Where
    /// drawing is slow (a software GPU) the work still gets about half the
    /// time instead of a sliver of it.
    fn plan_slice(&mut self) {
        let now = platform::now_ms();
        self.slice_ms = match self.last_end {
            Some((end, true)) => (now - end).clamp(SLICE_MS, SLICE_MAX_MS),
            _ => SLICE_MS,
        };
    }

    fn frame_ui(&mut self, ui: &mut egui::Ui) {
        let ctx = ui.ctx().clone();
        self.take_dropped(&ctx);
        self.take_inbox();
        self.schedule(&ctx);
        if let Some(job) = &self.sweep_job
            && let Some(points) = job.take()
        {
            self.sweep = points;
            self.sweep_job = None;
        }
        if let (Some(run), Some(doc)) = (self.sliced_sweep.as_mut(), self.doc.as_ref()) {
            if run.advance(doc, self.slice_ms) {
                if let Some(run) = self.sliced_sweep.take() {
                    self.sweep = run.out;
                }
            } else {
                ctx.request_repaint();
            }
        }
        self.playback(&ctx);
        self.update_title(&ctx);
        if self.job.is_some() || self.sweep_job.is_some() {
            ctx.request_repaint_after(std::time::Duration::from_millis(50));
        }

        egui::Panel::top("menu").show(ui, |ui| self.menu_bar(ui));
        if let Some(e) = self.error.clone() {
            egui::Panel::top("error").show(ui, |ui| {
                ui.horizontal(|ui| {
                    ui.label(
                        RichText::new(format!("Error: {e}")).color(Color32::from_rgb(230, 90, 80)),
                    );
                    if ui.small_button("dismiss").clicked() {
                        self.error = None;
                    }
                });
            });
        }
        egui::Panel::left("controls")
            .resizable(true)
            .default_size(290.0)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| self.controls(ui));
            });
        egui::Panel::bottom("timeline")
            .resizable(true)
            .default_size(230.0)
            .show(ui, |ui| {
                // Claim the whole panel: egui stores a panel's size from what
                // its content used, so before a file is open (no plots yet)
                // it would shrink to the timeline and stay that small.
                ui.set_min_height(ui.available_height());
                self.timeline(ui);
                self.plots(ui);
            });
        egui::CentralPanel::default().show(ui, |ui| self.view_3d(ui));
    }
}

impl MokeyApp {
    fn menu_bar(&mut self, ui: &mut egui::Ui) {
        ui.horizontal_wrapped(|ui| {
            ui.strong("Mokey");
            if ui.button("Open...").clicked() {
                platform::pick_file(Arc::clone(&self.inbox), ui.ctx().clone());
            }
            ui.menu_button("Examples", |ui| {
                for (k, ex) in EXAMPLES.iter().enumerate() {
                    if ui.button(ex.label).clicked() {
                        self.open_example(k, ui.ctx());
                        self.playing = true;
                        ui.close();
                    }
                }
            });
            ui.menu_button("Export", |ui| self.export_menu(ui));
            ui.separator();
            ui.label("View:");
            ui.selectable_value(&mut self.settings.side_by_side, false, "Overlay");
            ui.selectable_value(&mut self.settings.side_by_side, true, "Side by side");
            ui.separator();
            ui.label("Up:");
            ui.selectable_value(&mut self.settings.up, None, "auto");
            ui.selectable_value(&mut self.settings.up, Some(UpAxis::Y), "Y");
            ui.selectable_value(&mut self.settings.up, Some(UpAxis::Z), "Z");
            ui.separator();
            if ui.button("Frame motion").clicked()
                && let Some(d) = &self.doc
            {
                self.camera.frame(d.lo, d.hi);
            }
            ui.checkbox(&mut self.settings.follow_root, "Follow root");
            ui.separator();
            ui.label(RichText::new("drop a TRC, C3D, BVH or HTR file anywhere").weak());
        });
    }

    fn export_menu(&mut self, ui: &mut egui::Ui) {
        let Some(doc) = &self.doc else {
            ui.label("Nothing loaded");
            return;
        };
        let stem = doc
            .name
            .rsplit_once('.')
            .map_or(doc.name.as_str(), |(s, _)| s)
            .to_owned();
        if let Some(c) = &self.computed {
            if ui.button("Key-frame file (.keys)").clicked() {
                platform::save(&format!("{stem}.keys"), c.outcome.keyfile_bytes.clone());
                ui.close();
            }
            let missing = c
                .outcome
                .keyfile
                .presence
                .as_ref()
                .map_or(0, mokey_core::presence::Presence::missing_count);
            if missing > 0 {
                ui.checkbox(&mut self.settings.export_fill_gaps, "fill gaps")
                    .on_hover_text(format!(
                        "Write the {missing} samples the source does not have, filled by the representation (else they stay blank, as in the source)."
                    ));
            }
            if ui.button("Recovered motion (.trc)").clicked() {
                let positions = if self.settings.export_fill_gaps {
                    c.outcome.recovered.clone()
                } else {
                    c.outcome.recovered_as_source()
                };
                let recovered = doc.motion.with_positions(positions);
                let text =
                    mokey_core::trc::write(&recovered, &mokey_core::trc::WriteOptions::default());
                platform::save(&format!("{stem}_recovered.trc"), text.into_bytes());
                ui.close();
            }
        }
        if !self.sweep.is_empty() && ui.button("Rate-distortion sweep (.csv)").clicked() {
            let mut csv =
                String::from("algorithm,keyframe_rate,anchor_rate,mean_error_mm,max_error_mm\n");
            for p in &self.sweep {
                csv.push_str(&format!(
                    "{},{},{},{},{}\n",
                    p.algorithm.as_str(),
                    p.rate,
                    p.anchors_rate,
                    p.mean_error_mm,
                    p.max_error_mm
                ));
            }
            platform::save(&format!("{stem}_sweep.csv"), csv.into_bytes());
            ui.close();
        }
    }

    fn controls(&mut self, ui: &mut egui::Ui) {
        let s = &mut self.settings;
        ui.heading("Key frames");
        let mut algorithm = s.algorithm();
        // The label above the box, which takes the panel's width: beside a
        // long name it was squeezed to a column of single letters.
        ui.label("Algorithm");
        let combo = egui::ComboBox::from_id_salt("algorithm")
            .width(ui.available_width())
            .selected_text(algorithm_label(algorithm))
            .show_ui(ui, |ui| {
                for a in ALGORITHMS {
                    ui.selectable_value(&mut algorithm, a, algorithm_label(a))
                        .on_hover_text(algorithm_hint(a));
                }
            });
        combo.response.on_hover_text(algorithm_hint(algorithm));
        s.algorithm = algorithm.as_str().to_owned();
        if algorithm.is_clustering() {
            ui.horizontal(|ui| {
                ui.radio_value(&mut s.by_threshold, true, "threshold θ");
                ui.radio_value(&mut s.by_threshold, false, "target rate");
            });
        }
        if s.by_threshold && algorithm.is_clustering() {
            ui.add(
                egui::Slider::new(&mut s.threshold_deg, 0.1..=60.0)
                    .logarithmic(true)
                    .text("θ (°)"),
            );
        } else {
            let mut percent = s.rate * 100.0;
            ui.add(
                egui::Slider::new(&mut percent, 0.5..=50.0)
                    .logarithmic(true)
                    .text("key frames (%)"),
            );
            s.rate = percent / 100.0;
        }
        if algorithm.is_clustering() {
            ui.checkbox(&mut s.fixed_eta, "fixed learning rate η");
            if s.fixed_eta {
                ui.add(
                    egui::Slider::new(&mut s.eta, 0.001..=1.0)
                        .logarithmic(true)
                        .text("η"),
                );
            }
        }
        if algorithm == Algorithm::Cluster4 {
            ui.add(egui::Slider::new(&mut s.curvature_weight, 0.0..=50.0).text("A (curvature)"));
            ui.add(egui::Slider::new(&mut s.torsion_weight, 0.0..=50.0).text("B (torsion)"));
            ui.checkbox(&mut s.smoothing, "low-pass the root path");
            if s.smoothing {
                // Up to 20 Hz, and always below the take's Nyquist frequency.
                let top = self
                    .doc
                    .as_ref()
                    .map_or(20.0, |d| (0.49 * d.poses.rate_hz()).min(20.0));
                s.smoothing_hz = s.smoothing_hz.min(top);
                ui.add(
                    egui::Slider::new(&mut s.smoothing_hz, 0.2..=top)
                        .logarithmic(true)
                        .text("cutoff (Hz)"),
                );
            }
        }
        if algorithm.is_clustering()
            && let Some(doc) = &self.doc
        {
            let levels = doc.depth.clamp(1, 8);
            egui::CollapsingHeader::new("Joint weights per tree level").show(ui, |ui| {
                if s.level_weights.len() < levels {
                    s.level_weights.resize(levels, 1.0);
                }
                for k in 0..levels {
                    let before = s.level_weights[k];
                    let w = &mut s.level_weights[k];
                    ui.add(egui::Slider::new(w, 0.0..=5.0).text(format!("level {}", k + 1)));
                    // At least one level must weigh something (the frame
                    // distance is a weighted mean): the last one to go to 0
                    // is refused.
                    if s.level_weights.iter().all(|w| *w == 0.0) {
                        s.level_weights[k] = before;
                    }
                }
                if ui.small_button("all 1").clicked() {
                    s.level_weights.clear();
                }
            });
        }
        ui.separator();
        ui.heading("Recovery");
        ui.horizontal(|ui| {
            ui.radio_value(&mut s.slerp, false, "linear");
            ui.radio_value(&mut s.slerp, true, "slerp");
        });
        if s.algorithm() != Algorithm::Optimal {
            ui.checkbox(&mut s.refine, "refine key frames")
                .on_hover_text("Move each key frame between its neighbours while the error falls (same count).");
        }
        if self.doc.as_ref().is_some_and(|d| d.loaded.figure.is_some()) {
            ui.horizontal(|ui| {
                ui.label("Frame:");
                ui.radio_value(&mut s.skeletal, true, "skeletal");
                ui.radio_value(&mut s.skeletal, false, "markers");
            });
        }
        ui.separator();
        self.numbers(ui);
    }

    fn numbers(&self, ui: &mut egui::Ui) {
        ui.heading("Result");
        let Some(doc) = &self.doc else {
            ui.label("Drop a file to begin.");
            return;
        };
        ui.label(format!(
            "{}: {} {} frames at {} Hz, {} {} in {}",
            doc.name,
            doc.loaded.format.as_str().to_uppercase(),
            doc.poses.frame_count(),
            doc.poses.rate_hz(),
            doc.poses.node_count(),
            if doc.loaded.figure.is_some() {
                "joints"
            } else {
                "markers"
            },
            doc.motion.units.name
        ));
        if let Some((need, builder)) = &self.precompute {
            let grid = if need.stride > 1 {
                format!(", every {}th frame", need.stride)
            } else {
                String::new()
            };
            ui.add(
                egui::ProgressBar::new(builder.progress() as f32)
                    .show_percentage()
                    .text(format!(
                        "segment costs (once per file{grid}) {:.0} %",
                        builder.progress() * 100.0
                    )),
            );
        }
        if let Some((_, _, refiner)) = &self.refining {
            ui.add(
                egui::ProgressBar::new(refiner.progress() as f32).text(format!(
                    "refining key frames: pass {}",
                    refiner.passes() + 1
                )),
            );
        }
        if let Some((request, search)) = &self.search {
            // How near the count is: 1 − ln(1 + gap) / ln(1 + frames), so
            // the bar fills as the search closes on the target.
            let (target, nearest) = search.nearest();
            let frames = self.doc.as_ref().map_or(1, |d| d.poses.frame_count());
            let gap = nearest.map_or(frames, |c| c.abs_diff(target));
            let filled = 1.0 - (1.0 + gap as f64).ln() / (1.0 + frames as f64).ln();
            let knob = if request.algorithm == Algorithm::Window {
                "tolerance"
            } else {
                "θ"
            };
            ui.add(egui::ProgressBar::new(filled as f32).text(format!(
                "{knob} search: run {}, nearest {} key frames for {target}",
                search.runs() + 1,
                nearest.map_or_else(|| "-".to_owned(), |c| c.to_string())
            )));
        }
        if let Some(job) = &self.job {
            let elapsed = ui.ctx().input(|i| i.time) - job.started_s;
            ui.horizontal(|ui| {
                ui.spinner();
                ui.label(format!("computing... {elapsed:.1} s"));
            });
        }
        if let Some(c) = &self.computed {
            let m = &c.outcome.measures;
            egui::Grid::new("numbers").num_columns(2).show(ui, |ui| {
                ui.label("Key frames");
                ui.label(format!("{}", m.keyframes));
                ui.end_row();
                ui.label("Reference frames");
                ui.label(format!("{}", m.reference_frames));
                ui.end_row();
                ui.label("Key-frame rate");
                ui.label(format!("{:.2} %", 100.0 * m.keyframe_rate));
                ui.end_row();
                if let Some(t) = c.outcome.threshold_deg {
                    ui.label("θ");
                    ui.label(format!("{t:.3}°"));
                    ui.end_row();
                }
                if m.measured() {
                    ui.label("Mean error");
                    ui.label(format!("{:.2} mm", m.mean_error_mm));
                    ui.end_row();
                    ui.label("Max error");
                    ui.label(format!(
                        "{:.2} mm (frame {})",
                        m.max_error_mm, m.max_error_frame
                    ));
                    ui.end_row();
                    let unmeasured = m.per_marker_samples.iter().filter(|n| **n == 0).count();
                    if unmeasured > 0 {
                        ui.label("Not measured");
                        ui.label(format!("{unmeasured} markers never in the file"));
                        ui.end_row();
                    }
                } else {
                    ui.label("Error");
                    ui.label("none measured: no sample has a position");
                    ui.end_row();
                }
                ui.label("Measured");
                ui.label(format!("{} samples", m.measured_samples));
                ui.end_row();
                ui.label("Payload");
                ui.label(format!(
                    "{} B of {} B raw ({:.1}x)",
                    c.outcome.payload_bytes,
                    c.outcome.raw_bytes,
                    c.outcome.raw_bytes as f64 / c.outcome.payload_bytes.max(1) as f64
                ));
                ui.end_row();
                ui.label("Compute");
                ui.label(format!("{:.1} ms", c.elapsed_ms));
                ui.end_row();
                ui.label("Mode");
                ui.label(c.mode.as_str());
                ui.end_row();
            });
            ui.label(
                RichText::new(format!(
                    "recovered tint: green 0 mm to red {:.1} mm",
                    c.red_mm
                ))
                .weak(),
            );
        }
        let warnings: Vec<String> = doc
            .loaded
            .warnings
            .iter()
            .map(ToString::to_string)
            .chain(doc.mode_warnings.iter().cloned())
            .collect();
        if !warnings.is_empty() {
            egui::CollapsingHeader::new(format!("{} warnings", warnings.len())).show(ui, |ui| {
                for w in &warnings {
                    ui.label(RichText::new(w).small());
                }
            });
        }
    }

    fn timeline(&mut self, ui: &mut egui::Ui) {
        let n = self.frame_count();
        ui.horizontal(|ui| {
            let label = if self.playing { "Pause" } else { "Play" };
            if ui
                .button(label)
                .on_hover_text("play / pause (space)")
                .clicked()
            {
                self.playing = !self.playing;
            }
            if ui
                .button("|<")
                .on_hover_text("first frame (Home)")
                .clicked()
            {
                self.frame = 0.0;
            }
            if ui
                .button("<")
                .on_hover_text("step back (left arrow)")
                .clicked()
            {
                self.playing = false;
                self.frame = self.current_frame().saturating_sub(1) as f64;
            }
            if ui.button(">").on_hover_text("step (right arrow)").clicked() {
                self.playing = false;
                self.frame = (self.current_frame() + 1).min(n.saturating_sub(1)) as f64;
            }
            ui.add(
                egui::Slider::new(&mut self.settings.speed, 0.1..=4.0)
                    .logarithmic(true)
                    .text("speed"),
            );
            ui.checkbox(&mut self.settings.looping, "loop");
            if let Some(doc) = &self.doc {
                let f = self.current_frame();
                let number = doc.motion.frame_numbers.get(f).copied().unwrap_or(0);
                let t = f as f64 / doc.poses.rate_hz();
                ui.label(format!("frame {} / {n} (#{number}), {t:.3} s", f + 1));
            }
        });
        // The scrubbable bar with key frames and reference frames on it.
        let (rect, response) = ui.allocate_exact_size(
            egui::vec2(ui.available_width(), 26.0),
            egui::Sense::click_and_drag(),
        );
        let painter = ui.painter_at(rect);
        painter.rect_filled(rect, 3.0, ui.visuals().extreme_bg_color);
        if n > 1 {
            let x = |f: usize| rect.left() + rect.width() * f as f32 / (n - 1) as f32;
            if let Some(c) = &self.computed {
                for (f, kind) in c.outcome.selection.kinds.iter().enumerate() {
                    match kind {
                        FrameKind::Key { .. } => {
                            painter.line_segment(
                                [
                                    egui::pos2(x(f), rect.top()),
                                    egui::pos2(x(f), rect.bottom()),
                                ],
                                egui::Stroke::new(2.0, Color32::from_rgb(240, 170, 60)),
                            );
                        }
                        FrameKind::Reference { .. } => {
                            painter.line_segment(
                                [
                                    egui::pos2(x(f), rect.center().y),
                                    egui::pos2(x(f), rect.bottom()),
                                ],
                                egui::Stroke::new(1.0, Color32::from_rgb(170, 120, 220)),
                            );
                        }
                        FrameKind::Interpolated => {}
                    }
                }
            }
            let cx = x(self.current_frame());
            painter.line_segment(
                [egui::pos2(cx, rect.top()), egui::pos2(cx, rect.bottom())],
                // The theme's strongest text colour: white on dark, black
                // on light (egui follows the system's theme).
                egui::Stroke::new(2.0, ui.visuals().strong_text_color()),
            );
            if (response.dragged() || response.clicked())
                && let Some(p) = response.interact_pointer_pos()
            {
                let u = ((p.x - rect.left()) / rect.width()).clamp(0.0, 1.0);
                self.frame = (u * (n - 1) as f32).round() as f64;
            }
        }
        response.on_hover_text("key frames (orange), reference frames (purple); drag to scrub");
    }

    fn plots(&mut self, ui: &mut egui::Ui) {
        use egui_plot::{Legend, Line, PlotPoints, Points, VLine};
        // The current frame and the current rate, in the theme's strongest
        // text colour (white vanished on the light theme).
        let marker = ui.visuals().strong_text_color();
        let Some(doc) = &self.doc else { return };
        let frame = self.current_frame() as f64;
        let width = (ui.available_width() / 3.0 - 8.0).max(120.0);
        let height = ui.available_height().max(80.0);
        let (errors, keys): (Vec<[f64; 2]>, Vec<[f64; 2]>) = self.computed.as_ref().map_or_else(
            || (Vec::new(), Vec::new()),
            |c| {
                let e = c
                    .outcome
                    .measures
                    .per_frame_mm
                    .iter()
                    .enumerate()
                    .filter(|(_, e)| e.is_finite())
                    .map(|(f, e)| [f as f64, *e])
                    .collect();
                let k = c
                    .outcome
                    .selection
                    .keyframes()
                    .iter()
                    .map(|&f| [f as f64, 0.0])
                    .collect();
                (e, k)
            },
        );
        let kappa: Vec<[f64; 2]> = doc
            .kappa
            .iter()
            .enumerate()
            .map(|(f, v)| [f as f64, *v])
            .collect();
        let tau: Vec<[f64; 2]> = doc
            .tau
            .iter()
            .enumerate()
            .map(|(f, v)| [f as f64, *v])
            .collect();
        let shown = [
            Algorithm::Cluster3,
            Algorithm::Cluster4,
            Algorithm::Uniform,
            Algorithm::Simplify,
            Algorithm::Optimal,
        ];
        let sweep_lines: Vec<(Algorithm, Vec<[f64; 2]>)> = shown
            .iter()
            .map(|&a| {
                let pts = self
                    .sweep
                    .iter()
                    .filter(|p| p.algorithm == a)
                    .map(|p| [100.0 * p.rate, p.mean_error_mm])
                    .collect();
                (a, pts)
            })
            .collect();
        let now = self.computed.as_ref().map(|c| {
            [
                100.0 * c.outcome.measures.keyframe_rate,
                c.outcome.measures.mean_error_mm,
            ]
        });
        let sweeping = self.sweep_job.is_some() || self.sliced_sweep.is_some();
        let sweep_progress = self.sliced_sweep.as_ref().map(SlicedSweep::progress);
        let mut clicked_frame = None;
        let mut want_sweep = false;
        ui.horizontal(|ui| {
            ui.vertical(|ui| {
                ui.set_width(width);
                ui.label("error per frame (mm)");
                small_plot("error").height(height - 20.0).show(ui, |plot| {
                    plot.line(
                        Line::new("error", PlotPoints::from(errors))
                            .color(Color32::from_rgb(230, 110, 90)),
                    );
                    plot.points(
                        Points::new("key frames", PlotPoints::from(keys))
                            .radius(2.5)
                            .color(Color32::from_rgb(240, 170, 60)),
                    );
                    plot.vline(VLine::new("now", frame).color(marker));
                    if plot.response().clicked() {
                        clicked_frame = plot.pointer_coordinate().map(|p| p.x);
                    }
                });
            });
            ui.vertical(|ui| {
                ui.set_width(width);
                ui.label("root curvature κ and torsion τ (1/m)");
                small_plot("kappa_tau")
                    .height(height - 20.0)
                    .legend(Legend::default().text_style(egui::TextStyle::Small))
                    .show(ui, |plot| {
                        plot.line(Line::new("κ", PlotPoints::from(kappa)));
                        plot.line(Line::new("τ", PlotPoints::from(tau)));
                        // Unnamed, so the small plot's legend holds κ and τ only.
                        plot.vline(VLine::new("", frame).color(marker));
                        if plot.response().clicked() {
                            clicked_frame = plot.pointer_coordinate().map(|p| p.x);
                        }
                    });
            });
            ui.vertical(|ui| {
                ui.set_width(width);
                ui.horizontal(|ui| {
                    ui.label("mean error (mm) by key-frame rate (%)");
                    if let Some(p) = sweep_progress {
                        ui.add(
                            egui::ProgressBar::new(p)
                                .desired_width(140.0)
                                .show_percentage(),
                        );
                    } else if sweeping {
                        ui.spinner();
                    } else if ui.small_button("compute").clicked() {
                        want_sweep = true;
                    }
                });
                small_plot("rate_distortion")
                    .height(height - 24.0)
                    .legend(Legend::default().text_style(egui::TextStyle::Small))
                    .show(ui, |plot| {
                        for (a, pts) in sweep_lines {
                            plot.line(
                                Line::new(a.as_str(), PlotPoints::from(pts)).color(sweep_colour(a)),
                            );
                        }
                        if let Some(p) = now {
                            plot.points(Points::new("now", vec![p]).radius(5.0).color(marker));
                        }
                    });
            });
        });
        if want_sweep {
            self.start_sweep(ui.ctx());
        }
        if let Some(x) = clicked_frame {
            let n = self.frame_count();
            self.frame = x.round().clamp(0.0, n.saturating_sub(1) as f64);
            self.playing = false;
        }
    }

    fn view_3d(&mut self, ui: &mut egui::Ui) {
        let rect = ui.available_rect_before_wrap();
        let response = ui.allocate_rect(rect, egui::Sense::click_and_drag());
        let Some(doc) = &self.doc else {
            ui.painter().text(
                rect.center(),
                egui::Align2::CENTER_CENTER,
                "Drop a TRC, C3D, BVH or HTR file here",
                egui::FontId::proportional(20.0),
                ui.visuals().weak_text_color(),
            );
            return;
        };
        let up = doc.up(&self.settings);
        // Camera input: drag orbits, shift/right drag pans, scroll zooms.
        let (shift, scroll, zoom, keys) = ui.ctx().input(|i| {
            (
                i.modifiers.shift,
                i.smooth_scroll_delta.y,
                i.zoom_delta(),
                (
                    i.key_down(egui::Key::Plus) || i.key_down(egui::Key::Equals),
                    i.key_down(egui::Key::Minus),
                    i.key_pressed(egui::Key::F),
                ),
            )
        });
        let delta = response.drag_delta();
        if response.dragged_by(egui::PointerButton::Secondary)
            || response.dragged_by(egui::PointerButton::Middle)
            || (shift && response.dragged())
        {
            self.camera.pan(up, delta.x, delta.y, rect.height());
        } else if response.dragged() {
            self.camera.orbit(delta.x, delta.y);
        }
        if response.hovered() {
            if scroll != 0.0 {
                self.camera.zoom((scroll * 0.002).exp());
            }
            if zoom != 1.0 {
                self.camera.zoom(zoom);
            }
        }
        if !ui.ctx().egui_wants_keyboard_input() {
            if keys.0 {
                self.camera.zoom(1.02);
            }
            if keys.1 {
                self.camera.zoom(1.0 / 1.02);
            }
            if keys.2 {
                self.camera.frame(doc.lo, doc.hi);
            }
        }
        let f = self.current_frame();
        let n = doc.poses.node_count();
        let original = doc.poses.original(f);
        let recovered = self
            .computed
            .as_ref()
            .map(|c| &c.outcome.recovered[f * n..(f + 1) * n]);
        if self.settings.follow_root {
            let root = doc.poses.root_path()[f].as_vec3();
            if root.is_finite() {
                self.camera.target = root;
            }
        }
        let mm = doc.poses.mm_per_unit();
        let height_units = (doc.hi - doc.lo)[up.index()].max(1e-6);
        let radius = (height_units * 0.012).max(1e-4);
        // Side by side: the recovered figure one body height to the right
        // on screen, and the camera aimed between the two.
        let mut camera = self.camera;
        let offset = if self.settings.side_by_side {
            let eye = camera.eye(up);
            let right = (camera.target - eye).cross(up.vector()).normalize_or_zero();
            let shift = right * height_units * 0.9;
            camera.target += shift * 0.5;
            camera.distance *= 1.25;
            shift.as_dvec3()
        } else {
            DVec3::ZERO
        };
        let parents = doc.poses.skeleton().parents();
        let mut scene = Scene::default();
        view::add_figure(
            &mut scene,
            &view::Figure {
                positions: original,
                parents,
                offset: DVec3::ZERO,
                colours: vec![view::ORIGINAL; n],
            },
            radius,
        );
        if let (Some(rec), Some(c)) = (recovered, &self.computed) {
            let colours = (0..n)
                .map(|i| {
                    let e = (rec[i] - original[i]).length() * mm;
                    let mut colour =
                        view::error_colour(if e.is_finite() { e } else { 0.0 }, c.red_mm);
                    if !self.settings.side_by_side {
                        colour[3] = 0.9;
                    }
                    colour
                })
                .collect();
            view::add_figure(
                &mut scene,
                &view::Figure {
                    positions: rec,
                    parents,
                    offset,
                    colours,
                },
                radius * 0.8,
            );
        }
        let aspect = rect.width() / rect.height().max(1.0);
        let ground = doc.lo[up.index()];
        let centre = (doc.lo + doc.hi) * 0.5;
        let metre = doc.units_per_metre() as f32;
        let extent = ((doc.hi - doc.lo).length() * 1.5).max(metre * 2.0);
        scene.uniforms = view::uniforms(&camera, up, aspect, ground, centre, metre * 0.5, extent);
        let view_proj = camera.view_proj(up, aspect);
        if self.has_gpu {
            ui.painter()
                .add(eframe::egui_wgpu::Callback::new_paint_callback(
                    rect,
                    SceneCallback(scene),
                ));
        } else {
            ui.painter().rect_filled(rect, 0.0, Color32::from_gray(30));
        }
        // Marker name on hover.
        if let Some(pointer) = response.hover_pos() {
            let mut best: Option<(f32, usize)> = None;
            for (i, p) in original.iter().enumerate() {
                if !p.is_finite() {
                    continue;
                }
                if let Some(s) = view::project(view_proj, p.as_vec3(), rect) {
                    let d = s.distance(pointer);
                    if d < 12.0 && best.is_none_or(|(bd, _)| d < bd) {
                        best = Some((d, i));
                    }
                }
            }
            if let Some((_, i)) = best {
                let name = &doc.poses.skeleton().names()[i];
                let err = recovered.map(|r| (r[i] - original[i]).length() * mm);
                let text = match err {
                    Some(e) if e.is_finite() => format!("{name}\nerror {e:.2} mm"),
                    _ => name.clone(),
                };
                ui.painter().text(
                    pointer + egui::vec2(14.0, 0.0),
                    egui::Align2::LEFT_CENTER,
                    text,
                    egui::FontId::proportional(14.0),
                    ui.visuals().strong_text_color(),
                );
            }
        }
        ui.painter().text(
            rect.left_bottom() + egui::vec2(8.0, -8.0),
            egui::Align2::LEFT_BOTTOM,
            "drag: orbit | shift/right drag: pan | scroll/pinch: zoom | F: frame | space: play",
            egui::FontId::proportional(11.0),
            ui.visuals().weak_text_color(),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::{grid_label, grid_steps};

    #[test]
    fn grid_steps_nest_and_leave_room_for_labels() {
        // The error plot's y axis: 0–85 mm over 140 points.
        assert_eq!(grid_steps(4.9, 3.75), [5.0, 10.0, 20.0]);
        // Its x axis: 73 frames over 280 points.
        assert_eq!(grid_steps(2.1, 7.5), [5.0, 10.0, 20.0]);
        // κ and τ: −50–170 over 140 points.
        assert_eq!(grid_steps(12.6, 3.75), [25.0, 25.0, 50.0]);
        // A step of 5 splits into 2.5s rather than 1s.
        assert_eq!(grid_steps(0.7, 7.0), [2.5, 2.5, 5.0]);
        assert_eq!(grid_steps(0.7, 1.0), [1.0, 1.0, 1.0]);
        // Each step at least the finest allowed, each dividing the next, the
        // largest at least `labelled` times the finest allowed.
        for labelled in [3.75, 7.5] {
            for base in [0.0031, 0.013, 0.051, 0.7, 3.3, 12.6, 49.0, 1234.5] {
                let [fine, middle, large] = grid_steps(base, labelled);
                let divides = |a: f64, b: f64| ((b / a) - (b / a).round()).abs() < 1e-6;
                assert!(fine >= base * (1.0 - 1e-9), "{base}: {fine}");
                assert!(
                    divides(fine, middle) && divides(middle, large),
                    "{base}: {fine} {middle} {large}"
                );
                assert!(large >= labelled * base * (1.0 - 1e-9), "{base}: {large}");
            }
        }
        assert_eq!(grid_steps(0.0, 3.75), [1.0, 2.0, 5.0]);
        assert_eq!(grid_steps(f64::NAN, 3.75), [1.0, 2.0, 5.0]);
    }

    #[test]
    fn grid_labels_keep_the_decimals_their_step_needs() {
        let label =
            |value, step_size| grid_label(egui_plot::GridMark { value, step_size }, &(0.0..=1.0));
        assert_eq!(label(39.5, 0.5), "39.5");
        assert_eq!(label(39.6, 0.2), "39.6");
        assert_eq!(label(0.3, 0.1), "0.3");
        assert_eq!(label(40.0, 10.0), "40");
        assert_eq!(label(60.0, 20.0), "60");
        assert_eq!(label(0.005, 0.005), "0.005");
        assert_eq!(label(7.5, 2.5), "7.5");
        assert_eq!(label(0.75, 0.25), "0.75");
        assert_eq!(label(75.0, 25.0), "75");
    }
}
