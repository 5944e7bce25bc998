//! The optimum and the near-optimum (SPEC §8) on real fixtures: never
//! beaten at its count, never worse with more key frames, its tables
//! (bounded, cached, gridded, built in slices) equal to the exact ones,
//! and the near-optimum within 2 % of it.

use mokey_core::extract::{self, Algorithm, Params, Selection};
use mokey_core::pipeline::{self, Request, Target};
use mokey_core::recover::Recovery;
use mokey_tests::{RECOVERIES, SMALL_FIXTURES, poses, skeletal, total_error};

#[test]
fn the_optimum_is_never_beaten_at_its_count() {
    for name in SMALL_FIXTURES {
        let (_, p) = poses(name);
        let n = p.frame_count();
        for mode in RECOVERIES {
            for rate in [0.05, 0.1] {
                let count = Target::Rate(rate).count(n).unwrap();
                let best = total_error(&p, &extract::optimal(&p, mode, count), mode);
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
                        total_error(&p, &extract::optimal(&p, mode, k), mode)
                    };
                    let theirs = total_error(&p, &s, mode);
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
                    let opt = total_error(&p, &extract::optimal(&p, mode, anchors), mode);
                    let theirs = total_error(&p, &s, mode);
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
    for name in SMALL_FIXTURES {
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
    for name in SMALL_FIXTURES {
        let (_, p) = poses(name);
        let n = p.frame_count();
        for mode in RECOVERIES {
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
    for mode in RECOVERIES {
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
        for mode in RECOVERIES {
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
                    let measured = total_error(&p, &s, mode);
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
fn the_near_optimum_from_its_count_s_own_table_equals_the_whole_table_s() {
    // A run from nothing builds the count's own table (`TableNeed::first`:
    // the same grid, a shorter bound); the app's slider keeps the whole
    // one. Both must give the same key frames, every recovery, on a marker
    // take with gaps, a long one and a skeleton (local rotations).
    for (name, rig) in [
        ("opensim-core/test_walking.trc", poses as fn(&str) -> _),
        ("bmc/static_run.trc", poses),
        ("mass-snu/walk.bvh", skeletal),
    ] {
        let (loaded, p) = rig(name);
        for mode in RECOVERIES {
            let mut shorter = 0;
            for rate in [0.03, 0.05, 0.1] {
                let request = Request {
                    algorithm: Algorithm::NearOptimal,
                    target: Target::Rate(rate),
                    recovery: mode,
                    ..Request::default()
                };
                let need = pipeline::table_need(&request, &p).unwrap();
                let first = need.first();
                let count = Target::Rate(rate).count(p.frame_count()).unwrap();
                assert_eq!(first.bound, extract::default_bound(p.frame_count(), count));
                shorter += usize::from(first.bound < need.bound);
                let table = |n: pipeline::TableNeed| {
                    extract::SegmentCosts::with_stride(&p, n.recovery, n.bound, n.stride)
                };
                let whole = table(need).near_optimal(&p, count).0;
                assert_eq!(
                    table(first).near_optimal(&p, count).0,
                    whole,
                    "{name} {mode:?} {rate}"
                );
                // And what a run from nothing answers.
                let fresh = pipeline::run(&p, &loaded.motion, &request).unwrap();
                assert_eq!(fresh.selection.keyframes(), whole, "{name} {mode:?} {rate}");
            }
            assert!(shorter > 0, "{name} {mode:?}: no rate had a shorter table");
        }
    }
}

#[test]
fn the_cost_table_in_slices_equals_the_table_at_once() {
    let (_, p) = poses("opensim-core/init100.trc");
    for mode in RECOVERIES {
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
            contact_keys: false,
            weights: mokey_core::weights::Weights::default(),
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
