//! The left panel: the algorithm, the target, the knobs, the recovery.

use eframe::egui::{self};
use mokey_core::extract::Algorithm;
use mokey_core::recover::Recovery;

use crate::app::MokeyApp;
use crate::ui::{ALGORITHMS, algorithm_hint, algorithm_label};

impl MokeyApp {
    pub(crate) fn controls_ui(&mut self, ui: &mut egui::Ui) {
        let s = &mut self.settings;
        ui.heading("Key frames");
        let mode = self.doc.as_ref().map(|d| d.mode);
        let skeletal = mode == Some(mokey_core::Mode::Skeletal);
        let (label, hint, unit) = if skeletal {
            (
                "each joint its own keys",
                "Per-channel keys: every joint's rotation and the root's path get their own key frames, one budget (the rate, per channel on average) split where the keys save the most error. Slerp or cubic recovery; the timeline marks the chosen joint's keys.",
                "keys per channel (%)",
            )
        } else {
            (
                "each marker its own keys",
                "Per-channel keys: every marker gets its own key frames, one budget (the rate, per marker on average) split across the markers where the keys save the most error. Linear or cubic recovery; the timeline marks the chosen marker's keys.",
                "keys per marker (%)",
            )
        };
        if mode.is_some() {
            ui.checkbox(&mut s.per_channel, label).on_hover_text(hint);
        }
        let per_channel = mode.is_some() && s.per_channel;
        // A marker alone has no tree to slerp, a joint's rotation no line.
        let excluded = mode.map(crate::settings::Settings::per_channel_excludes);
        if per_channel && Some(s.recovery()) == excluded {
            // Cubic, shown selected.
            s.recovery = Recovery::Cubic.as_str().to_owned();
        }
        if per_channel {
            ui.checkbox(&mut s.share_keys, "share key times where it pays")
                .on_hover_text("Channels that move together share one set of key times where that recovers better at the same glTF size: a key's time is stored once for them all, and the bytes saved buy more keys. Kept only if the recovered take is nearer the source.");
            let mut percent = s.rate * 100.0;
            ui.add(
                egui::Slider::new(&mut percent, 0.5..=50.0)
                    .logarithmic(true)
                    .text(unit),
            );
            s.rate = percent / 100.0;
        } else {
            self.algorithm_ui(ui);
        }
        let s = &mut self.settings;
        ui.separator();
        ui.heading("Recovery");
        ui.horizontal(|ui| {
            for (recovery, hint) in [
                (Recovery::Linear, "Every marker on a straight line between key frames."),
                (
                    Recovery::Cubic,
                    "Every marker on a cubic curve between key frames, its tangents fitted to the frames between (stored in the key-frame file; glTF's CUBICSPLINE).",
                ),
                (Recovery::Slerp, "The tree's rotations by slerp, the root and the lengths linear."),
            ] {
                let name = recovery.as_str();
                // Per-channel keys: only the recoveries that move a
                // channel on its own.
                if per_channel && Some(recovery) == excluded {
                    continue;
                }
                if ui
                    .radio(s.recovery == name, name)
                    .on_hover_text(hint)
                    .clicked()
                {
                    s.recovery = name.to_owned();
                }
            }
        });
        if !per_channel && s.algorithm() != Algorithm::Optimal {
            ui.checkbox(&mut s.refine, "refine key frames")
                .on_hover_text("Move each key frame between its neighbours while the error falls (same count).");
        }
        if !per_channel
            && self
                .doc
                .as_ref()
                .is_some_and(|d| d.feet.iter().any(|f| !f.contacts.is_empty()))
        {
            ui.checkbox(&mut s.contact_keys, "contact keys")
                .on_hover_text("A key frame where each foot contact begins and ends (the green and teal strips on the timeline), so a planted foot stays planted; they take the places of the nearest key frames.");
        }
        if self.doc.as_ref().is_some_and(|d| d.loaded.figure.is_some()) {
            ui.horizontal(|ui| {
                ui.label("Frame:");
                ui.radio_value(&mut s.skeletal, true, "skeletal");
                ui.radio_value(&mut s.skeletal, false, "markers");
            });
        }
        ui.separator();
        self.numbers_ui(ui);
        ui.separator();
        self.similar_ui(ui);
    }

    /// The algorithm, its target and its knobs (pose key frames).
    fn algorithm_ui(&mut self, ui: &mut egui::Ui) {
        let s = &mut self.settings;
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
        let tolerance = crate::settings::Settings::takes_tolerance(algorithm);
        if tolerance {
            ui.horizontal(|ui| {
                ui.radio_value(&mut s.by_tolerance, false, "target rate");
                ui.radio_value(&mut s.by_tolerance, true, "max error");
            });
        }
        if tolerance && s.by_tolerance {
            ui.add(
                egui::Slider::new(&mut s.tolerance_mm, 0.1..=50.0)
                    .logarithmic(true)
                    .text("max error (mm)"),
            )
            .on_hover_text("The fewest key frames such that every frame recovers within this.");
            ui.horizontal(|ui| {
                ui.label("of each frame's");
                ui.radio_value(&mut s.norm, "worst".to_owned(), "worst marker");
                ui.radio_value(&mut s.norm, "mean".to_owned(), "mean");
            });
            ui.checkbox(&mut s.guard_ends, "guard hands and feet").on_hover_text(format!(
                "Hold the hands' and feet's markers to 1/{} of the max error (found by name: heel, toe, ankle, wrist, finger, …).",
                mokey_core::weights::ENDS_WEIGHT
            ));
        } else if s.by_threshold && algorithm.is_clustering() {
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
    }
}
