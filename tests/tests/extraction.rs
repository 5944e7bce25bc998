//! Key frames and recovery (SPEC §3, §7–§10) on every real fixture and on
//! hand-built motions whose answers are known.

use mokey_core::extract::{self, Algorithm, FrameKind, Params, Selection};
use mokey_core::keyfile::KeyFile;
use mokey_core::measure::measure;
use mokey_core::pipeline::{self, Request, Target};
use mokey_core::pose::Poses;
use mokey_core::recover::Recovery;
use mokey_core::refine;
use mokey_tests::{motions, poses, trc_fixtures};

const MODES: [Recovery; 2] = [Recovery::Linear, Recovery::Slerp];
const CLUSTERINGS: [Algorithm; 4] = [
    Algorithm::Cluster1,
    Algorithm::Cluster2,
    Algorithm::Cluster3,
    Algorithm::Cluster4,
];

fn recover_selection(p: &Poses, s: &Selection, mode: Recovery) -> mokey_core::measure::Measures {
    let file = KeyFile::new(p, s, 1, 0.0, "mm", "test", mode, "");
    measure(p, &file.recover(), s.keyframe_count(), s.reference_count())
}

#[test]
fn every_frame_a_key_frame_recovers_exactly() {
    for name in trc_fixtures() {
        let (_, p) = poses(&name);
        let all: Vec<usize> = (0..p.frame_count()).collect();
        let s = Selection::from_keyframes(p.frame_count(), &all);
        for mode in MODES {
            let m = recover_selection(&p, &s, mode);
            assert!(
                m.max_error_mm < 1e-6,
                "{name} {mode:?}: max error {} mm at frame {}",
                m.max_error_mm,
                m.max_error_frame
            );
        }
    }
}

/// Fixtures small enough for the optimum in a debug test run, and the
/// rates tried on them.
const SMALL: [&str; 6] = [
    "opensim-core/walk_free_01.trc",
    "opensim-core/init100.trc",
    "opensim-core/hist_walk1.trc",
    "pose2sim/S00_P00_T01_BalancingTrial_0-100.trc",
    "opensim-core/std_walking2_markers.trc",
    "trc-data-reader/test_file_03.trc",
];

fn total(p: &Poses, s: &Selection, mode: Recovery) -> f64 {
    recover_selection(p, s, mode).total_error_mm
}

#[test]
fn the_optimum_is_never_beaten_at_its_count() {
    for name in SMALL {
        let (_, p) = poses(name);
        let n = p.frame_count();
        for mode in MODES {
            for rate in [0.05, 0.1] {
                let count = Target::Rate(rate).count(n).unwrap();
                let best = total(&p, &extract::optimal(&p, mode, count), mode);
                let mut rivals = vec![
                    ("uniform", extract::uniform(n, count)),
                    ("simplify", extract::simplify(&p, mode, Some(count), None)),
                    (
                        "window",
                        mokey_core::search::window_to_count(&p, mode, count).1,
                    ),
                ];
                for a in [Algorithm::Cluster1, Algorithm::Cluster2] {
                    rivals.push((
                        a.as_str(),
                        mokey_core::search::cluster_to_count(&p, a, &Params::default(), count).1,
                    ));
                }
                for (rival, s) in rivals {
                    let k = s.keyframe_count();
                    let opt = if k == count {
                        best
                    } else {
                        total(&p, &extract::optimal(&p, mode, k), mode)
                    };
                    let theirs = total(&p, &s, mode);
                    assert!(
                        opt <= theirs * (1.0 + 1e-9) + 1e-9,
                        "{name} {mode:?} {rate}: optimal {opt} > {rival} {theirs} at {k} key frames"
                    );
                }
                // Reference frames are anchors too: Cluster 3 and 4 are
                // compared with the optimum over as many anchors.
                for a in [Algorithm::Cluster3, Algorithm::Cluster4] {
                    let s =
                        mokey_core::search::cluster_to_count(&p, a, &Params::default(), count).1;
                    let anchors = s.keyframe_count() + s.reference_count();
                    let opt = total(&p, &extract::optimal(&p, mode, anchors), mode);
                    let theirs = total(&p, &s, mode);
                    assert!(
                        opt <= theirs * (1.0 + 1e-9) + 1e-9,
                        "{name} {mode:?} {rate}: optimal {opt} > {} {theirs} at {anchors} anchors",
                        a.as_str()
                    );
                }
            }
        }
    }
}

#[test]
fn the_segment_bound_does_not_change_the_optimum_on_the_fixtures() {
    for name in SMALL {
        let (_, p) = poses(name);
        let n = p.frame_count();
        let mode = Recovery::Linear;
        let unbounded = extract::SegmentCosts::new(&p, mode, n);
        for rate in [0.02, 0.05, 0.1, 0.2] {
            let count = Target::Rate(rate).count(n).unwrap();
            let bounded = extract::SegmentCosts::new(&p, mode, extract::default_bound(n, count));
            let (_, a) = bounded.optimal(count);
            let (_, b) = unbounded.optimal_within(count, n);
            assert!(
                (a - b).abs() <= 1e-9 * b.max(1.0),
                "{name} {rate}: bound {} gives {a}, no bound {b}",
                bounded.bound()
            );
        }
    }
}

#[test]
fn the_optimum_never_gets_worse_with_more_key_frames() {
    for name in SMALL {
        let (_, p) = poses(name);
        let n = p.frame_count();
        for mode in MODES {
            let table = extract::SegmentCosts::new(&p, mode, n);
            let mut last = f64::INFINITY;
            for rate in [0.02, 0.05, 0.1, 0.2, 0.5] {
                let count = Target::Rate(rate).count(n).unwrap();
                let (_, t) = table.optimal(count);
                assert!(
                    t <= last * (1.0 + 1e-12) + 1e-12,
                    "{name} {mode:?}: {t} after {last} at rate {rate}"
                );
                last = t;
            }
        }
    }
}

#[test]
fn the_threshold_search_lands_within_one_frame_where_reachable() {
    for name in SMALL {
        let (_, p) = poses(name);
        let n = p.frame_count();
        for a in CLUSTERINGS {
            for rate in [0.05, 0.1, 0.2] {
                let target = Target::Rate(rate).count(n).unwrap();
                let (theta, s) =
                    mokey_core::search::cluster_to_count(&p, a, &Params::default(), target);
                let got = s.keyframe_count();
                if got.abs_diff(target) <= 1 {
                    continue;
                }
                // Not within one: then no θ on a fine grid does better.
                let best = (0..=1800)
                    .map(|k| {
                        let params = Params {
                            threshold_deg: f64::from(k) * 0.1,
                            ..Params::default()
                        };
                        extract::cluster(&p, a, &params)
                            .keyframe_count()
                            .abs_diff(target)
                    })
                    .min()
                    .unwrap();
                assert!(
                    best >= got.abs_diff(target),
                    "{name} {a:?} {rate}: θ {theta} gives {got} for {target}, a grid θ is {best} away"
                );
            }
        }
    }
}

#[test]
fn the_window_keeps_every_frame_within_its_tolerance() {
    for name in SMALL {
        let (_, p) = poses(name);
        for mode in MODES {
            for tolerance in [0.5, 2.0, 10.0] {
                let s = mokey_core::window::window(&p, mode, tolerance);
                let m = recover_selection(&p, &s, mode);
                assert!(
                    m.max_error_mm <= tolerance * (1.0 + 1e-9),
                    "{name} {mode:?} {tolerance} mm: frame {} at {} mm",
                    m.max_error_frame,
                    m.max_error_mm
                );
                let keys = s.keyframes();
                assert!(keys.windows(2).all(|w| w[0] < w[1]));
                assert_eq!(keys.first(), Some(&0));
                assert_eq!(keys.last(), Some(&(p.frame_count() - 1)));
            }
        }
    }
}

#[test]
fn the_windows_bounds_never_change_its_key_frames() {
    // The window measures a frame again only when a bound says it may have
    // passed the tolerance (linear: through the interpolated positions;
    // slerp: down the tree); on every real take, at fixed tolerances and at
    // the tolerance a search settles on (where some frame sits right at
    // it), the key frames must be the ones measuring every frame at every
    // end gives.
    let mut borderline = 0;
    for name in trc_fixtures() {
        let (_, p) = poses(&name);
        for mode in MODES {
            let searched = mokey_tests::searched_window_tolerances(&p, mode);
            for tolerance in [0.5, 2.0].into_iter().chain(searched) {
                mokey_tests::assert_window_exact(&p, mode, tolerance, &name);
            }
            borderline += searched.len();
        }
    }
    // And on a long take with gaps that repeats itself.
    let p = tiled_walk_with_gaps();
    for mode in MODES {
        let searched = mokey_tests::searched_window_tolerances(&p, mode);
        for tolerance in [1.0].into_iter().chain(searched) {
            mokey_tests::assert_window_exact(&p, mode, tolerance, "tiled test_walking");
        }
    }
    assert!(borderline > 20, "{borderline} searched tolerances");
}

#[test]
fn the_window_search_lands_within_one_frame() {
    for name in SMALL {
        let (_, p) = poses(name);
        let n = p.frame_count();
        for mode in MODES {
            for rate in [0.05, 0.1, 0.2] {
                let target = Target::Rate(rate).count(n).unwrap();
                let (tolerance, s) = mokey_core::search::window_to_count(&p, mode, target);
                assert!(
                    s.keyframe_count().abs_diff(target) <= 1,
                    "{name} {mode:?} {rate}: {} key frames for {target} at {tolerance} mm",
                    s.keyframe_count()
                );
            }
        }
    }
}

#[test]
fn linear_refinements_shortcuts_never_change_it() {
    // Under linear recovery the refinement interpolates positions
    // reconstructed once and passes candidates a bound shows cannot win;
    // on every real take, from the window, uniform and Cluster 3 (whose
    // reference frames stay anchors), it must move the key frames exactly
    // where measuring every candidate in full moves them.
    let mut moved = 0;
    for name in trc_fixtures() {
        let (_, p) = poses(&name);
        let n = p.frame_count();
        for rate in [0.05, 0.2] {
            let count = Target::Rate(rate).count(n).unwrap_or(2);
            let (_, cluster3) = mokey_core::search::cluster_to_count(
                &p,
                Algorithm::Cluster3,
                &Params::default(),
                count,
            );
            let starts = [
                ("uniform", extract::uniform(n, count)),
                (
                    "window",
                    mokey_core::search::window_to_count(&p, Recovery::Linear, count).1,
                ),
                ("cluster3", cluster3),
            ];
            for (start, s) in starts {
                let fast = refine::refine(&p, Recovery::Linear, &s);
                let full = refine::refine_exhaustive(&p, Recovery::Linear, &s);
                assert_eq!(fast, full, "{name} {rate} from {start}");
                moved += usize::from(fast.keyframes() != s.keyframes());
            }
        }
    }
    assert!(moved > 20, "{moved} refinements moved a key frame");
}

#[test]
fn refinement_keeps_the_count_and_never_raises_the_error() {
    for name in SMALL {
        let (_, p) = poses(name);
        let n = p.frame_count();
        for mode in MODES {
            for rate in [0.05, 0.1] {
                let count = Target::Rate(rate).count(n).unwrap();
                let starts = [
                    ("uniform", extract::uniform(n, count)),
                    (
                        "window",
                        mokey_core::search::window_to_count(&p, mode, count).1,
                    ),
                    (
                        "cluster3",
                        mokey_core::search::cluster_to_count(
                            &p,
                            Algorithm::Cluster3,
                            &Params::default(),
                            count,
                        )
                        .1,
                    ),
                ];
                for (start, s) in starts {
                    let r = refine::refine(&p, mode, &s);
                    assert_eq!(r.keyframe_count(), s.keyframe_count(), "{name} {start}");
                    assert_eq!(r.reference_count(), s.reference_count(), "{name} {start}");
                    assert_eq!(r.kinds[0], s.kinds[0]);
                    assert_eq!(r.kinds[n - 1], s.kinds[n - 1]);
                    let (before, after) = (total(&p, &s, mode), total(&p, &r, mode));
                    assert!(
                        after <= before * (1.0 + 1e-9) + 1e-9,
                        "{name} {mode:?} {rate} {start}: {before} → {after}"
                    );
                    // Refined key frames are still no better than the optimum.
                    if start != "cluster3" {
                        let opt = total(&p, &extract::optimal(&p, mode, count), mode);
                        assert!(opt <= after * (1.0 + 1e-9) + 1e-9, "{name} {start}");
                    }
                }
            }
        }
    }
}

#[test]
fn refinement_reaches_the_optimum_from_a_perturbed_optimum_on_a_small_take() {
    // Near the optimum the descent must find it again: shift every interior
    // key frame of the optimum by one and refine.
    let (_, p) = poses("opensim-core/init100.trc");
    let n = p.frame_count();
    for mode in MODES {
        let opt = extract::optimal(&p, mode, 8);
        let keys = opt.keyframes();
        let shifted: Vec<usize> = keys
            .iter()
            .enumerate()
            .map(|(i, &k)| {
                if i == 0 || i + 1 == keys.len() || keys[i + 1] - k < 3 {
                    k
                } else {
                    k + 1
                }
            })
            .collect();
        let r = refine::refine(&p, mode, &Selection::from_keyframes(n, &shifted));
        let (o, got) = (total(&p, &opt, mode), total(&p, &r, mode));
        assert!(
            got <= o * 1.01,
            "{mode:?}: refined {got} against the optimum's {o}"
        );
    }
}

#[test]
fn the_threshold_search_from_a_hint_lands_as_near() {
    // The app starts the search from the last θ found; from any start it
    // must land as near the target as the search from scratch.
    for name in SMALL {
        let (_, p) = poses(name);
        let n = p.frame_count();
        for a in [Algorithm::Cluster3, Algorithm::Cluster4] {
            for rate in [0.05, 0.2] {
                let target = Target::Rate(rate).count(n).unwrap();
                let (theta, s) =
                    mokey_core::search::cluster_to_count(&p, a, &Params::default(), target);
                let gap = s.keyframe_count().abs_diff(target);
                for hint in [theta, theta * 0.3, theta * 4.0, 0.01, 170.0] {
                    let (_, h) = mokey_core::search::cluster_to_count_from(
                        &p,
                        a,
                        &Params::default(),
                        target,
                        Some(hint),
                    );
                    let got = h.keyframe_count().abs_diff(target);
                    assert!(
                        got <= gap.max(1),
                        "{name} {a:?} {rate} from {hint}: {got} away, {gap} from scratch"
                    );
                }
            }
        }
    }
}

/// test_walking repeated to 2 400 frames, its zeros read as gaps: a take
/// that repeats itself, with gaps in nearly half its frames.
fn tiled_walk_with_gaps() -> Poses {
    let motion = mokey_tests::tiled_motion_with(
        "opensim-core/test_walking.trc",
        2400,
        mokey_core::trc::ReadOptions {
            zeros_are_missing: true,
        },
    );
    let (skeleton, _) = mokey_core::Skeleton::infer(&motion);
    Poses::from_markers(&motion, &skeleton)
}

/// The clustering at θ, asserted equal to the exhaustive search's.
fn pruned_is_exhaustive(p: &Poses, algorithm: Algorithm, theta: f64, what: &str) -> Selection {
    let params = Params {
        threshold_deg: theta,
        ..Params::default()
    };
    let pruned = extract::cluster(p, algorithm, &params);
    let exhaustive = extract::cluster_exhaustive(p, algorithm, &params);
    assert_eq!(pruned, exhaustive, "{what} {algorithm:?} θ = {theta}");
    pruned
}

#[test]
fn pruning_never_changes_a_clustering() {
    // The nearest-centre search skips centres by partial sums and by two
    // triangle inequalities; on real motions, at thresholds from a handful
    // of clusters to hundreds, the result must be the exhaustive search's,
    // centres and all.
    let mut compared = 0;
    for name in SMALL {
        let (_, p) = poses(name);
        for algorithm in CLUSTERINGS {
            for theta in [0.5, 2.0, 8.0] {
                let pruned = pruned_is_exhaustive(&p, algorithm, theta, name);
                compared += usize::from(pruned.centres.len() > 10);
            }
        }
    }
    assert!(compared > 10, "the comparison wants many-centre cases");
}

#[test]
fn pruning_never_changes_a_clustering_of_repeats() {
    // A take that repeats itself, with gaps: most frames join an earlier
    // cycle's centre as reference frames, which is where the search defers
    // refreshing a moved centre's bounds (and compares the centre the last
    // frame joined in full).
    let p = tiled_walk_with_gaps();
    let mut references = 0;
    for algorithm in [
        Algorithm::Cluster1,
        Algorithm::Cluster3,
        Algorithm::Cluster4,
    ] {
        for theta in [1.0, 3.0, 8.0] {
            let pruned = pruned_is_exhaustive(&p, algorithm, theta, "tiled test_walking");
            references += pruned.reference_count();
        }
    }
    assert!(references > 5000, "{references} reference frames");
}

#[test]
fn a_centre_is_the_mean_of_its_members_even_across_half_a_turn() {
    // Bone A at 179°, 181°, 182°, 179° about z: the swings are 179° about
    // z, then 179° and 178° about −z (the short arc), so their quaternions'
    // w changes sign within the cluster. Their mean, sign-aligned, is
    // 180.25° about z: the centre must stay on it however the running sum's
    // sign falls.
    let m = motions::turns(&[0.0, 179.0, 181.0, 182.0, 179.0, 0.0]);
    let p = Poses::from_markers(&m, &motions::chain());
    let s = extract::cluster(&p, Algorithm::Cluster1, &Params::default());
    assert_eq!(s.keyframes(), vec![0, 1, 5]);
    let centre = s.centres[1].rotations[1];
    let mean = glam::DQuat::from_rotation_z(180.25f64.to_radians());
    let off = mokey_core::quat::distance_deg(centre, mean);
    assert!(off < 1e-3, "the centre is {off}° off the mean");
}

#[test]
fn a_repeated_cycle_collapses_keeps_or_references() {
    let m = motions::repeated_cycle(5, 3);
    let s = motions::chain();
    let p = Poses::from_markers(&m, &s);
    let params = Params {
        threshold_deg: 10.0,
        ..Params::default()
    };
    let n = m.frame_count();
    // Cluster 1: one key frame per distinct pose, plus the last frame.
    let c1 = extract::cluster(&p, Algorithm::Cluster1, &params);
    assert_eq!(c1.keyframes(), vec![0, 5, 10, n - 1]);
    assert_eq!(c1.reference_count(), 0);
    // Cluster 2: one key frame per change of pose.
    let c2 = extract::cluster(&p, Algorithm::Cluster2, &params);
    let changes: Vec<usize> = (0..9).map(|k| 5 * k).chain([n - 1]).collect();
    assert_eq!(c2.keyframes(), changes);
    // Cluster 3: the first cycle's key frames; repeats of the earlier
    // poses are reference frames, and those of the latest cluster's pose
    // (60°) simply join it (fig. 17: only an earlier cluster is memorised).
    let c3 = extract::cluster(&p, Algorithm::Cluster3, &params);
    assert_eq!(c3.keyframes(), vec![0, 5, 10, n - 1]);
    for f in 15..n - 1 {
        let latest_pose = f % 15 >= 10;
        match c3.kinds[f] {
            FrameKind::Reference { cluster } => {
                assert!(!latest_pose && cluster == (f % 15) / 5, "frame {f}")
            }
            FrameKind::Interpolated => assert!(latest_pose, "frame {f} should be a reference"),
            FrameKind::Key { .. } => panic!("frame {f} is a key frame"),
        }
    }
    // The references make its recovery far better than Cluster 1's.
    for mode in MODES {
        let e1 = recover_selection(&p, &c1, mode).mean_error_mm;
        let e3 = recover_selection(&p, &c3, mode).mean_error_mm;
        assert!(
            e3 < 0.75 * e1 && e1 > 10.0,
            "{mode:?}: cluster3 {e3} mm, cluster1 {e1} mm"
        );
    }
}

#[test]
fn cluster4_keeps_the_corner_where_cluster3_does_not() {
    let leg = 40;
    let m = motions::corner(leg);
    let p = Poses::from_markers(&m, &motions::chain());
    let params = Params {
        threshold_deg: 10.0,
        smoothing_hz: None,
        ..Params::default()
    };
    let anchors = |s: &Selection| -> Vec<usize> {
        (0..s.kinds.len())
            .filter(|&f| !matches!(s.kinds[f], FrameKind::Interpolated))
            .collect()
    };
    let c3 = extract::cluster(&p, Algorithm::Cluster3, &params);
    let c4 = extract::cluster(&p, Algorithm::Cluster4, &params);
    assert_eq!(
        anchors(&c3),
        vec![0, 2 * leg],
        "the pose never changes: Cluster 3 keeps only the ends"
    );
    assert!(
        anchors(&c4).iter().any(|f| f.abs_diff(leg) <= 1),
        "Cluster 4 anchors {:?} miss the corner at {leg}",
        anchors(&c4)
    );
    for mode in MODES {
        let e3 = recover_selection(&p, &c3, mode).mean_error_mm;
        let e4 = recover_selection(&p, &c4, mode).mean_error_mm;
        assert!(
            e4 < 0.1 * e3,
            "{mode:?}: cluster4 {e4} mm vs cluster3 {e3} mm"
        );
    }
}

#[test]
fn the_key_frame_file_recovers_bit_for_bit() {
    for name in SMALL {
        let (loaded, p) = poses(name);
        for algorithm in [Algorithm::Cluster3, Algorithm::Cluster4, Algorithm::Optimal] {
            for recovery in MODES {
                let request = Request {
                    algorithm,
                    target: Target::Rate(0.1),
                    params: Params::default(),
                    recovery,
                    refine: false,
                };
                let o = pipeline::run(&p, &loaded.motion, &request).unwrap();
                let bytes = &o.keyfile_bytes;
                assert_eq!(bytes.len(), o.payload_bytes);
                assert_eq!(*bytes, o.keyfile.to_bytes(), "the bytes are the file's");
                let back = KeyFile::from_bytes(bytes).unwrap();
                assert_eq!(back, o.keyfile, "{name} {algorithm:?}");
                let again = back.recover();
                assert_eq!(again.len(), o.recovered.len());
                for (a, b) in again.iter().zip(&o.recovered) {
                    assert_eq!(
                        a.to_array().map(f64::to_bits),
                        b.to_array().map(f64::to_bits),
                        "{name} {algorithm:?} {recovery:?}"
                    );
                }
                // The pipeline measures each frame as it is recovered: the
                // same measures as measuring the recovered motion after
                // (compared as printed, to the last digit: NaN marks the
                // frames without markers, and NaN is not equal to itself).
                let after = measure(
                    &p,
                    &again,
                    o.selection.keyframe_count(),
                    o.selection.reference_count(),
                );
                assert_eq!(
                    format!("{after:?}"),
                    format!("{:?}", o.measures),
                    "{name} {algorithm:?} {recovery:?}"
                );
            }
        }
    }
}

#[test]
fn recovery_in_one_pass_equals_recovery_segment_by_segment() {
    // `recover` reconstructs each anchor once and blends rows; a Segment
    // (what the optimum's costs and refinement use) reconstructs its two
    // ends itself. They must agree to the bit, reference frames included.
    let mut references = 0;
    for name in SMALL {
        let (_, p) = poses(name);
        for recovery in MODES {
            let request = Request {
                algorithm: Algorithm::Cluster3,
                target: Target::Rate(0.1),
                recovery,
                ..Request::default()
            };
            let (selection, _) = pipeline::select(&p, &request, &mut None).unwrap();
            let anchors = selection.anchors(&p);
            let n = p.node_count();
            let frames = p.frame_count();
            let all = mokey_core::recover::recover(p.rig(), frames, &anchors, recovery);
            let mut expected = vec![glam::DVec3::ZERO; frames * n];
            for w in anchors.windows(2) {
                let mut seg = mokey_core::recover::Segment::new(p.rig(), &w[0], &w[1], recovery);
                for t in w[0].frame + 1..w[1].frame {
                    seg.frame_into(t, &mut expected[t * n..(t + 1) * n]);
                }
            }
            for a in &anchors {
                p.reconstruct_into(&a.pose, &mut expected[a.frame * n..(a.frame + 1) * n]);
            }
            references += selection.reference_count();
            for (k, (a, b)) in all.iter().zip(&expected).enumerate() {
                assert_eq!(
                    a.to_array().map(f64::to_bits),
                    b.to_array().map(f64::to_bits),
                    "{name} {recovery:?} frame {} marker {}",
                    k / n,
                    k % n
                );
            }
        }
    }
    assert!(references > 0, "the test wants reference frames");
}

#[test]
fn a_broken_key_frame_file_is_an_error_not_a_panic() {
    let (loaded, p) = poses("opensim-core/walk_free_01.trc");
    let o = pipeline::run(&p, &loaded.motion, &Request::default()).unwrap();
    let bytes = o.keyfile.to_bytes();
    assert!(
        KeyFile::from_bytes(b"MOKEYKF9....")
            .unwrap_err()
            .message
            .contains("version")
    );
    assert!(KeyFile::from_bytes(b"hello").is_err());
    for cut in [9, bytes.len() / 2, bytes.len() - 1] {
        assert!(KeyFile::from_bytes(&bytes[..cut]).is_err(), "cut at {cut}");
    }
}

/// A key-frame file written by an earlier build (version 2, `MOKEYKF2`,
/// `fixtures/keyfiles/`): it reads, recovers what it recovered when it was
/// written, and converts to version 3 losslessly and smaller.
#[test]
fn version_2_key_frame_files_still_read_and_recover_what_they_did() {
    let old = mokey_tests::fixture("keyfiles/test_walking.cluster4.v2.mkf");
    assert_eq!(&old[..8], b"MOKEYKF2");
    let file = KeyFile::from_bytes(&old).unwrap();
    assert_eq!(file.counts(), (15, 559));
    assert_eq!(file.recovery, Recovery::Slerp);
    let name = "opensim-core/test_walking.trc";
    let options = mokey_core::LoadOptions {
        trc: mokey_core::trc::ReadOptions {
            zeros_are_missing: true,
        },
    };
    let loaded = mokey_core::load(name, &mokey_tests::fixture(name), None, &options).unwrap();
    let p = Poses::from_markers(&loaded.motion, &loaded.skeleton);
    let m = measure(&p, &file.recover(), 15, 559);
    // What `mokey extract --json` printed when the file was written.
    for (now, then) in [
        (m.mean_error_mm, 69.319_487_166_917_4),
        (m.max_error_mm, 223.831_269_878_995_36),
    ] {
        assert!((now - then).abs() <= 1e-9 * then, "{now} against {then}");
    }
    let new = file.to_bytes();
    assert_eq!(&new[..8], b"MOKEYKF4");
    // Version 2 did not record the source's mask: written as all present.
    let mut with_mask = file.clone();
    with_mask.presence = Some(mokey_core::presence::Presence::all(
        file.frames,
        file.rig.node_count(),
    ));
    assert_eq!(KeyFile::from_bytes(&new).unwrap(), with_mask);
    assert!(
        new.len() < old.len(),
        "version 4 is {} bytes against version 2's {}",
        new.len(),
        old.len()
    );
}

/// A version-1 file (before the skeletal mode: no rig byte) still reads,
/// as the marker rig it was: the version-2 file above without its rig byte.
#[test]
fn version_1_key_frame_files_still_read() {
    let v2 = mokey_tests::fixture("keyfiles/test_walking.cluster4.v2.mkf");
    let body = miniz_oxide::inflate::decompress_to_vec(&v2[8..]).unwrap();
    // Walk to the node count: u32 frames, f64 rate, i64 first frame, f64
    // first time, four strings, u32 nodes; the rig byte follows.
    let mut at = 4 + 8 + 8 + 8;
    for _ in 0..4 {
        let len = u32::from_le_bytes(body[at..at + 4].try_into().unwrap()) as usize;
        at += 4 + len;
    }
    at += 4;
    assert_eq!(body[at], 0, "a marker rig");
    let mut old = body.clone();
    old.remove(at);
    let mut bytes = b"MOKEYKF1".to_vec();
    bytes.extend_from_slice(&miniz_oxide::deflate::compress_to_vec(&old, 1));
    let back = KeyFile::from_bytes(&bytes).unwrap();
    assert_eq!(back, KeyFile::from_bytes(&v2).unwrap());
}

/// Version 3's counts are checked against what follows them, with the
/// byte they are at.
#[test]
fn a_version_4_file_that_contradicts_itself_is_an_error() {
    let mut file = KeyFile::from_bytes(&mokey_tests::fixture(
        "keyfiles/test_walking.cluster4.v2.mkf",
    ))
    .unwrap();
    file.presence = Some(mokey_core::presence::Presence::all(
        file.frames,
        file.rig.node_count(),
    ));
    let (keys, references) = file.counts();
    assert!(references > 0, "the test wants reference frames");
    let body = miniz_oxide::inflate::decompress_to_vec(&file.to_bytes()[8..]).unwrap();
    // The three counts (centres, anchors, key anchors) follow the rig.
    let anchors = (keys + references) as u32;
    let mut at = (0..body.len() - 12)
        .find(|&i| {
            body[i + 4..i + 8] == anchors.to_le_bytes()
                && body[i + 8..i + 12] == (keys as u32).to_le_bytes()
        })
        .unwrap();
    at += 8;
    let wrap = |body: &[u8]| {
        let mut bytes = b"MOKEYKF4".to_vec();
        bytes.extend_from_slice(&miniz_oxide::deflate::compress_to_vec(body, 1));
        KeyFile::from_bytes(&bytes)
    };
    assert_eq!(wrap(&body).unwrap(), file);
    let mut wrong = body.clone();
    wrong[at..at + 4].copy_from_slice(&(keys as u32 + 1).to_le_bytes());
    let e = wrap(&wrong).unwrap_err();
    assert!(e.message.contains("key anchors"), "{}", e.message);
    assert_eq!(e.location, mokey_core::report::Location::Byte(at as u64));
    // A reference to a centre past the last one: the first centre index
    // follows the anchors' frame gaps (a byte each here) and kinds.
    let mut wrong = body.clone();
    let kinds = at + 4 + anchors as usize;
    assert!(body[at + 4..kinds].iter().all(|&b| b < 0x80));
    wrong[kinds + anchors as usize] = 0x7f;
    let e = wrap(&wrong).unwrap_err();
    assert!(e.message.contains("out of range"), "{}", e.message);
}

mod keyfile_properties {
    use super::*;
    use proptest::prelude::*;

    /// A file of this build's version and one of version 2.
    fn valid_files() -> [Vec<u8>; 2] {
        let (loaded, p) = poses("opensim-core/exampleFormat.trc");
        let request = Request {
            algorithm: Algorithm::Cluster3,
            target: Target::Threshold(1.0),
            ..Request::default()
        };
        let v3 = pipeline::run(&p, &loaded.motion, &request)
            .expect("the pipeline runs")
            .keyfile
            .to_bytes();
        [
            v3,
            mokey_tests::fixture("keyfiles/test_walking.cluster4.v2.mkf"),
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        #[test]
        fn arbitrary_bytes_never_panic_the_key_frame_reader(bytes in proptest::collection::vec(any::<u8>(), 0..512)) {
            let _ = KeyFile::from_bytes(&bytes);
            for magic in [b"MOKEYKF2", b"MOKEYKF3"] {
                let mut with_magic = magic.to_vec();
                with_magic.extend_from_slice(&bytes);
                let _ = KeyFile::from_bytes(&with_magic);
            }
        }

        #[test]
        fn a_body_cut_short_is_an_error(at in any::<prop::sample::Index>()) {
            // Every count promises what follows it: a body cut anywhere
            // (and deflated again) must not read.
            for file in valid_files() {
                let body = miniz_oxide::inflate::decompress_to_vec(&file[8..]).expect("a valid file inflates");
                let cut = at.index(body.len());
                let mut bytes = file[..8].to_vec();
                bytes.extend_from_slice(&miniz_oxide::deflate::compress_to_vec(&body[..cut], 1));
                prop_assert!(KeyFile::from_bytes(&bytes).is_err(), "cut at {} of {}", cut, body.len());
            }
        }

        #[test]
        fn edited_bodies_read_or_err_and_recover_without_panicking(edits in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..8)) {
            // Edit the inflated body, deflate it again: the reader must
            // check what it is told, not trust it.
            for file in valid_files() {
                let mut body = miniz_oxide::inflate::decompress_to_vec(&file[8..]).expect("a valid file inflates");
                for (at, byte) in &edits {
                    let i = at.index(body.len());
                    body[i] = *byte;
                }
                let mut bytes = file[..8].to_vec();
                bytes.extend_from_slice(&miniz_oxide::deflate::compress_to_vec(&body, 1));
                if let Ok(k) = KeyFile::from_bytes(&bytes) {
                    let _ = k.recover();
                }
            }
        }
    }
}

/// The app's slider path: one segment-cost table reused over rates (and
/// rebuilt when a smaller rate needs longer segments) gives the optimum
/// every time — never worse than a fresh run.
#[test]
fn a_cached_optimum_is_the_optimum() {
    for (name, recovery) in [
        ("opensim-core/walk_free_01.trc", Recovery::Slerp),
        ("opensim-core/walk_free_01.trc", Recovery::Linear),
        ("opensim-core/hist_walk1.trc", Recovery::Linear),
    ] {
        let (loaded, p) = poses(name);
        let mut cache = None;
        for rate in [0.1, 0.05, 0.2, 0.03, 0.1] {
            {
                let request = Request {
                    algorithm: Algorithm::Optimal,
                    target: Target::Rate(rate),
                    recovery,
                    ..Request::default()
                };
                let fresh = pipeline::run(&p, &loaded.motion, &request).unwrap();
                let cached =
                    pipeline::run_cached(&p, &loaded.motion, &request, &mut cache).unwrap();
                assert_eq!(
                    fresh.measures.keyframes, cached.measures.keyframes,
                    "{name} {rate} {recovery:?}"
                );
                let (f, c) = (
                    fresh.measures.total_error_mm,
                    cached.measures.total_error_mm,
                );
                assert!(
                    c <= f * (1.0 + 1e-9) + 1e-9,
                    "{name} {rate} {recovery:?}: {c} > {f}"
                );
            }
        }
    }
}

#[test]
fn the_grid_table_holds_the_exact_costs() {
    let (_, p) = poses("opensim-core/hist_walk1.trc");
    let n = p.frame_count();
    for mode in MODES {
        let full = extract::SegmentCosts::new(&p, mode, 30);
        for stride in [2, 3, 7] {
            let grid = extract::SegmentCosts::with_stride(&p, mode, 30, stride);
            let mut seen = 0;
            for a in (0..n).step_by(stride).chain([n - 1]) {
                for b in (a + 1..n).filter(|&b| b % stride == 0 || b == n - 1) {
                    let Some(c) = grid.segment_cost(a, b) else {
                        assert!(b - a > 30 / stride * stride, "{a}-{b} missing");
                        continue;
                    };
                    let exact = full.segment_cost(a, b).unwrap();
                    assert_eq!(c, exact, "{mode:?} stride {stride}: {a}-{b}");
                    seen += 1;
                }
            }
            assert!(
                seen > n / stride,
                "{mode:?} stride {stride}: {seen} segments"
            );
        }
    }
}

#[test]
fn the_near_optimum_is_within_two_percent_of_the_optimum() {
    for name in [
        "opensim-core/walk_free_01.trc",
        "opensim-core/hist_walk1.trc",
        "bmc/walk.trc",
    ] {
        let (_, p) = poses(name);
        let n = p.frame_count();
        for mode in MODES {
            for rate in [0.02, 0.05, 0.1] {
                let count = Target::Rate(rate).count(n).unwrap();
                let bound = extract::default_bound(n, count);
                let (_, best) = extract::SegmentCosts::new(&p, mode, bound).optimal(count);
                for stride in [2, 4] {
                    let table = extract::SegmentCosts::with_stride(&p, mode, bound, stride);
                    let (grid_keys, on_grid) = table.optimal(count);
                    let (keys, near) = table.near_optimal(&p, count);
                    assert_eq!(keys.len(), grid_keys.len().max(count.min(n)), "{name}");
                    let s = Selection::from_keyframes(n, &keys);
                    let measured = total(&p, &s, mode);
                    assert!(
                        (measured - near).abs() <= 1e-6 * near.max(1.0),
                        "{name} {mode:?} {rate}: reports {near}, measures {measured}"
                    );
                    assert!(
                        near <= on_grid * (1.0 + 1e-12) + 1e-9 || grid_keys.len() < count,
                        "{name} {mode:?} {rate} stride {stride}: the passes raised {on_grid} to {near}"
                    );
                    assert!(
                        near >= best * (1.0 - 1e-9) - 1e-9 && near <= best * 1.02 + 1e-9,
                        "{name} {mode:?} {rate} stride {stride}: near {near}, optimum {best}"
                    );
                }
                // Stride 1 is the optimum itself.
                let exact = extract::SegmentCosts::with_stride(&p, mode, bound, 1);
                assert_eq!(exact.near_optimal(&p, count).1, best, "{name}");
            }
        }
    }
}

#[test]
fn a_cached_near_optimum_equals_a_fresh_one() {
    let (loaded, p) = poses("opensim-core/hist_walk1.trc");
    let mut cache = None;
    for rate in [0.05, 0.02, 0.1, 0.01, 0.05] {
        let request = Request {
            algorithm: Algorithm::NearOptimal,
            target: Target::Rate(rate),
            ..Request::default()
        };
        let fresh = pipeline::run(&p, &loaded.motion, &request).unwrap();
        let cached = pipeline::run_cached(&p, &loaded.motion, &request, &mut cache).unwrap();
        assert_eq!(
            fresh.selection.keyframes(),
            cached.selection.keyframes(),
            "{rate}"
        );
    }
}

#[test]
fn the_cost_table_in_slices_equals_the_table_at_once() {
    let (_, p) = poses("opensim-core/init100.trc");
    for mode in MODES {
        let whole = extract::SegmentCosts::new(&p, mode, 40);
        let mut builder = extract::CostsBuilder::new(&p, mode, 40);
        let mut last = builder.progress();
        assert_eq!(last, 0.0);
        while !builder.advance(&p, 7) {
            let now = builder.progress();
            assert!(
                now >= last && now <= 1.0,
                "{mode:?}: progress {last} → {now}"
            );
            last = now;
        }
        assert_eq!(builder.progress(), 1.0);
        let sliced = builder.finish().unwrap();
        for count in [3, 6, 12] {
            assert_eq!(
                sliced.optimal(count),
                whole.optimal(count),
                "{mode:?} {count}"
            );
        }
    }
}

#[test]
fn the_stepwise_search_equals_the_search_in_one_call() {
    let (loaded, p) = poses("opensim-core/walk_free_01.trc");
    for algorithm in [Algorithm::Cluster3, Algorithm::Cluster4, Algorithm::Window] {
        let request = Request {
            algorithm,
            target: Target::Rate(0.05),
            params: Params::default(),
            recovery: Recovery::Linear,
            refine: false,
        };
        let mut search = pipeline::search_for(&p, &request).unwrap();
        let mut steps = 0;
        while !search.step(&p) {
            steps += 1;
        }
        assert!(steps > 0);
        let (knob, selection) = search.finish(&p);
        let theta = algorithm.is_clustering().then_some(knob);
        let stepped = pipeline::finish(&p, &loaded.motion, &request, selection, theta);
        let direct = pipeline::run(&p, &loaded.motion, &request).unwrap();
        assert_eq!(stepped.selection, direct.selection, "{algorithm:?}");
        assert_eq!(stepped.keyfile_bytes, direct.keyfile_bytes, "{algorithm:?}");
    }
    assert!(pipeline::search_for(&p, &Request::default()).is_none());
}
