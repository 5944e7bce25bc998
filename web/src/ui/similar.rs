//! "Similar takes": the open file against other takes the user brings,
//! ranked by their key poses (thesis §7.1.4; `mokey similar`).

use std::sync::Arc;

use eframe::egui::{self, RichText};

use crate::app::MokeyApp;
use crate::platform;

impl MokeyApp {
    pub(crate) fn similar_ui(&mut self, ui: &mut egui::Ui) {
        egui::CollapsingHeader::new("Similar takes")
            .default_open(!self.library.takes.is_empty())
            .show(ui, |ui| self.similar_body_ui(ui));
    }

    fn similar_body_ui(&mut self, ui: &mut egui::Ui) {
        ui.horizontal_wrapped(|ui| {
            #[cfg(not(target_arch = "wasm32"))]
            if ui
                .button("Folder…")
                .on_hover_text("Every capture under a folder (TRC, C3D, BVH, HTR).")
                .clicked()
            {
                platform::pick_folder(Arc::clone(&self.library_inbox), ui.ctx().clone());
            }
            if ui
                .button("Add takes…")
                .on_hover_text("Captures to compare the open file with (or drop several at once).")
                .clicked()
            {
                platform::pick_files(Arc::clone(&self.library_inbox), ui.ctx().clone());
            }
            if !self.library.takes.is_empty() && ui.button("Clear").clicked() {
                self.library.clear();
            }
        });
        let lib = &mut self.library;
        if lib.takes.is_empty() && lib.pending == 0 {
            ui.label(
                RichText::new(
                    "Bring other takes (drop several files at once) to rank them by how like this one they are: by their key poses, on the bones they share by name.",
                )
                .weak(),
            );
        }
        if lib.pending > 0 {
            ui.horizontal(|ui| {
                ui.spinner();
                ui.label(format!("reading {} takes", lib.pending));
            });
        }
        let Some(doc) = &self.doc else { return };
        if lib.takes.is_empty() {
            return;
        }
        let poses = Arc::clone(&doc.poses);
        let ranked = lib.ranking(&poses).to_vec();
        let shown = lib.query_poses().unwrap_or(0);
        let apart = ranked
            .iter()
            .filter(|(_, c)| c.distance_deg.is_none())
            .count();
        ui.label(format!(
            "{} key poses here, against {} takes{}",
            shown,
            lib.takes.len(),
            if apart > 0 {
                format!(
                    " ({apart} share fewer than {} bones by name with it: not compared)",
                    mokey_core::similar::MIN_SHARED_BONES
                )
            } else {
                String::new()
            }
        ));
        egui::Grid::new("similar takes")
            .striped(true)
            .num_columns(3)
            .show(ui, |ui| {
                ui.strong("distance");
                ui.strong("bones");
                ui.strong("take");
                ui.end_row();
                for (i, c) in &ranked {
                    let t = &lib.takes[*i];
                    ui.label(c.distance_deg.map_or_else(|| "—".to_owned(), |d| format!("{d:.1}°")));
                    ui.label(c.shared_bones.to_string());
                    ui.label(&t.name).on_hover_text(format!(
                        "{} key poses of {} frames; mean angle between the shared bones of the nearest key poses, both ways",
                        t.take.pose_count(),
                        t.take.frame_count
                    ));
                    ui.end_row();
                }
            });
        if !lib.failed.is_empty() {
            egui::CollapsingHeader::new(format!("{} not read", lib.failed.len())).show(ui, |ui| {
                for (name, e) in &lib.failed {
                    ui.label(format!("{name}: {e}"));
                }
            });
        }
    }
}
