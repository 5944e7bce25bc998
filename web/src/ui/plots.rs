//! The small plots under the 3D view: error per frame, κ and τ, rate-distortion; and their grid.

use eframe::egui::{self, Color32};
use mokey_core::extract::Algorithm;

use crate::app::MokeyApp;

/// Grid steps for the small plots, each dividing the next so that no two
/// labels crowd each other: a labelled step of 1, 2 or 5 × 10ⁿ at least
/// `labelled` times `base` (egui_plot's 8-point minimum spacing, in plot
/// units; it shows a label only where its step is 60 points wide on x and
/// 20 on y), the largest step of 1, 2, 2.5 or 5 × 10ⁿ below it that divides
/// it, and the finest 1, 2 or 5 × 10ⁿ of at least `base` that divides that
/// (or that step itself). egui_plot's own spacer multiplies by 10, so on a
/// plot 150 points high over 0–75 mm its labelled step was 100 and only 0
/// had a label.
pub(crate) fn grid_steps(base: f64, labelled: f64) -> [f64; 3] {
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
pub(crate) fn grid_label(
    mark: egui_plot::GridMark,
    _range: &std::ops::RangeInclusive<f64>,
) -> String {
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
pub(crate) fn small_plot(id: &str) -> egui_plot::Plot<'static> {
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

pub(crate) fn sweep_colour(a: Algorithm) -> Color32 {
    match a {
        Algorithm::Cluster3 => Color32::from_rgb(200, 120, 60),
        Algorithm::Cluster4 => Color32::from_rgb(220, 70, 70),
        Algorithm::Uniform => Color32::from_rgb(130, 130, 130),
        Algorithm::Simplify => Color32::from_rgb(90, 160, 220),
        Algorithm::Window => Color32::from_rgb(170, 110, 210),
        _ => Color32::from_rgb(80, 190, 110),
    }
}

impl MokeyApp {
    pub(crate) fn plots_ui(&mut self, ui: &mut egui::Ui) {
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
                    .measures()
                    .per_frame_mm
                    .iter()
                    .enumerate()
                    .filter(|(_, e)| e.is_finite())
                    .map(|(f, e)| [f as f64, *e])
                    .collect();
                // Per-channel keys: the chosen marker's.
                let frames = match c.channels() {
                    Some(p) => p.keys_of(self.channel_marker).to_vec(),
                    None => c
                        .outcome()
                        .map(|o| o.selection.keyframes())
                        .unwrap_or_default(),
                };
                let k = frames.iter().map(|&f| [f as f64, 0.0]).collect();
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
                100.0 * c.measures().keyframe_rate,
                c.measures().mean_error_mm,
            ]
        });
        let sweeping = self.sweep_asked.is_some();
        let sweep_progress = self.sweep_progress;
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
}

#[cfg(test)]
mod tests {
    use super::{grid_label, grid_steps};

    #[test]
    pub(crate) fn grid_steps_nest_and_leave_room_for_labels() {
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
    pub(crate) fn grid_labels_keep_the_decimals_their_step_needs() {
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
