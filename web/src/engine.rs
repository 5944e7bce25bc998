//! The work, apart from the pixels: the document's segment-cost tables, a
//! clustering's θ search, refinement and the rate-distortion sweep, run a
//! slice at a time so a newer request can supersede an older one between
//! slices. It runs in a Web Worker in the browser, in a thread on the
//! desktop, and in place in the tests (`link`); it knows nothing of egui.
//! What it answers is the selection; the app recovers and measures it.

use mokey_core::extract::{self, Algorithm, Selection};
use mokey_core::pipeline::{self, Request, TableNeed, Target};
use mokey_core::refine::Refiner;
use mokey_core::search::CountSearch;

use crate::channel_work::{Advance, ChannelAsk, ChannelWork};
use crate::doc::{Doc, SweepPoint};
use crate::platform;
use crate::settings::Settings;
use crate::wire::{Bar, FromEngine, ToEngine, WireSelection, WireTake};

/// A take's key poses for "Similar takes", in its default mode.
fn key_poses(name: &str, bytes: &[u8]) -> Result<mokey_core::similar::TakePoses, String> {
    let loaded = mokey_core::load(name, bytes, None, &mokey_core::LoadOptions::default())
        .map_err(|e| e.to_string())?;
    let (poses, _, _) = loaded.poses(None).map_err(|e| e.to_string())?;
    if poses.frame_count() == 0 {
        return Err("no frames".to_owned());
    }
    Ok(mokey_core::similar::key_poses(&poses))
}

/// Where the current request stands.
enum Stage {
    /// Not started, or the table it waited for is in.
    Start,
    Search(Box<CountSearch>),
    Refine(Option<f64>, Box<Refiner>),
}

struct Ask {
    id: u64,
    request: Request,
    /// Per-channel keys instead of pose key frames.
    per_channel: Option<ChannelAsk>,
    stage: Stage,
    started_ms: f64,
}

/// The engine: one document, the request being answered, the sweep.
#[derive(Default)]
pub struct Engine {
    doc: Option<Doc>,
    /// The file the document was read from, so that the same file opened
    /// again keeps the document and its tables.
    source: (String, Vec<u8>),
    ask: Option<Ask>,
    /// A segment-cost table being built, and for what (kept when a newer
    /// request needs the same table).
    building: Option<(TableNeed, Box<extract::CostsBuilder>)>,
    /// The whole table (every rate from the floor up, [`TableNeed::whole`])
    /// still to build for a request answered from its count's own table:
    /// built while nothing else is asked, so that the slider's next rates
    /// answer at once.
    later: Option<(Request, TableNeed)>,
    sweep: Option<(u64, SlicedSweep)>,
    /// The per-marker tables (per-channel keys), kept for the document.
    channels: ChannelWork,
    out: Vec<FromEngine>,
    /// The bars last reported, so that unchanged ones are not sent again.
    shown: Option<(Vec<Bar>, Option<f32>)>,
}

impl std::fmt::Debug for Engine {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Engine")
            .field("doc", &self.doc)
            .field("busy", &self.busy())
            .finish_non_exhaustive()
    }
}

impl Engine {
    /// Takes a message: a new file replaces everything, a newer request or
    /// sweep supersedes the one under way.
    pub fn receive(&mut self, message: ToEngine) {
        match message {
            ToEngine::Open {
                name,
                settings,
                bytes,
            } => {
                self.sweep = None;
                if self.source.0 == name && self.source.1 == bytes {
                    // The same file (the page's first example, which the
                    // worker began on before the app asked): the document,
                    // its tables, a table half built and the request under
                    // way are kept (the app takes that answer when its
                    // first request is the same; else its own request
                    // supersedes it), unless the settings switch the mode.
                    let mode = self.doc.as_ref().map(|d| d.mode);
                    self.follow_mode(&settings);
                    if self.doc.as_ref().map(|d| d.mode) != mode {
                        self.ask = None;
                    }
                    return;
                }
                self.ask = None;
                // A file that does not load leaves the one before (the app
                // shows the reader's error and keeps its motion too).
                match Doc::load(&name, &bytes, &settings) {
                    Ok(doc) => {
                        self.doc = Some(doc);
                        self.building = None;
                        self.later = None;
                        self.channels = ChannelWork::default();
                        self.source = (name, bytes);
                    }
                    Err(e) => platform::log(&format!("mokey engine: {e}")),
                }
            }
            ToEngine::Ask { id, settings } => {
                self.follow_mode(&settings);
                let per_channel = self
                    .doc
                    .as_ref()
                    .filter(|d| settings.per_channel_in(d.mode))
                    .map(|d| ChannelAsk {
                        recovery: settings.recovery(),
                        count: Target::Rate(settings.rate)
                            .count(d.poses.frame_count())
                            .unwrap_or(2),
                        share: settings.share_keys,
                    });
                let request = settings.request();
                if let Some(ask) = &mut self.ask
                    && ask.request == request
                    && ask.per_channel == per_channel
                {
                    // The same request again (the app's first, after the
                    // one the worker began on the page's first example
                    // with): the work under way is its, under its id.
                    ask.id = id;
                    return;
                }
                self.ask = Some(Ask {
                    id,
                    request,
                    per_channel,
                    stage: Stage::Start,
                    started_ms: platform::now_ms(),
                });
            }
            ToEngine::Sweep { id, settings } => {
                self.follow_mode(&settings);
                self.sweep = Some((id, SlicedSweep::new(&settings.request())));
            }
            ToEngine::Index { name, bytes } => {
                // At once: reading a take and its Cluster 1 are short beside
                // the tables, and the open file's work resumes after.
                let take = key_poses(&name, &bytes).map(|t| WireTake::from(&t));
                self.out.push(FromEngine::Indexed { name, take });
            }
        }
    }

    /// The mode is part of the document: rebuilt when the settings switch it.
    fn follow_mode(&mut self, settings: &Settings) {
        let Some(doc) = &self.doc else { return };
        if settings.mode_for(&doc.loaded) == doc.mode {
            return;
        }
        if let Some(doc) = self.doc.take() {
            let name = doc.name.clone();
            self.doc = Doc::from_loaded(name, doc.loaded, settings).ok();
        }
        self.building = None;
        self.later = None;
        self.channels = ChannelWork::default();
        self.sweep = None;
    }

    /// Whether there is work to do (the whole table after a first answer
    /// included).
    #[must_use]
    pub fn busy(&self) -> bool {
        self.ask.is_some() || self.sweep.is_some() || self.later.is_some()
    }

    /// Works for about `budget_ms` (the request first, then the sweep);
    /// returns whether work remains.
    pub fn step(&mut self, budget_ms: f64) -> bool {
        let start = platform::now_ms();
        while self.busy() && platform::now_ms() - start < budget_ms {
            if self.ask.is_some() {
                self.step_ask(start, budget_ms);
            } else if let (Some((id, sweep)), Some(doc)) = (self.sweep.as_mut(), &self.doc) {
                let left = budget_ms - (platform::now_ms() - start);
                if sweep.advance(doc, left) {
                    let id = *id;
                    if let Some((_, sweep)) = self.sweep.take() {
                        self.out.push(FromEngine::Swept {
                            id,
                            points: sweep.out,
                        });
                    }
                }
            } else if self.sweep.is_some() {
                self.sweep = None;
            } else {
                self.build_later(start, budget_ms);
            }
        }
        self.report_progress();
        self.busy()
    }

    /// Advances the whole table [`Self::later`] holds, a few rows at a
    /// time; done, or no longer needed (the document's tables already have
    /// one as long, from a sweep), it is dropped.
    fn build_later(&mut self, start: f64, budget_ms: f64) {
        let (Some(doc), Some((request, whole))) = (&self.doc, &self.later) else {
            self.later = None;
            return;
        };
        let over = || platform::now_ms() - start > budget_ms;
        if doc.tables.lock().map_or(true, |c| c.fits(request, whole))
            || build_table(doc, &mut self.building, request, *whole, over)
        {
            self.later = None;
        }
    }

    /// Runs until idle (tests, and the synchronous app).
    pub fn run(&mut self) {
        self.step(f64::INFINITY);
    }

    /// The replies so far, oldest first.
    pub fn take_replies(&mut self) -> Vec<FromEngine> {
        std::mem::take(&mut self.out)
    }

    fn report_progress(&mut self) {
        let now = (self.bars(), self.sweep.as_ref().map(|(_, s)| s.progress()));
        if self.shown.as_ref() != Some(&now) {
            self.out.push(FromEngine::Progress {
                bars: now.0.clone(),
                sweep: now.1,
            });
            self.shown = Some(now);
        }
    }

    fn fail(&mut self, id: u64, message: String) {
        self.ask = None;
        self.out.push(FromEngine::Failed { id, message });
    }

    fn answer(&mut self, selection: &Selection, theta: Option<f64>, refined: bool) {
        if let Some(ask) = self.ask.take() {
            self.out.push(FromEngine::Selected {
                id: ask.id,
                selection: WireSelection::from(selection),
                theta,
                refined,
                elapsed_ms: platform::now_ms() - ask.started_ms,
            });
        }
    }

    /// Advances the request: its table, then its search or its direct
    /// selection, then its refinement.
    fn step_ask(&mut self, start: f64, budget_ms: f64) {
        let (Some(doc), Some(ask)) = (&self.doc, &mut self.ask) else {
            if let Some(ask) = self.ask.take() {
                self.fail(ask.id, "no file is open".to_owned());
            }
            return;
        };
        let poses = &doc.poses;
        let over = || platform::now_ms() - start > budget_ms;
        if let Some(channel_ask) = ask.per_channel {
            let id = ask.id;
            if !poses.rig().local && poses.skeleton().names() != doc.motion.marker_names.as_slice()
            {
                self.fail(
                    id,
                    "per-channel keys: this take's nodes are not its markers".to_owned(),
                );
                return;
            }
            match self
                .channels
                .advance((&doc.motion, poses), channel_ask, &over)
            {
                Advance::Working => {}
                Advance::Failed(message) => self.fail(id, message),
                Advance::Done(keys) => {
                    if let Some(ask) = self.ask.take() {
                        self.out.push(FromEngine::Channels {
                            id: ask.id,
                            markers: keys.markers,
                            keys: keys.keys,
                            elapsed_ms: platform::now_ms() - ask.started_ms,
                        });
                    }
                }
            }
            return;
        }
        match &mut ask.stage {
            Stage::Start => {
                if let Err(e) = ask.request.validate(poses.rate_hz()) {
                    let id = ask.id;
                    self.fail(id, e.to_string());
                    return;
                }
                if let Some(need) = pipeline::table_need(&ask.request, poses)
                    && !doc.tables.lock().is_ok_and(|c| c.fits(&ask.request, &need))
                {
                    // The count's own table first (or the whole one, when
                    // it is under way already); the whole one after the
                    // answer, for the next rates.
                    if need.bound > need.least {
                        self.later = Some((ask.request.clone(), need.whole()));
                    }
                    build_table(doc, &mut self.building, &ask.request, need.first(), over);
                    return;
                }
                if let Some(search) = pipeline::search_for(poses, &ask.request) {
                    ask.stage = Stage::Search(Box::new(search));
                    return;
                }
                let selected = match doc.tables.lock() {
                    Ok(mut cache) => {
                        pipeline::select(poses, &ask.request, cache.slot(&ask.request))
                    }
                    Err(_) => pipeline::select(poses, &ask.request, &mut None),
                };
                match selected {
                    Ok((selection, theta)) => self.then_refine(selection, theta),
                    Err(e) => {
                        let id = ask.id;
                        self.fail(id, e.to_string());
                    }
                }
            }
            Stage::Search(search) => {
                while !search.step(poses) {
                    if over() {
                        return;
                    }
                }
                let Stage::Search(search) = std::mem::replace(&mut ask.stage, Stage::Start) else {
                    return;
                };
                let (knob, selection) = search.finish(poses);
                let theta = ask.request.algorithm.is_clustering().then_some(knob);
                self.then_refine(selection, theta);
            }
            Stage::Refine(_, refiner) => {
                while !refiner.step(poses, 1) {
                    if over() {
                        return;
                    }
                }
                let Stage::Refine(theta, refiner) = std::mem::replace(&mut ask.stage, Stage::Start)
                else {
                    return;
                };
                self.answer(&refiner.finish(), theta, true);
            }
        }
    }

    fn then_refine(&mut self, selection: Selection, theta: Option<f64>) {
        let (Some(doc), Some(ask)) = (&self.doc, &mut self.ask) else {
            return;
        };
        // The contact keys, where the request asks for them (a count
        // search's selection has not had them put in yet).
        let holds = pipeline::holds(&doc.poses, &ask.request);
        let selection = selection.holding(&holds);
        if ask.request.refine && ask.request.algorithm != Algorithm::Optimal {
            let refiner =
                Refiner::new(&doc.poses, ask.request.recovery, &selection).holding(&holds);
            ask.stage = Stage::Refine(theta, Box::new(refiner));
        } else {
            self.answer(&selection, theta, false);
        }
    }

    /// What the progress bars say now.
    fn bars(&self) -> Vec<Bar> {
        let mut bars = Vec::new();
        let Some(ask) = &self.ask else { return bars };
        let frames = self.doc.as_ref().map_or(1, |d| d.poses.frame_count());
        if let Some((done, d)) = self
            .doc
            .as_ref()
            .and_then(|d| Some((self.channels.progress(&d.motion)?, d)))
        {
            let what = if d.poses.rig().local {
                "per-joint"
            } else {
                "per-marker"
            };
            bars.push(Bar {
                text: format!(
                    "{what} segment costs (once per file and recovery) {:.0} %",
                    (done * 100.0).floor()
                ),
                fraction: done as f32,
            });
        }
        if let Some((need, builder)) = &self.building {
            let grid = if need.stride > 1 {
                format!(", every {}th frame", need.stride)
            } else {
                String::new()
            };
            let done = builder.progress();
            bars.push(Bar {
                text: format!(
                    "segment costs (once per file{grid}) {:.0} %",
                    (done * 100.0).floor()
                ),
                fraction: done as f32,
            });
        }
        match &ask.stage {
            Stage::Start => {}
            Stage::Search(search) => {
                // How near the count is: 1 − ln(1 + gap) / ln(1 + frames),
                // so the bar fills as the search closes on the target.
                let (target, nearest) = search.nearest();
                let gap = nearest.map_or(frames, |c| c.abs_diff(target));
                let filled = 1.0 - (1.0 + gap as f64).ln() / (1.0 + frames as f64).ln();
                let knob = if ask.request.algorithm == Algorithm::Window {
                    "tolerance"
                } else {
                    "θ"
                };
                bars.push(Bar {
                    text: format!(
                        "{knob} search: run {}, nearest {} key frames for {target}",
                        search.runs() + 1,
                        nearest.map_or_else(|| "-".to_owned(), |c| c.to_string())
                    ),
                    fraction: filled as f32,
                });
            }
            Stage::Refine(_, refiner) => bars.push(Bar {
                text: format!("refining key frames: pass {}", refiner.passes() + 1),
                fraction: refiner.progress() as f32,
            }),
        }
        bars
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
enum PointStage {
    Search(Box<CountSearch>),
    Table(TableNeed, Option<(TableNeed, Box<extract::CostsBuilder>)>),
    Direct,
}

/// Advances the table `need` for `request` in `building` (started there if
/// it holds another), a few rows at a time until done or `over()`; a
/// finished table goes into the document's tables. Returns whether it is in.
fn build_table(
    doc: &Doc,
    building: &mut Option<(TableNeed, Box<extract::CostsBuilder>)>,
    request: &Request,
    need: TableNeed,
    over: impl Fn() -> bool,
) -> bool {
    let poses = &doc.poses;
    if building.as_ref().is_none_or(|(b, _)| !b.serves(&need)) {
        *building = Some((need, Box::new(need.builder(poses))));
    }
    let Some((_, builder)) = building.as_mut() else {
        return false;
    };
    while !builder.advance(poses, 4) && !over() {}
    if !builder.is_done() {
        return false;
    }
    if let Some((need, builder)) = building.take()
        && let Some(table) = builder.finish()
        && let Ok(mut cache) = doc.tables.lock()
    {
        cache.insert(request, pipeline::CachedTable::new(need.recovery, table));
    }
    true
}

/// The sweep one small step at a time: a clustering's θ search one run
/// after another, the optimum's table a few rows at a time; its table is
/// the document's, built once at the lowest rate (the longest bound) and
/// reused for the others.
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
                } else if let Some(need) = pipeline::table_need(&request, poses)
                    && !doc.tables.lock().is_ok_and(|c| c.fits(&request, &need))
                {
                    PointStage::Table(need, None)
                } else {
                    PointStage::Direct
                };
                self.current = Some((request, stage));
            }
            let Some((request, mut stage)) = self.current.take() else {
                continue;
            };
            let selected = match &mut stage {
                PointStage::Search(search) => {
                    if search.step(poses) {
                        let PointStage::Search(search) = stage else {
                            unreachable!("matched above")
                        };
                        let (knob, selection) = search.finish(poses);
                        Some(Ok((
                            selection,
                            request.algorithm.is_clustering().then_some(knob),
                        )))
                    } else {
                        self.current = Some((request.clone(), stage));
                        None
                    }
                }
                PointStage::Table(need, building) => {
                    // One step at a time: the budget is checked below.
                    let next = if build_table(doc, building, &request, *need, || true) {
                        PointStage::Direct
                    } else {
                        stage
                    };
                    self.current = Some((request.clone(), next));
                    None
                }
                PointStage::Direct => Some(match doc.tables.lock() {
                    Ok(mut cache) => pipeline::select(poses, &request, cache.slot(&request)),
                    Err(_) => pipeline::select(poses, &request, &mut None),
                }),
            };
            if let Some(Ok((selection, theta))) = selected {
                let o = pipeline::finish(poses, &doc.motion, &request, selection, theta);
                self.out.push(SweepPoint::of(request.algorithm, &o));
            }
            if platform::now_ms() - start > budget_ms {
                return self.todo.is_empty() && self.current.is_none();
            }
        }
    }
}
