//! The app's side of the work: what to ask the engine when the knobs move,
//! what to do with its answers (recover and measure the selection it sends
//! back, show its progress), and how long in-place work may take a frame.

use eframe::egui;
use mokey_core::Mode;
use mokey_core::pipeline::{self, Request};

use crate::app::MokeyApp;
use crate::doc::{ChannelFit, ChannelOutcome, Computed, Doc, Keys};
use crate::platform;
use crate::wire::{FromEngine, ToEngine};

/// What was last asked of the engine, and whether it has answered.
#[derive(Clone, Debug)]
pub(crate) struct Asked {
    pub(crate) id: u64,
    pub(crate) request: Request,
    pub(crate) mode: Mode,
    /// Per-channel keys asked (then the rate is the request).
    pub(crate) per_channel: bool,
    /// And their key times shared where that pays.
    pub(crate) share_keys: bool,
    pub(crate) started_ms: f64,
    pub(crate) answered: bool,
}

/// The least time in-place work gets per frame.
pub(crate) const SLICE_MS: f64 = 20.0;
/// The most: the page still answers about four times a second.
pub(crate) const SLICE_MAX_MS: f64 = 250.0;

impl MokeyApp {
    /// Asks the engine for the settings' selection when they ask for
    /// something other than what is shown or on its way. The last result
    /// stays on screen until the new one lands.
    pub(crate) fn schedule(&mut self) {
        let Some(doc) = &self.doc else { return };
        // The mode is part of the document: rebuild it when switched (the
        // engine does the same when it reads the next request).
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
        let Some(doc) = &self.doc else { return };
        let per_channel = self.settings.per_channel_in(doc.mode);
        let share_keys = self.settings.share_keys_in(doc.mode);
        let mut request = self.settings.request();
        if per_channel {
            // Per-channel keys take the rate, whatever the algorithm's
            // target is set to (the engine does the same).
            request.target = pipeline::Target::Rate(self.settings.rate);
        }
        let same = |r: &Request, m: Mode, (p, s): (bool, bool)| {
            m == doc.mode
                && p == per_channel
                && s == share_keys
                && (*r == request
                    // Per-channel keys take only the rate and the recovery.
                    || (p && r.recovery == request.recovery && r.target == request.target))
        };
        if self
            .computed
            .as_ref()
            .is_some_and(|c| same(&c.request, c.mode, (c.per_channel, c.share_keys)))
            || self
                .asked
                .as_ref()
                .is_some_and(|a| same(&a.request, a.mode, (a.per_channel, a.share_keys)))
        {
            return;
        }
        self.next_id += 1;
        self.asked = Some(Asked {
            id: self.next_id,
            request,
            mode: doc.mode,
            per_channel,
            share_keys,
            started_ms: platform::now_ms(),
            answered: false,
        });
        self.link.send(ToEngine::Ask {
            id: self.next_id,
            settings: self.settings.clone(),
        });
    }

    /// Takes the engine's replies (in place: after letting it work its
    /// slice of this frame).
    pub(crate) fn receive(&mut self, ctx: &egui::Context) {
        let budget = if self.sliced {
            self.slice_ms
        } else {
            f64::INFINITY
        };
        for reply in self.link.poll(budget) {
            match reply {
                FromEngine::Progress { bars, sweep } => {
                    self.progress = bars;
                    self.sweep_progress = sweep;
                }
                FromEngine::Selected {
                    id,
                    selection,
                    theta,
                    refined,
                    elapsed_ms,
                } => self.finish(id, selection.selection(), theta, refined, elapsed_ms),
                FromEngine::Channels {
                    id,
                    markers,
                    keys,
                    elapsed_ms,
                } => self.finish_channels(id, markers, keys, elapsed_ms),
                FromEngine::Failed { id, message } => {
                    if let Some(asked) = self.asked.as_mut().filter(|a| a.id == id) {
                        asked.answered = true;
                        self.error = Some(message);
                    }
                }
                FromEngine::Indexed { name, take } => {
                    self.library.add(name, take.and_then(|w| w.take()));
                }
                FromEngine::Swept { id, points } => {
                    if self.sweep_asked == Some(id) {
                        self.sweep = points;
                        self.sweep_asked = None;
                        self.sweep_progress = None;
                    }
                }
            }
        }
        if self.link.busy_in_place() {
            ctx.request_repaint();
        } else if self.asked.as_ref().is_some_and(|a| !a.answered) || self.sweep_asked.is_some() {
            // The spinner's seconds.
            ctx.request_repaint_after(std::time::Duration::from_millis(100));
        }
    }

    /// Recovers and measures the selection the engine chose for request
    /// `id` (if it is still the one asked), and shows it.
    fn finish(
        &mut self,
        id: u64,
        selection: Result<mokey_core::extract::Selection, String>,
        theta: Option<f64>,
        refined: bool,
        engine_ms: f64,
    ) {
        let (Some(doc), Some(asked)) = (&self.doc, self.asked.as_mut()) else {
            return;
        };
        // The worker's answer on the page's first example, begun before the
        // app started, is the answer to the app's first request when that
        // is the same (it often comes before the first frame).
        let warm = id == 0
            && self
                .warm
                .take()
                .is_some_and(|w| w == asked.request && !asked.per_channel);
        if (asked.id != id && !warm) || asked.answered {
            return; // An answer to a request since superseded, or one shown.
        }
        asked.answered = true;
        let selection = match selection {
            Ok(s) => s,
            Err(e) => {
                self.error = Some(e);
                return;
            }
        };
        let t0 = platform::now_ms();
        let request = asked.request.clone();
        let outcome =
            pipeline::finish_with(&doc.poses, &doc.motion, &request, selection, theta, refined);
        let now = platform::now_ms();
        let red_mm = outcome.measures.worst.map_or(1.0, |w| w.error_mm.max(1.0));
        platform::log(&format!(
            "mokey timing: {} asked at {:.0} ms, answered in {:.0} ms (engine {engine_ms:.0} ms, recovery here {:.0} ms) at {now:.0} ms",
            doc.name,
            asked.started_ms,
            now - asked.started_ms,
            now - t0
        ));
        let source = doc.poses.originals();
        let skate = doc
            .ground
            .skate(source, source)
            .ratio()
            .zip(doc.ground.skate(source, &outcome.recovered).ratio())
            .filter(|_| doc.feet.iter().any(|f| !f.contacts.is_empty()));
        self.computed = Some(Computed {
            request,
            mode: asked.mode,
            per_channel: false,
            share_keys: false,
            keys: Keys::Pose(Box::new(outcome)),
            elapsed_ms: now - asked.started_ms,
            red_mm,
            skate,
        });
    }

    /// Recovers and measures the per-channel keys the engine chose for
    /// request `id` (if it is still the one asked), and shows them.
    fn finish_channels(
        &mut self,
        id: u64,
        markers: Vec<usize>,
        keys: Vec<Vec<usize>>,
        engine_ms: f64,
    ) {
        let (Some(doc), Some(asked)) = (&self.doc, self.asked.as_mut()) else {
            return;
        };
        if asked.id != id {
            return;
        }
        asked.answered = true;
        let request = asked.request.clone();
        let count = request.target.count(doc.poses.frame_count()).unwrap_or(2);
        let keys = mokey_core::channels::ChannelKeys {
            errors: vec![0.0; markers.len()],
            markers,
            keys,
        };
        let params = format!("per-channel;keys_per_channel={count}");
        let (fit, recovered, as_source, file_bytes) = if doc.poses.rig().local {
            let curves = mokey_core::channels::JointCurves::fit(&doc.poses, keys, request.recovery);
            let recovered = curves.positions();
            let file = mokey_core::keyfile::JointFile::new(&doc.motion, curves.clone(), &params);
            // A skeleton has every sample.
            let as_source = recovered.clone();
            (
                ChannelFit::Joints(Box::new(curves)),
                recovered,
                as_source,
                file.to_bytes(),
            )
        } else {
            let curves =
                mokey_core::channels::ChannelCurves::fit(&doc.motion, &keys, request.recovery);
            let recovered = curves.positions();
            let file = mokey_core::keyfile::ChannelFile::new(&doc.motion, curves.clone(), &params);
            let as_source = file.recover_as_source();
            (
                ChannelFit::Markers(curves),
                recovered,
                as_source,
                file.to_bytes(),
            )
        };
        let measures = mokey_core::measure::measure(&doc.poses, &recovered, count, 0);
        let now = platform::now_ms();
        platform::log(&format!(
            "mokey timing: {} per-channel keys asked at {:.0} ms, answered in {:.0} ms (engine {engine_ms:.0} ms)",
            doc.name,
            asked.started_ms,
            now - asked.started_ms
        ));
        let red_mm = measures.worst.map_or(1.0, |w| w.error_mm.max(1.0));
        let source = doc.poses.originals();
        let skate = doc
            .ground
            .skate(source, source)
            .ratio()
            .zip(doc.ground.skate(source, &recovered).ratio())
            .filter(|_| doc.feet.iter().any(|f| !f.contacts.is_empty()));
        self.computed = Some(Computed {
            request,
            mode: asked.mode,
            per_channel: true,
            share_keys: asked.share_keys,
            keys: Keys::Channels(Box::new(ChannelOutcome {
                fit,
                recovered,
                as_source,
                measures,
                file_bytes,
            })),
            elapsed_ms: now - asked.started_ms,
            red_mm,
            skate,
        });
    }

    /// The rate-distortion sweep for the current recovery and mode.
    pub(crate) fn start_sweep(&mut self, ctx: &egui::Context) {
        if self.doc.is_none() {
            return;
        }
        self.next_id += 1;
        self.sweep_asked = Some(self.next_id);
        self.sweep_progress = Some(0.0);
        self.link.send(ToEngine::Sweep {
            id: self.next_id,
            settings: self.settings.clone(),
        });
        ctx.request_repaint();
    }

    /// The time in-place work may take this frame: at least [`SLICE_MS`];
    /// while work goes on from frame to frame, as long as the rest of the
    /// last frame took (drawing, the browser), up to [`SLICE_MAX_MS`].
    /// Where drawing is slow (a software GPU) the work still gets about
    /// half the time instead of a sliver of it.
    pub(crate) fn plan_slice(&mut self) {
        let now = platform::now_ms();
        self.slice_ms = match self.last_end {
            Some((end, true)) => (now - end).clamp(SLICE_MS, SLICE_MAX_MS),
            _ => SLICE_MS,
        };
    }
}

#[cfg(test)]
mod tests {
    use mokey_core::extract::Selection;

    use crate::app::MokeyApp;
    use crate::examples::EXAMPLES;
    use crate::settings::Settings;

    /// The first example opened as the page opens it, with the worker's
    /// warm request noted and the app's first request asked.
    fn started(settings: Settings) -> MokeyApp {
        let mut app = MokeyApp::with_settings(settings, false);
        let first = &EXAMPLES[0];
        app.open_bytes(first.file_name, first.bytes());
        app.warm = Some(Settings::default().request());
        app.schedule();
        app
    }

    fn keys(app: &MokeyApp) -> Selection {
        Selection::from_keyframes(app.frame_count(), &[0, app.frame_count() - 1])
    }

    #[test]
    fn the_workers_warm_answer_is_the_first_requests_when_it_is_the_same() {
        let mut app = started(Settings::default());
        assert_eq!(app.asked.as_ref().map(|a| a.id), Some(1));
        let selection = keys(&app);
        app.finish(0, Ok(selection), None, false, 1.0);
        assert!(app.computed.is_some(), "the warm answer is shown");
        assert!(app.asked.as_ref().is_some_and(|a| a.answered));
        assert!(app.warm.is_none(), "taken once");
    }

    #[test]
    fn the_warm_answer_is_not_taken_for_another_request_or_twice() {
        let other = Settings {
            rate: Settings::default().rate * 2.0,
            ..Settings::default()
        };
        let mut app = started(other);
        let selection = keys(&app);
        app.finish(0, Ok(selection.clone()), None, false, 1.0);
        assert!(
            app.computed.is_none(),
            "another request's answer is not shown"
        );
        // Nor a second id-0 answer once the first was taken.
        let mut app = started(Settings::default());
        app.finish(0, Ok(selection.clone()), None, false, 1.0);
        app.computed = None;
        app.finish(0, Ok(selection), None, false, 1.0);
        assert!(app.computed.is_none());
    }
}
