//! The menu bar: Open, the examples, export.

use std::sync::Arc;

use eframe::egui::{self, RichText};

use mokey_core::export::{Container, ExportError, Format};

use crate::app::MokeyApp;
use crate::doc::{ChannelFit, Keys};
use crate::examples::EXAMPLES;
use crate::platform;
use crate::view::UpAxis;

impl MokeyApp {
    pub(crate) fn menu_bar_ui(&mut self, ui: &mut egui::Ui) {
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
            ui.menu_button("Export", |ui| self.export_menu_ui(ui));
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

    pub(crate) fn export_menu_ui(&mut self, ui: &mut egui::Ui) {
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
            let missing = doc.motion.missing_count();
            if missing > 0 {
                ui.checkbox(&mut self.settings.export_fill_gaps, "fill gaps")
                    .on_hover_text(format!(
                        "Write the {missing} samples the source does not have, filled by the recovery (else they stay blank, as in the source)."
                    ));
            }
            let fill = self.settings.export_fill_gaps;
            let (file, label, bytes, recovered, exportable, hint) = match &c.keys {
                Keys::Pose(o) => (
                    format!("{stem}.keys"),
                    "Key-frame file (.keys)",
                    &o.keyfile_bytes,
                    if fill {
                        o.recovered.clone()
                    } else {
                        o.recovered_as_source()
                    },
                    ExportError::check(o.keyfile.recovery, o.keyfile.rig.local),
                    "One node per marker (or the joint tree, for slerp on a skeleton) and an animation holding only the key frames, for Blender, three.js and game engines (metres, +Y up).",
                ),
                Keys::Channels(p) => (
                    format!("{stem}.mkc"),
                    "Per-channel key file (.mkc)",
                    &p.file_bytes,
                    if fill {
                        p.recovered.clone()
                    } else {
                        p.as_source.clone()
                    },
                    Ok(()),
                    "One node per marker (or the joint tree), each channel with its own key frames, for Blender, three.js and game engines (metres, +Y up).",
                ),
            };
            if ui.button(label).clicked() {
                platform::save(&file, bytes.clone());
                ui.close();
            }
            if ui.button("Recovered motion (.trc)").clicked() {
                let recovered = doc.motion.with_positions(recovered);
                let text =
                    mokey_core::trc::write(&recovered, &mokey_core::trc::WriteOptions::default());
                platform::save(&format!("{stem}_recovered.trc"), text.into_bytes());
                ui.close();
            }
            let button = ui
                .add_enabled(
                    exportable.is_ok(),
                    egui::Button::new("Key frames as glTF (.glb)"),
                )
                .on_hover_text(hint)
                .on_disabled_hover_text(
                    exportable.err().map_or_else(String::new, |e| e.to_string()),
                );
            if button.clicked() {
                let format = Format::plain(Container::Binary);
                let written = match &c.keys {
                    Keys::Pose(o) => mokey_core::export::gltf(
                        &doc.poses,
                        &o.keyfile,
                        &o.recovered,
                        &stem,
                        &format,
                    ),
                    Keys::Channels(p) => match &p.fit {
                        ChannelFit::Markers(curves) => {
                            mokey_core::export::gltf_channels(&doc.poses, curves, &stem, &format)
                        }
                        ChannelFit::Joints(curves) => mokey_core::export::gltf_joint_channels(
                            &doc.poses, curves, &stem, &format,
                        ),
                    },
                };
                match written {
                    Ok(e) => platform::save(&format!("{stem}.glb"), e.bytes),
                    Err(e) => self.error = Some(format!("{}: {e}", doc.name)),
                }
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
}
