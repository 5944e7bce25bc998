//! The app: one eframe program for the desktop and the browser. Load a
//! capture (drop, Open, or a bundled example), watch the original and the
//! recovered skeletons, turn the knobs; every change asks the engine (in a
//! Web Worker or a thread: `link`, `compute`) and redraws when it answers.
//! The panels are in `ui/`.

use std::sync::{Arc, Mutex};

use eframe::egui::{self, Color32, RichText};

use crate::compute::{Asked, SLICE_MS};
use crate::doc::{Computed, Doc, SweepPoint};
use crate::examples::EXAMPLES;
use crate::library::Library;
use crate::link::Link;
use crate::platform;
use crate::render::Renderer;
use crate::settings::Settings;
use crate::view::Camera;
use crate::wire::{Bar, ToEngine};

/// Files on their way in (read asynchronously on the web, or picked).
pub(crate) type Inbox = Arc<Mutex<Vec<(String, Result<Vec<u8>, String>)>>>;

/// The app.
pub struct MokeyApp {
    pub settings: Settings,
    pub doc: Option<Doc>,
    pub computed: Option<Computed>,
    /// Where the work is done.
    pub(crate) link: Link,
    /// The last request sent to the engine.
    pub(crate) asked: Option<Asked>,
    /// Per-channel keys: the marker whose keys the timeline marks.
    pub(crate) channel_marker: usize,
    pub(crate) next_id: u64,
    /// What the engine says it is doing.
    pub(crate) progress: Vec<Bar>,
    /// The sweep asked for and not yet in, and its share done.
    pub(crate) sweep_asked: Option<u64>,
    pub(crate) sweep_progress: Option<f32>,
    pub sweep: Vec<SweepPoint>,
    /// The last load error, shown until the next load.
    pub error: Option<String>,
    pub frame: f64,
    pub playing: bool,
    pub(crate) camera: Camera,
    pub(crate) has_gpu: bool,
    pub(crate) inbox: Inbox,
    /// "Similar takes": the takes brought in and the ranking.
    pub library: Library,
    /// Files on their way to the library.
    pub(crate) library_inbox: Inbox,
    pub(crate) title: String,
    /// Work in place runs in slices across frames; else at once (tests).
    pub sliced: bool,
    /// How long in-place work may run in this frame ([`Self::plan_slice`]).
    pub(crate) slice_ms: f64,
    /// When the last frame's `ui` ended, and whether long work was under
    /// way then.
    pub(crate) last_end: Option<(f64, bool)>,
    /// The request the page's worker began on before the app started (its
    /// first example with the default settings, `worker::worker_warm`):
    /// its answer (id 0) is this app's while its first request is that.
    pub(crate) warm: Option<mokey_core::pipeline::Request>,
}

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
        Self::starting(cc, None)
    }

    /// [`Self::new`], with the first example's bytes if the page has them
    /// already (the browser's `index.html` fetches them while the wasm
    /// compiles): it is read now, and the first frame asks for its keys.
    #[must_use]
    pub fn starting(cc: &eframe::CreationContext<'_>, example: Option<Vec<u8>>) -> Self {
        platform::log(&format!(
            "mokey timing: app created at {:.0} ms",
            platform::now_ms()
        ));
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
        let mut app = Self::with_settings(settings, has_gpu).off_thread(&cc.egui_ctx);
        app.sliced = true;
        match (example, EXAMPLES.first()) {
            (Some(bytes), Some(first)) => {
                app.open_bytes(first.file_name, &bytes);
                // The worker began on these bytes with the default settings.
                if app.settings == Settings::default() {
                    app.warm = Some(app.settings.request());
                }
            }
            _ => app.open_example(0, &cc.egui_ctx),
        }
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
            link: Link::local(),
            asked: None,
            channel_marker: 0,
            next_id: 0,
            progress: Vec::new(),
            sweep_asked: None,
            sweep_progress: None,
            sweep: Vec::new(),
            error: None,
            frame: 0.0,
            playing: false,
            camera: Camera::default(),
            has_gpu,
            inbox: Arc::new(Mutex::new(Vec::new())),
            library: Library::default(),
            library_inbox: Arc::new(Mutex::new(Vec::new())),
            title: String::new(),
            sliced: false,
            slice_ms: SLICE_MS,
            last_end: None,
            warm: None,
        }
    }

    /// The app with its engine off the UI thread: a thread on the desktop,
    /// the page's Web Worker in the browser.
    #[must_use]
    pub fn off_thread(mut self, ctx: &egui::Context) -> Self {
        self.link = Link::off_thread(ctx);
        self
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
        self.warm = None;
        // The engine reads it too, at the same time (keeping the file before
        // if this one does not load).
        self.link.send(ToEngine::Open {
            name: name.to_owned(),
            settings: self.settings.clone(),
            bytes: bytes.to_vec(),
        });
        let t0 = platform::now_ms();
        let loaded = Doc::load(name, bytes, &self.settings);
        platform::log(&format!(
            "mokey timing: {name} read here in {:.0} ms, at {:.0} ms",
            platform::now_ms() - t0,
            platform::now_ms()
        ));
        match loaded {
            Ok(doc) => {
                self.camera = Camera::default();
                self.camera.frame(doc.lo, doc.hi);
                self.camera.pitch = 0.2;
                self.playing = true;
                self.doc = Some(doc);
                self.computed = None;
                self.asked = None;
                self.progress.clear();
                self.sweep.clear();
                self.sweep_asked = None;
                self.sweep_progress = None;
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
                c.measures().keyframes,
                c.measures().mean_error().map_or_else(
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
}

impl MokeyApp {
    pub(crate) fn take_inbox(&mut self) {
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
        let incoming: Vec<_> = self
            .library_inbox
            .lock()
            .map(|mut v| std::mem::take(&mut *v))
            .unwrap_or_default();
        for (name, bytes) in incoming {
            match bytes {
                Ok(b) => self.add_to_library(&name, b),
                Err(e) => self
                    .library
                    .failed
                    .push((name, format!("cannot read: {e}"))),
            }
        }
    }

    /// A take for "Similar takes": the engine reads it into key poses.
    pub fn add_to_library(&mut self, name: &str, bytes: Vec<u8>) {
        self.library.pending += 1;
        self.link.send(ToEngine::Index {
            name: name.to_owned(),
            bytes,
        });
    }

    pub(crate) fn take_dropped(&mut self, ctx: &egui::Context) {
        let dropped = ctx.input(|i| i.raw.dropped_files.clone());
        // One file opens; several at once are takes for "Similar takes".
        let to_library = dropped.len() > 1;
        for file in dropped {
            let name = file.path().file_name().map_or_else(
                || "dropped file".to_owned(),
                |n| n.to_string_lossy().into_owned(),
            );
            if to_library {
                let inbox = Arc::clone(&self.library_inbox);
                platform::read_dropped(file, name, inbox, ctx.clone(), None);
            } else {
                let early = self.link.early_opener(&self.settings);
                platform::read_dropped(file, name, Arc::clone(&self.inbox), ctx.clone(), early);
            }
        }
    }

    pub(crate) fn frame_count(&self) -> usize {
        self.doc.as_ref().map_or(0, |d| d.poses.frame_count())
    }

    pub(crate) fn current_frame(&self) -> usize {
        let n = self.frame_count();
        if n == 0 {
            0
        } else {
            (self.frame.max(0.0) as usize).min(n - 1)
        }
    }

    pub(crate) fn playback(&mut self, ctx: &egui::Context) {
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

    pub(crate) fn update_title(&mut self, ctx: &egui::Context) {
        let status = self.status();
        if status != self.title {
            self.title.clone_from(&status);
            platform::set_title(ctx, &status);
        }
    }
}

impl eframe::App for MokeyApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        if self.last_end.is_none() {
            platform::log(&format!(
                "mokey timing: first frame at {:.0} ms",
                platform::now_ms()
            ));
        }
        if let Some(doc) = &mut self.doc {
            doc.follow_geometry(&self.settings);
        }
        self.plan_slice();
        self.frame_ui(ui);
        self.last_end = Some((platform::now_ms(), self.link.busy_in_place()));
    }

    /// The panels' colour: they draw no background of their own.
    fn clear_color(&self, visuals: &egui::Visuals) -> [f32; 4] {
        visuals.panel_fill.to_normalized_gamma_f32()
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        eframe::set_value(storage, eframe::APP_KEY, &self.settings);
    }
}

impl MokeyApp {
    pub(crate) fn frame_ui(&mut self, ui: &mut egui::Ui) {
        let ctx = ui.ctx().clone();
        self.take_dropped(&ctx);
        self.take_inbox();
        self.schedule();
        self.receive(&ctx);
        self.playback(&ctx);
        self.update_title(&ctx);

        // The panels leave their background to the frame's clear
        // (`clear_color`): the same colour, but a fill of every pixel with
        // egui's shader was half of a frame's time on a software GPU.
        let style = ctx.global_style();
        let bare = egui::Frame::side_top_panel(&style).fill(Color32::TRANSPARENT);
        egui::Panel::top("menu")
            .frame(bare)
            .show(ui, |ui| self.menu_bar_ui(ui));
        if let Some(e) = self.error.clone() {
            egui::Panel::top("error").frame(bare).show(ui, |ui| {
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
            .frame(bare)
            .resizable(true)
            .default_size(290.0)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| self.controls_ui(ui));
            });
        egui::Panel::bottom("timeline")
            .frame(bare)
            .resizable(true)
            .default_size(230.0)
            .show(ui, |ui| {
                // Claim the whole panel: egui stores a panel's size from what
                // its content used, so before a file is open (no plots yet)
                // it would shrink to the timeline and stay that small.
                ui.set_min_height(ui.available_height());
                self.timeline_ui(ui);
                self.plots_ui(ui);
            });
        egui::CentralPanel::default()
            .frame(egui::Frame::central_panel(&style).fill(Color32::TRANSPARENT))
            .show(ui, |ui| self.view3d_ui(ui));
    }
}
