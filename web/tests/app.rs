//! The real app under egui_kittest, with no GPU: load a fixture, move the
//! knobs, see the numbers answer; a bad file shows the reader's error and
//! keeps the motion already loaded.
#![expect(clippy::unwrap_used, reason = "tests")]

use egui_kittest::Harness;
use egui_kittest::kittest::Queryable as _;
use mokey_app::{MokeyApp, Settings};
use mokey_core::recover::Recovery;
use mokey_tests::fixture;

fn harness(settings: Settings) -> Harness<'static, MokeyApp> {
    let mut h = Harness::builder()
        .with_size(eframe::egui::vec2(1280.0, 800.0))
        .build_eframe(move |_cc| MokeyApp::with_settings(settings, false));
    h.run_steps(2);
    h
}

fn open(h: &mut Harness<'static, MokeyApp>, name: &str) {
    let bytes = fixture(name);
    let file = name.rsplit('/').next().unwrap().to_owned();
    h.state_mut().open_bytes(&file, &bytes);
    h.run_steps(3);
}

fn keyframes(h: &Harness<'static, MokeyApp>) -> usize {
    h.state().computed.as_ref().unwrap().measures().keyframes
}

/// Runs frames until `done`, failing past `limit`; returns how many ran
/// and whether a widget whose label contains `label` showed in any.
fn run_until(
    h: &mut Harness<'static, MokeyApp>,
    label: &str,
    limit: usize,
    done: impl Fn(&MokeyApp) -> bool,
) -> (usize, bool) {
    let (mut frames, mut seen) = (0, false);
    while !done(h.state()) {
        h.run_steps(1);
        frames += 1;
        seen |= h.query_by_label_contains(label).is_some();
        assert!(
            frames < limit,
            "not done in {limit} frames (watching {label:?})"
        );
    }
    (frames, seen)
}

#[test]
fn the_threshold_changes_the_key_frame_count() {
    let settings = Settings {
        algorithm: "cluster3".to_owned(),
        by_threshold: true,
        threshold_deg: 5.0,
        ..Settings::default()
    };
    let mut h = harness(settings);
    open(&mut h, "opensim-core/hist_walk1.trc");
    let before = keyframes(&h);
    // The count is on screen.
    h.get_by_label(&before.to_string());
    // Move the θ slider through accessibility, as a user's keyboard would.
    h.get_by_role_and_label(eframe::egui::accesskit::Role::Slider, "θ (°)")
        .set_value_accesskit(20.0);
    h.run_steps(3);
    assert_eq!(h.state().settings.threshold_deg, 20.0);
    let after = keyframes(&h);
    assert!(
        after < before,
        "θ 5° gave {before} key frames, θ 20° {after}"
    );
    h.get_by_label(&after.to_string());
    assert!(h.state().status().contains(&format!("{after} key frames")));
}

#[test]
fn slerp_and_linear_give_different_errors() {
    let settings = Settings {
        algorithm: "uniform".to_owned(),
        rate: 0.05,
        ..Settings::default()
    };
    let mut h = harness(settings);
    open(&mut h, "mass-snu/backflip.bvh");
    let linear = h
        .state()
        .computed
        .as_ref()
        .unwrap()
        .measures()
        .mean_error_mm;
    h.get_by_label("slerp").click();
    h.run_steps(3);
    assert_eq!(h.state().settings.recovery(), Recovery::Slerp);
    let slerp = h
        .state()
        .computed
        .as_ref()
        .unwrap()
        .measures()
        .mean_error_mm;
    assert!(
        (slerp - linear).abs() > 1e-3,
        "linear {linear} mm, slerp {slerp} mm"
    );
    // The error shown is the new one.
    h.get_by_label(&format!("{slerp:.2} mm"));
}

#[test]
fn cubic_recovery_answers_with_a_fraction_of_the_linear_error() {
    let settings = Settings {
        rate: 0.05,
        recovery: "linear".to_owned(),
        ..Settings::default()
    };
    let mut h = harness(settings);
    open(&mut h, "opensim-core/test_walking.trc");
    let error = |h: &Harness<'_, MokeyApp>| {
        h.state()
            .computed
            .as_ref()
            .map(|c| (c.request.recovery, c.measures().mean_error_mm))
    };
    let (recovery, linear) = error(&h).unwrap();
    assert_eq!(recovery, Recovery::Linear);
    h.get_by_label("cubic").click();
    run_until(&mut h, "cubic", 5_000, |a| {
        a.computed
            .as_ref()
            .is_some_and(|c| c.request.recovery == Recovery::Cubic)
    });
    let (_, cubic) = error(&h).unwrap();
    assert!(cubic < 0.5 * linear, "linear {linear} mm, cubic {cubic} mm");
    h.get_by_label(&format!("{cubic:.2} mm"));
    // The key frames go out as glTF with cubic recovery too: the menu's
    // export, on what the app computed, with CUBICSPLINE channels whose
    // error, as written, is the one shown.
    let app = h.state();
    let (doc, c) = (app.doc.as_ref().unwrap(), app.computed.as_ref().unwrap());
    let e = mokey_core::export::gltf(
        &doc.poses,
        &c.outcome().unwrap().keyfile,
        &c.outcome().unwrap().recovered,
        "take",
        &mokey_core::export::Format::plain(mokey_core::export::Container::Binary),
    )
    .unwrap();
    let text = String::from_utf8_lossy(&e.bytes);
    assert!(text.contains("CUBICSPLINE"));
    assert!((e.measures.mean_error_mm - cubic).abs() < 0.01 + 1e-3 * cubic);
}

#[test]
fn a_bad_file_shows_the_error_and_keeps_the_motion() {
    let mut h = harness(Settings::default());
    open(&mut h, "opensim-core/walk_free_01.trc");
    let frames = h.state().doc.as_ref().unwrap().poses.frame_count();
    let good = String::from_utf8(fixture("opensim-core/walk_free_01.trc")).unwrap();
    // A frame number that is not one, on the first data row.
    let lines: Vec<&str> = good.lines().collect();
    let names = lines.iter().position(|l| l.starts_with("Frame#")).unwrap();
    let first_data = names
        + lines[names..]
            .iter()
            .position(|l| l.starts_with(|c: char| c.is_ascii_digit()))
            .unwrap();
    let mut broken: Vec<String> = lines.iter().map(|l| (*l).to_owned()).collect();
    broken[first_data] = format!("x{}", broken[first_data]);
    h.state_mut()
        .open_bytes("broken.trc", broken.join("\n").as_bytes());
    h.run_steps(2);
    let error = h.state().error.clone().unwrap();
    assert!(error.starts_with("broken.trc: line"), "{error}");
    h.get_by_label_contains("broken.trc: line");
    let doc = h.state().doc.as_ref().unwrap();
    assert_eq!(doc.name, "walk_free_01.trc");
    assert_eq!(doc.poses.frame_count(), frames);
}

#[test]
fn every_bundled_example_opens() {
    let mut h = harness(Settings {
        algorithm: "uniform".to_owned(),
        ..Settings::default()
    });
    for ex in mokey_app::examples::EXAMPLES {
        h.state_mut().open_bytes(ex.file_name, ex.bytes());
        h.run_steps(2);
        assert!(
            h.state().error.is_none(),
            "{}: {:?}",
            ex.file_name,
            h.state().error
        );
        assert!(h.state().computed.is_some(), "{}", ex.file_name);
    }
}

#[test]
fn the_default_precomputes_in_slices_with_a_progress_bar() {
    // The default (the near-optimum) on a 1 500-frame take: the segment
    // costs take several frames of about 20 ms each, with a progress bar,
    // and the result follows (from the count's own table); the higher
    // rates are then answered at once, the lower ones once the whole table
    // (built after the answer) is in, and then every rate from 2 % up at
    // once, each as the one-call pipeline answers it.
    let mut h = harness(Settings::default());
    h.state_mut().sliced = true;
    let bytes = fixture("bmc/static_run.trc");
    h.state_mut().open_bytes("static_run.trc", &bytes);
    h.run_steps(1);
    assert!(h.state().computed.is_none(), "not done in one frame");
    h.run_steps(1);
    h.get_by_label_contains("segment costs (once per file");
    let (frames, _) = run_until(&mut h, "segment costs", 5_000, |a| a.computed.is_some());
    // The first answer's own table: two frames at least (the bar above
    // showed in the second); the whole one below takes several.
    assert!(frames >= 1, "{} frames: no slicing seen", frames + 2);
    let k5 = keyframes(&h);
    assert_eq!(k5, 75); // 5 % of 1 500
    for (rate, count) in [(0.1, 150), (0.02, 30), (0.05, 75), (0.03, 45)] {
        h.state_mut().settings.rate = rate;
        if rate == 0.02 {
            let (frames, _) = run_until(&mut h, "segment costs", 5_000, |a| {
                a.computed
                    .as_ref()
                    .is_some_and(|c| c.measures().keyframes == count)
            });
            assert!(
                frames > 1,
                "the whole table in {frames} frame(s): no slicing seen"
            );
        } else {
            h.run_steps(2);
        }
        assert_eq!(keyframes(&h), count, "{rate} is answered at once");
        let request = h.state().settings.request();
        let doc = h.state().doc.as_ref().unwrap();
        let direct = mokey_core::pipeline::run(&doc.poses, &doc.motion, &request).unwrap();
        let got = &h.state().computed.as_ref().unwrap().outcome().unwrap();
        assert_eq!(
            got.selection.keyframes(),
            direct.selection.keyframes(),
            "{rate}"
        );
    }
    // Slerp needs its own table; back on cubic (the default), the first
    // one is kept.
    h.state_mut().settings.recovery = "slerp".to_owned();
    h.run_steps(1);
    // While the new table is built, the last result stays on screen.
    let shown = h.state().computed.as_ref().map(|c| c.request.recovery);
    assert_eq!(shown, Some(Recovery::Cubic), "the last result is kept");
    let (frames, bar) = run_until(&mut h, "segment costs", 5_000, |a| {
        a.computed
            .as_ref()
            .is_some_and(|c| c.request.recovery == Recovery::Slerp)
    });
    assert!(
        frames > 2 && bar,
        "slerp answered in {frames} frames: no table built"
    );
    h.state_mut().settings.recovery = "cubic".to_owned();
    h.run_steps(2);
    let c = h.state().computed.as_ref().unwrap();
    assert_eq!(
        c.request.recovery,
        Recovery::Cubic,
        "cubic answered at once"
    );
}

#[test]
fn a_clustering_searches_its_threshold_across_frames() {
    // Cluster 3 at 5 % on a 6 000-frame take (static_run four times): the θ
    // search runs one clustering after another across frames, and lands
    // where the one-call pipeline lands.
    let settings = Settings {
        algorithm: "cluster3".to_owned(),
        rate: 0.05,
        ..Settings::default()
    };
    let request = settings.request();
    let mut h = harness(settings);
    h.state_mut().sliced = true;
    // The 1 500-frame take four times over, as TRC text.
    let motion = mokey_tests::tiled_motion("bmc/static_run.trc", 6_000);
    let bytes = mokey_core::trc::write(&motion, &mokey_core::trc::WriteOptions::default());
    h.state_mut()
        .open_bytes("static_run_x4.trc", bytes.as_bytes());
    h.run_steps(1);
    let (frames, saw_search) = run_until(&mut h, "θ search: run", 5_000, |a| a.computed.is_some());
    assert!(saw_search, "no search line in {} frames", frames + 1);
    let doc = h.state().doc.as_ref().unwrap();
    let direct = mokey_core::pipeline::run(&doc.poses, &doc.motion, &request).unwrap();
    let got = &h.state().computed.as_ref().unwrap().outcome().unwrap();
    assert_eq!(got.selection.keyframes(), direct.selection.keyframes());
    assert_eq!(got.threshold_deg, direct.threshold_deg);
    assert_eq!(got.measures.mean_error_mm, direct.measures.mean_error_mm);
}

#[test]
fn the_sweep_runs_in_slices_with_a_progress_bar() {
    // As on the web (no threads): the rate-distortion sweep advances
    // ~20 ms per frame and ends with every algorithm at every rate.
    let mut h = harness(Settings::default());
    h.state_mut().sliced = true;
    open(&mut h, "opensim-core/test_walking.trc");
    for _ in 0..200 {
        if h.state().computed.is_some() {
            break;
        }
        h.run_steps(1);
    }
    assert!(h.state().computed.is_some());
    h.get_by_label("compute").click();
    h.run_steps(1);
    let mut frames = 1;
    while h.state().sweep.is_empty() {
        h.run_steps(1);
        frames += 1;
        assert!(frames < 20_000, "the sweep never finished");
    }
    let sweep = &h.state().sweep;
    assert_eq!(sweep.len(), 24, "6 algorithms × 4 rates");
    assert!(sweep.iter().all(|p| p.mean_error_mm.is_finite()));
    assert!(frames > 2, "{frames} frames: not sliced");
}

#[test]
fn refinement_runs_in_slices_and_matches_the_pipeline() {
    let settings = Settings {
        algorithm: "uniform".to_owned(),
        rate: 0.05,
        refine: true,
        ..Settings::default()
    };
    let request = settings.request();
    assert!(request.refine);
    let mut h = harness(settings);
    h.state_mut().sliced = true;
    let bytes = fixture("bmc/static_run.trc");
    h.state_mut().open_bytes("static_run.trc", &bytes);
    let (frames, saw_bar) = run_until(&mut h, "refining key frames", 5_000, |a| {
        a.computed.is_some()
    });
    assert!(saw_bar, "no progress bar in {frames} frames");
    let doc = h.state().doc.as_ref().unwrap();
    let direct = mokey_core::pipeline::run(&doc.poses, &doc.motion, &request).unwrap();
    let got = &h.state().computed.as_ref().unwrap().outcome().unwrap();
    assert_eq!(got.selection, direct.selection);
    assert_eq!(got.keyfile_bytes, direct.keyfile_bytes);
}

#[test]
fn the_plots_keep_their_room_and_every_control_is_on_screen() {
    // At 1280 × 800 the bottom panel keeps its default height once a file
    // is open (it used to shrink to the timeline of the empty first frames,
    // leaving plots a few pixels high and cut off at the window's edge),
    // and the rate plot's button stays inside the window.
    let mut h = harness(Settings::default());
    open(&mut h, "opensim-core/hist_walk1.trc");
    run_until(&mut h, "Key frames", 400, |app| app.computed.is_some());
    h.run_steps(3);
    let window = eframe::egui::Rect::from_min_size(
        eframe::egui::Pos2::ZERO,
        eframe::egui::vec2(1280.0, 800.0),
    );
    let compute = h.get_by_label("compute").rect();
    assert!(window.contains_rect(compute), "compute at {compute:?}");
    for title in [
        "error per frame (mm)",
        "root curvature κ and torsion τ (1/m)",
    ] {
        let label = h.get_by_label(title).rect();
        let below = window.bottom() - label.bottom();
        assert!(below >= 140.0, "{title}: {below} px for its plot");
    }
    let rate = h.get_by_label_contains("key-frame rate (%)").rect();
    assert!(window.contains_rect(rate), "rate plot title at {rate:?}");
}

#[test]
fn the_curvature_plot_follows_the_low_pass_cut_off() {
    let settings = Settings {
        algorithm: "cluster4".to_owned(),
        by_threshold: true,
        threshold_deg: 5.0,
        ..Settings::default()
    };
    let mut h = harness(settings);
    open(&mut h, "opensim-core/hist_walk1.trc");
    let geometry = |h: &Harness<'static, MokeyApp>, hz: Option<f64>| {
        let doc = h.state().doc.as_ref().unwrap();
        let params = mokey_core::extract::Params {
            smoothing_hz: hz,
            ..mokey_core::extract::Params::default()
        };
        let (kappa, tau) = mokey_core::extract::root_geometry(&doc.poses, &params);
        (doc.kappa == kappa && doc.tau == tau, kappa)
    };
    assert!(
        geometry(&h, Some(2.0)).0,
        "κ/τ at load are the default cut-off's"
    );
    // Move the cut-off as a user's keyboard would: the plot's κ and τ are
    // then the ones Cluster 4 uses with the new cut-off, not the old ones.
    h.get_by_role_and_label(eframe::egui::accesskit::Role::Slider, "cutoff (Hz)")
        .set_value_accesskit(8.0);
    h.run_steps(3);
    assert_eq!(h.state().settings.smoothing_hz, 8.0);
    let (same, at_8) = geometry(&h, Some(8.0));
    assert!(same, "κ/τ follow the 8 Hz cut-off");
    assert_ne!(at_8, geometry(&h, Some(2.0)).1, "the cut-off changes κ");
    // Off: the raw path's.
    h.get_by_label("low-pass the root path").click();
    h.run_steps(3);
    assert!(!h.state().settings.smoothing);
    assert!(geometry(&h, None).0, "κ/τ follow the low-pass switched off");
}

#[test]
fn a_tolerance_gives_the_fewest_key_frames_within_it() {
    // The third choice beside θ and the rate: max error, on the default
    // (the single pass); the recovery as shown is within it, and a looser
    // tolerance needs fewer key frames.
    let settings = Settings {
        by_tolerance: true,
        tolerance_mm: 2.0,
        ..Settings::default()
    };
    let mut h = harness(settings);
    open(&mut h, "opensim-core/test_walking.trc");
    run_until(&mut h, "θ search", 400, |a| a.computed.is_some());
    h.run_steps(1);
    assert!(
        h.query_all_by_label_contains("max error (mm)")
            .next()
            .is_some(),
        "no tolerance slider"
    );
    let worst = |h: &Harness<'static, MokeyApp>| {
        let c = h.state().computed.as_ref().unwrap();
        c.measures().worst.unwrap().error_mm
    };
    assert!(worst(&h) <= 2.0, "{}", worst(&h));
    let tight = keyframes(&h);
    h.state_mut().settings.tolerance_mm = 10.0;
    run_until(&mut h, "θ search", 400, |a| {
        a.computed
            .as_ref()
            .is_some_and(|c| c.measures().worst.unwrap().error_mm > 2.0)
    });
    assert!(worst(&h) <= 10.0);
    assert!(keyframes(&h) < tight, "{} against {tight}", keyframes(&h));
    // Guarding the hands and feet holds the feet to a quarter of it.
    let loose = keyframes(&h);
    h.get_by_label("guard hands and feet").click();
    run_until(&mut h, "θ search", 400, |a| {
        a.computed
            .as_ref()
            .is_some_and(|c| !c.request.weights.is_empty())
    });
    assert!(keyframes(&h) > loose, "{} against {loose}", keyframes(&h));
}

#[test]
fn contact_keys_put_key_frames_where_the_feet_land_and_lift() {
    // A walk: its feet's contacts are on the timeline (the document holds
    // them) and the foot skate among the numbers; the "contact keys" box
    // puts a key frame at every contact's first and last frame, at the
    // same count.
    let mut h = harness(Settings::default());
    open(&mut h, "opensim-core/hist_walk1.trc");
    run_until(&mut h, "θ search", 400, |a| a.computed.is_some());
    h.run_steps(1);
    let events = {
        let doc = h.state().doc.as_ref().unwrap();
        assert_eq!(doc.feet.len(), 2);
        mokey_core::contact::events(&doc.feet, doc.poses.frame_count())
    };
    assert!(events.len() >= 8, "{events:?}");
    assert!(
        h.query_by_label_contains("Foot skate").is_some(),
        "no skate row"
    );
    let keys = |h: &Harness<'static, MokeyApp>| {
        h.state()
            .computed
            .as_ref()
            .unwrap()
            .outcome()
            .unwrap()
            .selection
            .keyframes()
    };
    let before = keys(&h);
    assert!(!events.iter().all(|e| before.contains(e)));
    h.get_by_label("contact keys").click();
    run_until(&mut h, "θ search", 400, |a| {
        a.computed.as_ref().is_some_and(|c| c.request.contact_keys)
    });
    let after = keys(&h);
    assert!(
        events.iter().all(|e| after.contains(e)),
        "{after:?} {events:?}"
    );
    assert_eq!(after.len(), before.len());
}

#[test]
fn similar_takes_rank_the_walks_first_and_say_what_was_not_read() {
    // A gait-lab walk open; two walks, a backflip and a broken file
    // brought in: the panel lists the walks first, the backflip as not
    // compared (its joints' names share nothing with the markers), and the
    // broken file among those not read.
    let mut h = harness(Settings::default());
    open(&mut h, "opensim-core/std_walking2_markers.trc");
    for name in [
        "mass-snu/backflip.bvh",
        "opensim-core/test_walking.c3d",
        "opensim-core/dataWithBlanksForMissingMarkers.trc",
    ] {
        let file = name.rsplit('/').next().unwrap();
        h.state_mut().add_to_library(file, fixture(name));
    }
    h.state_mut()
        .add_to_library("broken.trc", b"PathFileType\t4\n".to_vec());
    run_until(&mut h, "reading", 400, |a| a.library.pending == 0);
    assert_eq!(h.state().library.takes.len(), 3);
    assert_eq!(h.state().library.failed.len(), 1);
    h.get_by_label("Similar takes").click();
    h.run_steps(2);
    assert!(h.query_by_label_contains("test_walking.c3d").is_some());
    assert!(h.query_by_label_contains("1 not read").is_some());
    assert!(
        h.query_by_label_contains("share fewer than 3 bones")
            .is_some(),
        "the backflip is said to be not compared"
    );
    let app = h.state_mut();
    let poses = std::sync::Arc::clone(&app.doc.as_ref().unwrap().poses);
    let ranked = app.library.ranking(&poses).to_vec();
    let names: Vec<&str> = ranked
        .iter()
        .map(|(i, _)| app.library.takes[*i].name.as_str())
        .collect();
    assert_eq!(names[2], "backflip.bvh", "{names:?}");
    assert!(ranked[0].1.distance_deg.unwrap() <= ranked[1].1.distance_deg.unwrap());
    assert_eq!(ranked[2].1.distance_deg, None);
}
