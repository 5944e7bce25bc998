//! The 3D view: the original and the recovered skeletons, the camera.

use eframe::egui::{self, Color32};
use glam::DVec3;

use crate::app::MokeyApp;
use crate::render::{Scene, SceneCallback};
use crate::view::{self};

impl MokeyApp {
    pub(crate) fn view3d_ui(&mut self, ui: &mut egui::Ui) {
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
            .map(|c| &c.recovered()[f * n..(f + 1) * n]);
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
