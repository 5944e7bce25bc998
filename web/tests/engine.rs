//! The engine the app talks to (in a Web Worker, a thread, or in place):
//! what it answers through the worker's JSON is what the one-call pipeline
//! answers, a newer request supersedes the one under way, and the desktop
//! app gets its answers from the engine's thread.
#![expect(clippy::unwrap_used, reason = "tests")]

use egui_kittest::Harness;
use mokey_app::engine::Engine;
use mokey_app::wire::{self, FromEngine, ToEngine};
use mokey_app::{Doc, MokeyApp, Settings};
use mokey_core::pipeline;
use mokey_tests::fixture;

/// A message as the worker sees it: through JSON, the bytes beside it.
fn through_json(message: ToEngine) -> ToEngine {
    let bytes = match &message {
        ToEngine::Open { bytes, .. } => bytes.clone(),
        _ => Vec::new(),
    };
    let mut back: ToEngine = wire::from_json(&wire::to_json(&message)).unwrap();
    if let ToEngine::Open { bytes: into, .. } = &mut back {
        *into = bytes;
    }
    back
}

fn replies(engine: &mut Engine) -> Vec<FromEngine> {
    engine
        .take_replies()
        .iter()
        .map(|r| wire::from_json(&wire::to_json(r)).unwrap())
        .collect()
}

fn open(engine: &mut Engine, name: &str, bytes: Vec<u8>, settings: &Settings) {
    engine.receive(through_json(ToEngine::Open {
        name: name.to_owned(),
        settings: settings.clone(),
        bytes,
    }));
}

fn ask(engine: &mut Engine, id: u64, settings: &Settings) {
    engine.receive(ToEngine::Ask {
        id,
        settings: settings.clone(),
    });
}

/// A real take tiled to at least `frames` frames, and its TRC's bytes.
fn tiled(fixture: &str, frames: usize) -> (mokey_core::Motion, Vec<u8>) {
    let motion = mokey_tests::tiled_motion(fixture, frames);
    let bytes = mokey_core::trc::write(&motion, &mokey_core::trc::WriteOptions::default());
    (motion, bytes.into_bytes())
}

/// The selections answered, as (id, key frames).
fn answered(replies: &[FromEngine]) -> Vec<(u64, usize)> {
    replies
        .iter()
        .filter_map(|r| match r {
            FromEngine::Selected { id, selection, .. } => {
                Some((*id, selection.selection().unwrap().keyframe_count()))
            }
            _ => None,
        })
        .collect()
}

#[test]
fn what_comes_back_through_json_is_what_the_pipeline_gives() {
    // Real captures, each algorithm family: the near-optimum (a table),
    // a clustering aimed at a rate (a θ search), a clustering by θ,
    // uniform with refinement, the optimum with slerp; markers and a
    // skeleton. The selection the engine sends, recovered by the app, is
    // the one-call pipeline's to the byte of the key-frame file.
    let cases = [
        ("opensim-core/test_walking.trc", Settings::default()),
        (
            "bmc/walk.trc",
            Settings {
                algorithm: "cluster4".to_owned(),
                rate: 0.1,
                ..Settings::default()
            },
        ),
        (
            "mass-snu/walk.bvh",
            Settings {
                algorithm: "cluster3".to_owned(),
                by_threshold: true,
                threshold_deg: 12.5,
                ..Settings::default()
            },
        ),
        (
            "kineticstoolkit/kinematics_tennis_serve.c3d",
            Settings {
                algorithm: "uniform".to_owned(),
                refine: true,
                ..Settings::default()
            },
        ),
        (
            "opensim-core/hist_walk1.trc",
            Settings {
                algorithm: "optimal".to_owned(),
                recovery: "slerp".to_owned(),
                ..Settings::default()
            },
        ),
    ];
    for (id, (name, settings)) in (1..).zip(cases) {
        let bytes = fixture(name);
        let mut engine = Engine::default();
        open(&mut engine, name, bytes.clone(), &settings);
        engine.receive(through_json(ToEngine::Ask {
            id,
            settings: settings.clone(),
        }));
        engine.run();
        let got = replies(&mut engine);
        let Some(FromEngine::Selected {
            id: answered,
            selection,
            theta,
            refined,
            ..
        }) = got
            .iter()
            .find(|r| matches!(r, FromEngine::Selected { .. }))
        else {
            panic!("{name}: no selection in {got:?}");
        };
        assert_eq!(*answered, id, "{name}");
        let doc = Doc::load(name, &bytes, &settings).unwrap();
        let request = settings.request();
        let direct = pipeline::run(&doc.poses, &doc.motion, &request).unwrap();
        let outcome = pipeline::finish_with(
            &doc.poses,
            &doc.motion,
            &request,
            selection.selection().unwrap(),
            *theta,
            *refined,
        );
        assert_eq!(outcome.selection, direct.selection, "{name}");
        assert_eq!(outcome.threshold_deg, direct.threshold_deg, "{name}");
        assert_eq!(outcome.keyfile_bytes, direct.keyfile_bytes, "{name}");
        assert!(
            matches!(got.last(), Some(FromEngine::Progress { bars, sweep: None }) if bars.is_empty()),
            "{name}: the bars are not cleared at the end: {:?}",
            got.last()
        );
    }
}

#[test]
fn a_newer_request_supersedes_the_one_under_way() {
    // The near-optimum on a 6 000-frame take: one short slice of its
    // table, then the user moves the rate. Only the newer request is
    // answered, and at its own count.
    let (motion, bytes) = tiled("bmc/static_run.trc", 6_000);
    let settings = Settings::default();
    let mut engine = Engine::default();
    open(&mut engine, "x4.trc", bytes, &settings);
    ask(&mut engine, 1, &settings);
    assert!(engine.step(1.0), "the table is not done in a millisecond");
    let first = replies(&mut engine);
    assert!(
        first
            .iter()
            .any(|r| matches!(r, FromEngine::Progress { bars, .. }
            if bars.iter().any(|b| b.text.starts_with("segment costs")))),
        "no table bar: {first:?}"
    );
    let newer = Settings {
        rate: 0.02,
        ..settings
    };
    ask(&mut engine, 2, &newer);
    engine.run();
    let frames = motion.frame_count();
    assert_eq!(
        answered(&replies(&mut engine)),
        vec![(2, pipeline::Target::Rate(0.02).count(frames).unwrap())]
    );
}

#[test]
fn the_same_request_again_takes_over_the_work_under_way() {
    // The worker begins on the page's first example with the default
    // settings (id 0) before the app exists; the app's own request for the
    // same thing comes later. The work under way becomes the app's: a
    // clustering's θ search goes on from the run it had reached (a newer,
    // different request starts its own), and the one answer comes under
    // the app's id.
    let settings = Settings {
        algorithm: "cluster4".to_owned(),
        rate: 0.05,
        ..Settings::default()
    };
    let (_, bytes) = tiled("bmc/walk.trc", 6_000);
    let mut engine = Engine::default();
    open(&mut engine, "walk.trc", bytes.clone(), &settings);
    ask(&mut engine, 0, &settings);
    let run = |replies: &[FromEngine]| {
        replies.iter().rev().find_map(|r| match r {
            FromEngine::Progress { bars, .. } => bars.iter().find_map(|b| {
                let rest = b.text.strip_prefix("θ search: run ")?;
                rest.split(',').next()?.parse::<usize>().ok()
            }),
            _ => None,
        })
    };
    let mut before = 0;
    while before < 3 {
        assert!(engine.step(1.0), "the search is done before its third run");
        before = run(&replies(&mut engine)).unwrap_or(before);
    }
    open(&mut engine, "walk.trc", bytes, &settings);
    ask(&mut engine, 3, &settings);
    assert!(engine.step(1.0));
    let after = run(&replies(&mut engine)).unwrap();
    assert!(
        after > before,
        "the search began again: run {before} → {after}"
    );
    engine.run();
    let got = answered(&replies(&mut engine));
    assert_eq!(
        got.iter().map(|a| a.0).collect::<Vec<_>>(),
        vec![3],
        "{got:?}"
    );
}

#[test]
fn a_request_that_cannot_run_is_answered_with_why() {
    let settings = Settings {
        algorithm: "uniform".to_owned(),
        rate: 1.5,
        ..Settings::default()
    };
    let mut engine = Engine::default();
    open(
        &mut engine,
        "hist_walk1.trc",
        fixture("opensim-core/hist_walk1.trc"),
        &settings,
    );
    engine.receive(ToEngine::Ask { id: 9, settings });
    engine.run();
    let failed: Vec<_> = replies(&mut engine)
        .into_iter()
        .filter(|r| matches!(r, FromEngine::Failed { .. }))
        .collect();
    assert_eq!(failed.len(), 1, "{failed:?}");
    let FromEngine::Failed { id, message } = &failed[0] else {
        unreachable!()
    };
    assert_eq!(*id, 9);
    assert!(message.contains("rate"), "{message}");
}

#[test]
fn the_desktop_app_is_answered_from_the_engine_thread() {
    let mut h = Harness::builder()
        .with_size(eframe::egui::vec2(1280.0, 800.0))
        .build_eframe(|cc| {
            MokeyApp::with_settings(Settings::default(), false).off_thread(&cc.egui_ctx)
        });
    let bytes = fixture("opensim-core/test_walking.trc");
    h.state_mut().open_bytes("test_walking.trc", &bytes);
    let mut frames = 0;
    while h.state().computed.is_none() {
        h.run_steps(1);
        std::thread::sleep(std::time::Duration::from_millis(5));
        frames += 1;
        assert!(frames < 4_000, "no answer from the engine's thread");
        assert!(h.state().error.is_none(), "{:?}", h.state().error);
    }
    let request = Settings::default().request();
    let doc = h.state().doc.as_ref().unwrap();
    let direct = pipeline::run(&doc.poses, &doc.motion, &request).unwrap();
    let got = &h.state().computed.as_ref().unwrap().outcome().unwrap();
    assert_eq!(got.keyfile_bytes, direct.keyfile_bytes);
    // A take for "Similar takes" when the thread is idle is answered too,
    // with the key poses the core finds.
    let other = fixture("opensim-core/dataWithBlanksForMissingMarkers.trc");
    h.state_mut().add_to_library("blanks.trc", other.clone());
    let mut frames = 0;
    while h.state().library.pending > 0 {
        h.run_steps(1);
        std::thread::sleep(std::time::Duration::from_millis(5));
        frames += 1;
        assert!(frames < 4_000, "no key poses from the engine's thread");
    }
    let loaded = mokey_core::load(
        "blanks.trc",
        &other,
        None,
        &mokey_core::LoadOptions::default(),
    )
    .unwrap();
    let (poses, _, _) = loaded.poses(None).unwrap();
    let (got, want) = (
        &h.state().library.takes[0].take,
        mokey_core::similar::key_poses(&poses),
    );
    assert_eq!(got.frames, want.frames);
    // Bit for bit where the file has the sample; missing either way.
    let bits = |t: &mokey_core::similar::TakePoses| -> Vec<Option<[u64; 3]>> {
        t.positions
            .iter()
            .map(|p| p.is_finite().then(|| p.to_array().map(f64::to_bits)))
            .collect()
    };
    assert!(bits(got) == bits(&want), "the key poses differ");
}

#[test]
fn the_same_file_opened_again_keeps_the_table_under_way() {
    // What the worker does with the page's first example: it begins with
    // the default settings before the app asks; the app then opens the same
    // file and asks, and the table goes on from where it was.
    let bytes = fixture("bmc/static_run.trc");
    let settings = Settings::default();
    let mut engine = Engine::default();
    open(&mut engine, "static_run.trc", bytes.clone(), &settings);
    ask(&mut engine, 0, &settings);
    assert!(engine.step(5.0));
    let done_before = table_share(&replies(&mut engine)).unwrap();
    assert!(done_before > 0.0 && done_before < 1.0, "{done_before}");
    open(&mut engine, "static_run.trc", bytes, &settings);
    ask(&mut engine, 1, &settings);
    engine.step(2.0);
    let next = replies(&mut engine);
    let resumed = table_share(&next).unwrap();
    assert!(
        resumed >= done_before,
        "restarted: {resumed} after {done_before}"
    );
    engine.run();
    let answered: Vec<u64> = replies(&mut engine)
        .iter()
        .filter_map(|r| match r {
            FromEngine::Selected { id, .. } => Some(*id),
            _ => None,
        })
        .collect();
    assert_eq!(answered, vec![1]);
}

/// The share of the segment-cost table done, from the last bar about it.
fn table_share(replies: &[FromEngine]) -> Option<f32> {
    replies.iter().rev().find_map(|r| match r {
        FromEngine::Progress { bars, .. } => bars
            .iter()
            .find(|b| b.text.starts_with("segment costs"))
            .map(|b| b.fraction),
        _ => None,
    })
}
