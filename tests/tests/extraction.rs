//! Key frames and recovery (SPEC §3, §7–§10) on every real fixture and on
//! hand-built motions whose answers are known.

use mokey_core::extract::{self, Algorithm, FrameKind, Params, Selection};
use mokey_core::pipeline::Target;
use mokey_core::pose::Poses;
use mokey_core::recover::Recovery;
use mokey_core::refine;
use mokey_tests::{
    CLUSTERINGS, RECOVERIES, SMALL_FIXTURES, motions, poses, recover_selection, total_error,
    trc_fixtures,
};

#[test]
fn every_frame_a_key_frame_recovers_exactly() {
    for name in trc_fixtures() {
        let (_, p) = poses(&name);
        let all: Vec<usize> = (0..p.frame_count()).collect();
        let s = Selection::from_keyframes(p.frame_count(), &all);
        for mode in RECOVERIES {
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

#[test]
fn the_threshold_search_lands_within_one_frame_where_reachable() {
    for name in SMALL_FIXTURES {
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
    for name in SMALL_FIXTURES {
        let (_, p) = poses(name);
        for mode in RECOVERIES {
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
        for mode in RECOVERIES {
            let searched = mokey_tests::searched_window_tolerances(&p, mode);
            for tolerance in [0.5, 2.0].into_iter().chain(searched) {
                mokey_tests::assert_window_exact(&p, mode, tolerance, &name);
            }
            borderline += searched.len();
        }
    }
    // And on a long take with gaps that repeats itself.
    let p = tiled_walk_with_gaps();
    for mode in RECOVERIES {
        let searched = mokey_tests::searched_window_tolerances(&p, mode);
        for tolerance in [1.0].into_iter().chain(searched) {
            mokey_tests::assert_window_exact(&p, mode, tolerance, "tiled test_walking");
        }
    }
    assert!(borderline > 20, "{borderline} searched tolerances");
}

#[test]
fn the_window_search_lands_within_one_frame() {
    for name in SMALL_FIXTURES {
        let (_, p) = poses(name);
        let n = p.frame_count();
        for mode in RECOVERIES {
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
    for name in SMALL_FIXTURES {
        let (_, p) = poses(name);
        let n = p.frame_count();
        for mode in RECOVERIES {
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
                    let (before, after) = (total_error(&p, &s, mode), total_error(&p, &r, mode));
                    assert!(
                        after <= before * (1.0 + 1e-9) + 1e-9,
                        "{name} {mode:?} {rate} {start}: {before} → {after}"
                    );
                    // Refined key frames are still no better than the optimum.
                    if start != "cluster3" {
                        let opt = total_error(&p, &extract::optimal(&p, mode, count), mode);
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
    for mode in RECOVERIES {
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
        let (o, got) = (total_error(&p, &opt, mode), total_error(&p, &r, mode));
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
    for name in SMALL_FIXTURES {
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
    for name in SMALL_FIXTURES {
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
    for mode in RECOVERIES {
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
    for mode in RECOVERIES {
        let e3 = recover_selection(&p, &c3, mode).mean_error_mm;
        let e4 = recover_selection(&p, &c4, mode).mean_error_mm;
        assert!(
            e4 < 0.1 * e3,
            "{mode:?}: cluster4 {e4} mm vs cluster3 {e3} mm"
        );
    }
}
