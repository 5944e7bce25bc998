//! Reduction to a tolerance (issue 27, part 1) on real captures: every
//! frame of the recovery, as the key-frame file gives it back, is within
//! the tolerance; the exact minimum is the minimum (an exhaustive search
//! over every key set of short excerpts says so) and never more than the
//! single pass; the single pass on the frame's mean is the window's own.

use mokey_core::extract::Selection;
use mokey_core::measure::{Measures, Norm};
use mokey_core::recover::Recovery;
use mokey_core::tolerance::{Bound, fewest, opening_window, single_pass};
use mokey_tests::{excerpt, poses, recover_selection};

const FIXTURES: [&str; 5] = [
    "opensim-core/test_walking.trc",
    "mass-snu/backflip.bvh",
    "kineticstoolkit/kinematics_tennis_serve.c3d",
    "bmc/Gait.c3d",
    "opensim-core/hist_walk1.trc",
];

/// The recovery's error under `norm`: its worst sample, or its worst
/// frame's mean.
fn worst(m: &Measures, norm: Norm) -> f64 {
    match norm {
        Norm::Worst => m.worst.map_or(0.0, |w| w.error_mm),
        Norm::Mean => m.max_error_mm,
    }
}

#[test]
fn every_frame_is_within_the_tolerance_and_the_minimum_is_at_most_the_single_pass() {
    for name in FIXTURES {
        let (_, p) = poses(name);
        for recovery in [Recovery::Cubic, Recovery::Linear] {
            for (tolerance, norm) in [(2.0, Norm::Worst), (10.0, Norm::Worst), (2.0, Norm::Mean)] {
                let once = single_pass(&p, recovery, &Bound::new(tolerance, norm), &[]);
                let m = recover_selection(&p, &once.selection, recovery);
                assert!(
                    worst(&m, norm) <= tolerance,
                    "{name} {recovery:?} {norm:?} {tolerance}: the single pass recovers at {}",
                    worst(&m, norm)
                );
                if name.ends_with("backflip.bvh") || name.ends_with("test_walking.trc") {
                    let least = fewest(&p, recovery, &Bound::new(tolerance, norm), &[]);
                    let m = recover_selection(&p, &least.selection, recovery);
                    assert!(
                        worst(&m, norm) <= tolerance,
                        "{name} {recovery:?}: the minimum"
                    );
                    let (k, k1) = (
                        least.selection.keyframe_count(),
                        once.selection.keyframe_count(),
                    );
                    assert!(k <= k1, "{name} {recovery:?} {norm:?}: {k} > {k1}");
                    assert!(
                        k1 as f64 <= 1.15 * k as f64,
                        "{name} {recovery:?} {norm:?} {tolerance}: the single pass {k1} against {k}"
                    );
                }
            }
        }
    }
}

#[test]
fn the_minimum_is_what_trying_every_key_set_finds() {
    // 14 frames: every set of key frames holding the first and the last
    // (4 096), each recovered through the key-frame file and measured.
    for (name, from) in [
        ("opensim-core/test_walking.trc", 300),
        ("kineticstoolkit/kinematics_tennis_serve.c3d", 500),
        ("opensim-core/hist_walk1.trc", 100),
    ] {
        let p = excerpt(name, from, 14);
        for recovery in [Recovery::Linear, Recovery::Cubic] {
            for (tolerance, norm) in [(1.0, Norm::Worst), (4.0, Norm::Worst), (1.0, Norm::Mean)] {
                let mut best = usize::MAX;
                for mask in 0u32..1 << 12 {
                    let mut keys = vec![0];
                    keys.extend((0..12).filter(|b| mask & (1 << b) != 0).map(|b| b + 1));
                    keys.push(13);
                    if keys.len() >= best {
                        continue;
                    }
                    let s = Selection::from_keyframes(14, &keys);
                    if worst(&recover_selection(&p, &s, recovery), norm) <= tolerance {
                        best = keys.len();
                    }
                }
                let least = fewest(&p, recovery, &Bound::new(tolerance, norm), &[]);
                assert_eq!(
                    least.selection.keyframe_count(),
                    best,
                    "{name} {recovery:?} {norm:?} {tolerance}"
                );
            }
        }
    }
}

#[test]
fn on_the_experiment_motions_the_single_pass_finds_the_minimum_count() {
    // The target: at 1, 2, 5, 10 mm on the worst marker, in the
    // default mode with the default recovery, the single pass within
    // 1.15x of the exact minimum (measured: equal on all 16).
    for (name, zeros) in [
        ("bmc/static_run.trc", false),
        ("opensim-core/test_walking.trc", true),
        ("mass-snu/backflip.bvh", false),
        ("kineticstoolkit/kinematics_tennis_serve.c3d", false),
    ] {
        let options = mokey_core::LoadOptions {
            trc: mokey_core::trc::ReadOptions {
                zeros_are_missing: zeros,
            },
        };
        let bytes = mokey_tests::fixture(name);
        let loaded = mokey_core::load(name, &bytes, None, &options).expect("loads");
        let (p, _, _) = loaded.poses(None).expect("the default mode");
        for mm in [1.0, 2.0, 5.0, 10.0] {
            let least = fewest(&p, Recovery::Cubic, &Bound::new(mm, Norm::Worst), &[]);
            let once = single_pass(&p, Recovery::Cubic, &Bound::new(mm, Norm::Worst), &[]);
            let (k, k1) = (
                least.selection.keyframe_count(),
                once.selection.keyframe_count(),
            );
            assert!(
                k <= k1 && k1 as f64 <= 1.15 * k as f64,
                "{name} {mm} mm: {k1} against {k}"
            );
            for s in [&least.selection, &once.selection] {
                let worst = worst(&recover_selection(&p, s, Recovery::Cubic), Norm::Worst);
                assert!(worst <= mm, "{name} {mm}: {worst}");
            }
        }
    }
}

#[test]
fn the_opening_window_on_the_frame_mean_is_the_window() {
    // Two ways to one answer: the tolerance module's fast check (running
    // sums, a witness frame, an exact confirmation) and the window's
    // bounded one.
    for name in FIXTURES {
        let (_, p) = poses(name);
        for tolerance in [1.0, 5.0] {
            let once = opening_window(
                &p,
                Recovery::Linear,
                &Bound::new(tolerance, Norm::Mean),
                &[],
            );
            let window = mokey_core::window::window(&p, Recovery::Linear, tolerance);
            assert_eq!(once.selection, window, "{name} {tolerance}");
        }
    }
}

/// Every capture among the fixtures (TRC, C3D, BVH), by path.
fn every_capture() -> Vec<String> {
    let mut out = Vec::new();
    let root = mokey_tests::fixtures_dir();
    for dir in std::fs::read_dir(&root).into_iter().flatten().flatten() {
        for file in std::fs::read_dir(dir.path())
            .into_iter()
            .flatten()
            .flatten()
        {
            let name = file.file_name().to_string_lossy().into_owned();
            if [".trc", ".c3d", ".bvh"].iter().any(|e| name.ends_with(e)) {
                out.push(format!("{}/{name}", dir.file_name().to_string_lossy()));
            }
        }
    }
    out.sort();
    out
}

#[test]
fn on_every_fixture_every_sample_recovers_within_the_tolerance() {
    // The product's path (the default mode, the key-frame file, its
    // recovery measured) at 1, 2, 5 and 10 mm on the worst marker, by
    // the default's single pass; the exact minimum on the first 300
    // frames (markers), never more key frames than the single pass.
    let captures = every_capture();
    assert!(captures.len() >= 25, "{captures:?}");
    for name in &captures {
        let (loaded, markers) = poses(name);
        let (p, _, _) = loaded.poses(None).expect("the default mode");
        for recovery in [Recovery::Cubic, Recovery::Linear] {
            for mm in [1.0, 2.0, 5.0, 10.0] {
                let request = mokey_core::pipeline::Request {
                    target: mokey_core::pipeline::Target::MaxError {
                        mm,
                        norm: Norm::Worst,
                    },
                    recovery,
                    ..mokey_core::pipeline::Request::default()
                };
                let o = mokey_core::pipeline::run(&p, &loaded.motion, &request).expect("runs");
                let worst = o.measures.worst.map_or(0.0, |w| w.error_mm);
                assert!(worst <= mm, "{name} {recovery:?} {mm} mm: {worst}");
                let frames = markers.frame_count().min(300);
                if mm == 2.0 && frames >= 3 {
                    let cut = excerpt(name, 0, frames);
                    let least = fewest(&cut, recovery, &Bound::new(mm, Norm::Worst), &[]);
                    let once = single_pass(&cut, recovery, &Bound::new(mm, Norm::Worst), &[]);
                    let m = recover_selection(&cut, &least.selection, recovery);
                    assert!(worst_of(&m) <= mm, "{name} {recovery:?}: the minimum");
                    assert!(
                        least.selection.keyframe_count() <= once.selection.keyframe_count(),
                        "{name}"
                    );
                }
            }
        }
    }
}

fn worst_of(m: &Measures) -> f64 {
    worst(m, Norm::Worst)
}

#[test]
fn weights_hold_each_marker_to_the_tolerance_over_its_weight() {
    // The end-effector preset on captures with hands and feet named three
    // ways: every guarded marker's every sample within tolerance / 4, the
    // rest within the tolerance, at the cost of key frames; a
    // weight of 0 leaves a marker out.
    use mokey_core::pipeline::{Request, Target, run};
    use mokey_core::weights::{ENDS_WEIGHT, Weights, ends};
    let mut more = 0;
    for (name, hands_and_feet) in [
        ("kineticstoolkit/kinematics_tennis_serve.c3d", 12),
        ("opensim-core/test_walking.trc", 10),
        ("pose2sim/S00_P00_T01_BalancingTrial_0-100.trc", 10),
        ("mass-snu/backflip.bvh", 10),
    ] {
        let (loaded, _) = poses(name);
        let (p, _, _) = loaded.poses(None).expect("the default mode");
        let guarded = ends(&p);
        let names = p.skeleton().names();
        assert_eq!(
            guarded.len(),
            hands_and_feet,
            "{name}: {:?}",
            guarded.iter().map(|&m| &names[m]).collect::<Vec<_>>()
        );
        let mm = 4.0;
        let request = |weights: Weights| Request {
            target: Target::MaxError {
                mm,
                norm: Norm::Worst,
            },
            weights,
            ..Request::default()
        };
        let plain = run(&p, &loaded.motion, &request(Weights::default())).expect("runs");
        let weights = Weights::parse("ends").expect("reads");
        let o = run(&p, &loaded.motion, &request(weights)).expect("runs");
        let (k, k0) = (
            o.selection.keyframe_count(),
            plain.selection.keyframe_count(),
        );
        assert!(k >= k0, "{name}: {k} against {k0}");
        more += usize::from(k > k0);
        let source = p.originals();
        let n = p.node_count();
        for (m, marker) in names.iter().enumerate() {
            let bound = if guarded.contains(&m) {
                mm / ENDS_WEIGHT
            } else {
                mm
            };
            let worst = (0..p.frame_count())
                .map(|f| (f * n + m, f))
                .filter(|(i, _)| source[*i].is_finite())
                .map(|(i, _)| source[i].distance(o.recovered[i]) * p.mm_per_unit())
                .fold(0.0, f64::max);
            assert!(
                worst <= bound,
                "{name} {marker}: {worst} mm against {bound}"
            );
        }
        // A weight of 0: the marker may go past the tolerance.
        let free = Weights::parse(&format!("{}=0", names[guarded[0]])).expect("reads");
        let o = run(&p, &loaded.motion, &request(free)).expect("runs");
        assert!(
            o.selection.keyframe_count() <= plain.selection.keyframe_count(),
            "{name}"
        );
    }
    assert!(
        more >= 3,
        "guarding the ends cost key frames on {more} captures"
    );
    // Unknown names and weights off a tolerance are refused.
    let (loaded, p) = poses("opensim-core/test_walking.trc");
    let bad = Request {
        target: Target::MaxError {
            mm: 2.0,
            norm: Norm::Worst,
        },
        weights: Weights::parse("NOSE=2").expect("reads"),
        ..Request::default()
    };
    let e = run(&p, &loaded.motion, &bad)
        .expect_err("no NOSE")
        .to_string();
    assert!(e.contains("NOSE") && e.contains("weights"), "{e}");
    let off = Request {
        weights: Weights::parse("ends").expect("reads"),
        ..Request::default()
    };
    assert!(run(&p, &loaded.motion, &off).is_err());
}
