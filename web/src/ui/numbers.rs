//! The numbers: key frames, errors, warnings, timings.

use eframe::egui::{self, RichText};

use crate::app::MokeyApp;
use crate::doc::ChannelFit;

impl MokeyApp {
    pub(crate) fn numbers_ui(&self, ui: &mut egui::Ui) {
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
        for bar in &self.progress {
            ui.add(egui::ProgressBar::new(bar.fraction).text(bar.text.as_str()));
        }
        if let Some(asked) = self.asked.as_ref().filter(|a| !a.answered) {
            let elapsed = (crate::platform::now_ms() - asked.started_ms) / 1e3;
            ui.horizontal(|ui| {
                ui.spinner();
                ui.label(format!("computing... {elapsed:.1} s"));
            });
        }
        if let Some(c) = &self.computed {
            let m = c.measures();
            let channels = c.channels();
            // The raw positions as f32: frames × markers × 12 bytes.
            let raw_bytes = doc.motion.frame_count() * doc.motion.marker_count() * 12;
            egui::Grid::new("numbers").num_columns(2).show(ui, |ui| {
                if let Some(p) = channels {
                    let (keys, count) = p.counts();
                    let what = match p.fit {
                        ChannelFit::Markers(_) => "markers",
                        ChannelFit::Joints(_) => "channels",
                    };
                    ui.label("Keys per channel")
                        .on_hover_text("Each marker (or each joint's rotation and the root's path) its own key frames: the mean over the channels, the budget split where the keys save the most error.");
                    ui.label(format!(
                        "{} on average ({keys} in all, {count} {what})",
                        m.keyframes,
                    ));
                    ui.end_row();
                    if c.share_keys {
                        ui.label("Key times")
                            .on_hover_text("The distinct sets of key times: channels that move together share one where that recovers better at the same glTF size.");
                        ui.label(format!("{} sets for {count} {what}", p.key_sets()));
                        ui.end_row();
                    }
                } else {
                    ui.label("Key frames");
                    ui.label(format!("{}", m.keyframes));
                    ui.end_row();
                    ui.label("Reference frames");
                    ui.label(format!("{}", m.reference_frames));
                    ui.end_row();
                }
                ui.label("Key-frame rate");
                ui.label(format!("{:.2} %", 100.0 * m.keyframe_rate));
                ui.end_row();
                if let Some(t) = c.outcome().and_then(|o| o.threshold_deg) {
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
                    if let Some((source, recovered)) = c.skate {
                        ui.label("Foot skate")
                            .on_hover_text("The share of a foot marker's frame pairs near the ground (5 cm) in which it moves faster than 0.5 m/s horizontally: the recovery's, then the source's.");
                        ui.label(format!(
                            "{:.1} % (source {:.1} %)",
                            100.0 * recovered,
                            100.0 * source
                        ));
                        ui.end_row();
                    }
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
                    c.payload_bytes(),
                    raw_bytes,
                    raw_bytes as f64 / c.payload_bytes().max(1) as f64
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
}
