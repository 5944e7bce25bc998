//! Per-channel keys in the app (issue 29, part 2): asked with "each marker
//! its own keys" (or on a skeleton "each joint its own keys"), the engine
//! builds each channel's table in slices (with its progress bar) and
//! splits the budget; the app recovers and measures them to what the core
//! gives in one call, marks the chosen channel's keys on the timeline, and
//! its key file and glTF hold them.

use egui_kittest::Harness;
use egui_kittest::kittest::Queryable as _;
use mokey_app::doc::ChannelFit;
use mokey_app::{MokeyApp, Settings};
use mokey_core::channels::{
    ChannelCurves, ChannelTables, JointCurves, joint_tables, segment_bound,
};
use mokey_core::keyfile::{ChannelFile, JointFile};
use mokey_core::recover::Recovery;
use mokey_tests::fixture;

/// The app asking for per-channel keys at 5 % with `recovery` (and shared
/// key times if `share`), its first frames drawn.
fn per_channel_app(recovery: &str, share: bool) -> Harness<'static, MokeyApp> {
    let settings = Settings {
        per_channel: true,
        share_keys: share,
        rate: 0.05,
        recovery: recovery.to_owned(),
        ..Settings::default()
    };
    let mut h = Harness::builder()
        .with_size(eframe::egui::vec2(1280.0, 800.0))
        .build_eframe(move |_cc| MokeyApp::with_settings(settings, false));
    h.run_steps(2);
    h
}

#[test]
fn per_channel_keys_answer_in_slices_and_match_the_core() {
    let mut h = per_channel_app("cubic", false);
    h.state_mut().sliced = true;
    let name = "opensim-core/test_walking.c3d";
    h.state_mut().open_bytes("test_walking.c3d", &fixture(name));
    let (mut frames, mut saw_bar) = (0, false);
    while !h.state().computed.as_ref().is_some_and(|c| c.per_channel) {
        h.run_steps(1);
        frames += 1;
        saw_bar |= h
            .query_by_label_contains("per-marker segment costs")
            .is_some();
        assert!(frames < 5_000, "no per-channel keys in {frames} frames");
        assert!(h.state().error.is_none(), "{:?}", h.state().error);
    }
    assert!(saw_bar, "no progress bar in {frames} frames");
    // What the core gives in one call.
    let app = h.state();
    let (doc, c) = (app.doc.as_ref().unwrap(), app.computed.as_ref().unwrap());
    let frames = doc.motion.frame_count();
    let count = (0.05 * frames as f64).round() as usize;
    let tables = ChannelTables::new(&doc.motion, Recovery::Cubic, segment_bound(frames, count));
    let keys = tables.split(count * tables.channel_count());
    let curves = ChannelCurves::fit(&doc.motion, &keys, Recovery::Cubic);
    let direct = mokey_core::measure::measure(&doc.poses, &curves.positions(), count, 0);
    let p = c.channels().unwrap();
    let ChannelFit::Markers(fitted) = &p.fit else {
        panic!("a marker take's channels are its markers")
    };
    assert_eq!(*fitted, curves);
    assert_eq!(c.measures().mean_error_mm, direct.mean_error_mm);
    assert!(c.outcome().is_none());
    // The key file the menu saves holds the same curves.
    let read = ChannelFile::from_bytes(&p.file_bytes).unwrap();
    assert_eq!(read.curves, curves);
    // The glTF the menu writes plays back within f32 of what is shown.
    let e = mokey_core::export::gltf_channels(
        &doc.poses,
        fitted,
        "take",
        &mokey_core::export::Format::plain(mokey_core::export::Container::Binary),
    )
    .unwrap();
    let shown = c.measures().mean_error_mm;
    assert!((e.measures.mean_error_mm - shown).abs() < 1e-3, "{shown}");
    // The chosen marker's keys are what the timeline and plot mark.
    let first = &curves.curves[0];
    assert_eq!(p.keys_of(first.marker), first.keys.as_slice());
    // The numbers say what the keys are; the timeline offers the markers.
    h.run_steps(2);
    h.get_by_label_contains("on average");
    h.get_by_label_contains("keys of");
}

#[test]
fn a_new_rate_splits_the_tables_already_built() {
    let mut h = per_channel_app("linear", false);
    h.state_mut().open_bytes(
        "walk_free_01.trc",
        &fixture("opensim-core/walk_free_01.trc"),
    );
    h.run_steps(3);
    let total = |h: &Harness<'_, MokeyApp>| {
        h.state()
            .computed
            .as_ref()
            .and_then(|c| c.channels())
            .map(|p| p.counts().0)
    };
    // The rate counts even where the algorithm was set to aim at θ.
    h.state_mut().settings.by_threshold = true;
    h.state_mut().settings.algorithm = "cluster1".to_owned();
    h.run_steps(3);
    let before = total(&h).unwrap();
    h.state_mut().settings.rate = 0.2;
    h.run_steps(3);
    let after = total(&h).unwrap();
    assert!(after > before, "{before} keys at 5 %, {after} at 20 %");
    // Slerp moves no marker alone: asked for per-channel keys, the
    // controls turn it to cubic, and per-channel keys come.
    h.state_mut().settings.per_channel = false;
    h.state_mut().settings.recovery = "slerp".to_owned();
    h.run_steps(3);
    h.state_mut().settings.per_channel = true;
    h.run_steps(3);
    assert_eq!(h.state().settings.recovery, "cubic");
    assert!(h.state().computed.as_ref().unwrap().channels().is_some());
    // Back to pose key frames: the pipeline's outcome again.
    h.state_mut().settings.per_channel = false;
    h.run_steps(3);
    assert!(h.state().computed.as_ref().unwrap().outcome().is_some());
}

#[test]
fn a_skeletons_joints_take_their_own_keys_in_the_app_as_in_the_core() {
    // Linear is no recovery for a joint's rotation: the controls turn it
    // to cubic.
    let mut h = per_channel_app("linear", false);
    h.state_mut().sliced = true;
    h.state_mut()
        .open_bytes("backflip.bvh", &fixture("mass-snu/backflip.bvh"));
    let (mut frames, mut saw_bar) = (0, false);
    while !h.state().computed.as_ref().is_some_and(|c| c.per_channel) {
        h.run_steps(1);
        frames += 1;
        saw_bar |= h
            .query_by_label_contains("per-joint segment costs")
            .is_some();
        assert!(frames < 5_000, "no per-channel keys in {frames} frames");
        assert!(h.state().error.is_none(), "{:?}", h.state().error);
    }
    assert!(saw_bar, "no progress bar in {frames} frames");
    assert_eq!(h.state().settings.recovery, "cubic");
    let app = h.state();
    let (doc, c) = (app.doc.as_ref().unwrap(), app.computed.as_ref().unwrap());
    assert_eq!(doc.mode, mokey_core::Mode::Skeletal);
    let frames = doc.poses.frame_count();
    let count = (0.05 * frames as f64).round() as usize;
    let tables = joint_tables(&doc.poses, segment_bound(frames, count), Recovery::Cubic).unwrap();
    let keys = tables.split(count * tables.channel_count());
    let curves = JointCurves::fit(&doc.poses, keys, Recovery::Cubic);
    let direct = mokey_core::measure::measure(&doc.poses, &curves.positions(), count, 0);
    let p = c.channels().unwrap();
    let ChannelFit::Joints(fitted) = &p.fit else {
        panic!("a skeleton's channels are its joints")
    };
    assert_eq!(fitted.keys.keys, curves.keys.keys);
    assert_eq!(fitted.positions(), curves.positions());
    assert_eq!(c.measures().mean_error_mm, direct.mean_error_mm);
    // The key file the menu saves, and the glTF it writes.
    let read = JointFile::from_bytes(&p.file_bytes).unwrap();
    assert_eq!(read.curves.positions(), curves.positions());
    let e = mokey_core::export::gltf_joint_channels(
        &doc.poses,
        fitted,
        "take",
        &mokey_core::export::Format::plain(mokey_core::export::Container::Binary),
    )
    .unwrap();
    let shown = c.measures().mean_error_mm;
    assert!(
        (e.measures.mean_error_mm - shown).abs() < 1e-2 + 1e-3 * shown,
        "{shown}"
    );
    // The chooser offers each joint and the root's path.
    let names = p.channel_names(&doc.motion.marker_names);
    assert_eq!(names.len(), doc.poses.node_count() + 1);
    assert!(names[names.len() - 1].ends_with("(path)"));
    let n = doc.poses.node_count();
    assert_eq!(p.keys_of(n), curves.keys.keys[n].as_slice());
    h.run_steps(2);
    h.get_by_label_contains("keys of");
    h.get_by_label_contains("channels)");
}

#[test]
fn shared_key_times_in_the_app_are_the_cores_and_say_how_many_sets() {
    let mut h = per_channel_app("linear", true);
    h.state_mut()
        .open_bytes("walk.trc", &fixture("bmc/walk.trc"));
    let mut frames = 0;
    while !h.state().computed.as_ref().is_some_and(|c| c.share_keys) {
        h.run_steps(1);
        frames += 1;
        assert!(frames < 5_000, "no shared keys in {frames} frames");
        assert!(h.state().error.is_none(), "{:?}", h.state().error);
    }
    let app = h.state();
    let (doc, c) = (app.doc.as_ref().unwrap(), app.computed.as_ref().unwrap());
    let frames = doc.motion.frame_count();
    let count = (0.05 * frames as f64).round() as usize;
    let tables = ChannelTables::new(&doc.motion, Recovery::Linear, segment_bound(frames, count));
    let budget = count * tables.channel_count();
    let shared = tables.shared_for(budget, (&doc.motion, &doc.poses), Recovery::Linear);
    let curves = ChannelCurves::fit(&doc.motion, &shared.keys, Recovery::Linear);
    let p = c.channels().unwrap();
    let ChannelFit::Markers(fitted) = &p.fit else {
        panic!("a marker take's channels are its markers")
    };
    assert_eq!(*fitted, curves);
    let (_, channels) = p.counts();
    assert_eq!(p.key_sets(), shared.groups.len());
    assert!(p.key_sets() < channels, "{} sets", p.key_sets());
    // Below the split's error, as the core measures both.
    let alone = ChannelCurves::fit(&doc.motion, &shared.split, Recovery::Linear);
    let split = mokey_core::measure::measure(&doc.poses, &alone.positions(), count, 0);
    assert!(c.measures().mean_error_mm < split.mean_error_mm);
    h.run_steps(2);
    h.get_by_label_contains("sets for");
}
