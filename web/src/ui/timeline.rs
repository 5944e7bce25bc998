//! Playback and the timeline with its key and reference frames.

use eframe::egui::{self, Color32};
use mokey_core::extract::FrameKind;

use crate::app::MokeyApp;

impl MokeyApp {
    pub(crate) fn timeline_ui(&mut self, ui: &mut egui::Ui) {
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
            if let Some(doc) = &self.doc
                && let Some(p) = self.computed.as_ref().and_then(|c| c.channels())
            {
                let names = p.channel_names(&doc.motion.marker_names);
                let shown = names.get(self.channel_marker).map_or("-", String::as_str);
                ui.label("keys of");
                egui::ComboBox::from_id_salt("channel marker")
                    .selected_text(shown)
                    .show_ui(ui, |ui| {
                        for (m, name) in names.iter().enumerate() {
                            ui.selectable_value(&mut self.channel_marker, m, name);
                        }
                    })
                    .response
                    .on_hover_text("Per-channel keys: the marker (or joint) whose key frames the timeline and the error plot mark.");
            }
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
            // Per-channel keys: the chosen marker's, as key frames.
            let channel_keys = self
                .computed
                .as_ref()
                .and_then(|c| c.channels())
                .map(|p| p.keys_of(self.channel_marker));
            for &f in channel_keys.unwrap_or_default() {
                painter.line_segment(
                    [
                        egui::pos2(x(f), rect.top()),
                        egui::pos2(x(f), rect.bottom()),
                    ],
                    egui::Stroke::new(2.0, Color32::from_rgb(240, 170, 60)),
                );
            }
            if let Some(o) = self.computed.as_ref().and_then(|c| c.outcome()) {
                for (f, kind) in o.selection.kinds.iter().enumerate() {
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
            // Each foot's contacts, a strip per foot along the top: where
            // it stands on the ground in the source.
            if let Some(doc) = &self.doc {
                for (i, foot) in doc.feet.iter().enumerate().take(4) {
                    let colour = if foot.side == "right" {
                        Color32::from_rgb(80, 190, 200)
                    } else {
                        Color32::from_rgb(110, 200, 90)
                    };
                    let top = rect.top() + 1.0 + 4.0 * i as f32;
                    for &(a, b) in &foot.contacts {
                        let r = egui::Rect::from_min_max(
                            egui::pos2(x(a), top),
                            egui::pos2(x(b).max(x(a) + 1.0), top + 3.0),
                        );
                        painter.rect_filled(r, 1.0, colour);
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
        let feet = self.doc.as_ref().map_or(0, |d| d.feet.len());
        let hint = if feet > 0 {
            "key frames (orange), reference frames (purple), a foot on the ground (green: left, teal: right, along the top); drag to scrub"
        } else {
            "key frames (orange), reference frames (purple); drag to scrub"
        };
        response.on_hover_text(hint);
    }
}
