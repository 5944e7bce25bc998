//! Per-channel key times (issue 29, part 1): the Lagrange split hits the
//! budget exactly, is never below the exact allocation (which is the
//! least error there is), and is within 1.05× of it on real excerpts; a
//! still marker keeps its two keys while a moving one takes the rest.

use mokey_core::Motion;
use mokey_core::channels::ChannelTables;
use mokey_core::recover::Recovery;
use mokey_tests::poses;

/// Frames `from .. from + frames` of a fixture's motion.
fn excerpt(name: &str, from: usize, frames: usize) -> Motion {
    let (loaded, _) = poses(name);
    mokey_tests::excerpt_motion(&loaded.motion, from, frames)
}

#[test]
fn the_split_hits_the_budget_and_is_within_five_percent_of_the_exact_allocation() {
    for (name, from, frames) in [
        ("opensim-core/test_walking.trc", 200, 120),
        ("opensim-core/walk_free_01.trc", 0, 73),
        ("kineticstoolkit/kinematics_tennis_serve.c3d", 500, 100),
    ] {
        let motion = excerpt(name, from, frames);
        for mode in [Recovery::Linear, Recovery::Cubic] {
            let tables = ChannelTables::new(&motion, mode, 64);
            let channels = tables.channel_count();
            assert!(channels > 10, "{name}: {channels} channels");
            for per_channel in [4, 8, 16] {
                let budget = per_channel * channels;
                let split = tables.split(budget);
                let exact = tables.exact(budget);
                assert_eq!(split.total_keys(), budget, "{name} {mode:?}");
                assert_eq!(exact.total_keys(), budget, "{name} {mode:?}");
                for keys in split.keys.iter().chain(&exact.keys) {
                    assert_eq!(keys[0], 0);
                    assert_eq!(*keys.last().unwrap(), frames - 1);
                    assert!(keys.windows(2).all(|w| w[0] < w[1] && w[1] - w[0] <= 64));
                }
                let (s, e) = (split.total_error(), exact.total_error());
                assert!(
                    e <= s * (1.0 + 1e-9),
                    "{name} {mode:?} {per_channel}: exact {e} above the split {s}"
                );
                assert!(
                    s <= 1.05 * e + 1e-9,
                    "{name} {mode:?} {per_channel}: split {s} against exact {e}"
                );
                // Shared pose keys (here every channel keyed at the same
                // evenly spaced frames) are one allocation of the same
                // budget: never below the exact one.
                let even: Vec<usize> = (0..per_channel)
                    .map(|i| i * (frames - 1) / (per_channel - 1))
                    .collect();
                let shared = tables.shared(&even);
                assert_eq!(shared.total_keys(), budget);
                assert!(
                    e <= shared.total_error() * (1.0 + 1e-9),
                    "{name} {mode:?} {per_channel}"
                );
            }
        }
    }
}

#[test]
fn a_still_marker_keeps_two_keys_and_the_moving_one_takes_the_rest() {
    // Synthetic: marker "still" stands; marker "swing" goes round a
    // circle, 100 frames.
    let frames = 100;
    let motion = mokey_tests::still_and_swinging(frames);
    let tables = ChannelTables::new(&motion, Recovery::Linear, 99);
    let split = tables.split(20);
    assert_eq!(split.keys[0], vec![0, frames - 1], "{split:?}");
    assert_eq!(split.keys[1].len(), 18);
    assert!(split.errors[0] < 1e-9);
    // Shared keys at the same budget (10 evenly spaced frames for both)
    // leave more error.
    let even: Vec<usize> = (0..10).map(|i| i * (frames - 1) / 9).collect();
    let shared = tables.shared(&even);
    assert!(shared.total_error() > 1.5 * split.total_error());
}

/// The longest interior gap (frames between two samples) of any marker
/// in the first `frames` frames.
fn longest_gap(motion: &Motion, frames: usize) -> usize {
    (0..motion.marker_count())
        .map(|m| {
            let present: Vec<usize> = (0..frames)
                .filter(|&f| mokey_core::motion::is_present(motion.frame(f)[m]))
                .collect();
            present.windows(2).map(|w| w[1] - w[0]).max().unwrap_or(0)
        })
        .max()
        .unwrap_or(0)
}

#[test]
fn keys_are_only_where_the_source_has_the_sample() {
    // Every fixture with gaps (its first 300 frames), the bound shorter
    // than its longest gap where it has one inside a marker: every key is
    // a sample the source has, each channel's first and last sample are
    // keys, and the split lands on the budget and on the exact allocation.
    let mut across_gaps = 0;
    for name in mokey_tests::fixtures_with_gaps() {
        let (loaded, _) = poses(&name);
        let frames = loaded.motion.frame_count().min(300);
        if frames < 20 {
            continue;
        }
        let motion = excerpt(&name, 0, frames);
        let gap = longest_gap(&motion, frames);
        let bound = if gap > 3 { gap - 1 } else { 16 };
        across_gaps += usize::from(gap > 3);
        let tables = ChannelTables::new(&motion, Recovery::Cubic, bound);
        let budget = tables.min_total() + (tables.max_total() - tables.min_total()) / 10;
        let split = tables.split(budget);
        let exact = tables.exact(budget);
        assert_eq!(split.total_keys(), budget, "{name}");
        for (c, keys) in split.keys.iter().enumerate() {
            let m = split.markers[c];
            let present: Vec<usize> = (0..frames)
                .filter(|&f| mokey_core::motion::is_present(motion.frame(f)[m]))
                .collect();
            assert!(
                keys.iter().all(|f| present.binary_search(f).is_ok()),
                "{name}: {keys:?}"
            );
            assert_eq!(keys[0], present[0], "{name}");
            assert_eq!(keys.last(), present.last(), "{name}");
        }
        let (s, e) = (split.total_error(), exact.total_error());
        assert!(
            e <= s * (1.0 + 1e-9) && s <= 1.05 * e + 1e-9,
            "{name}: split {s} exact {e}"
        );
    }
    assert!(across_gaps > 0, "no fixture has a gap inside a marker");
}

/// Whether keys `keys` (sorted, with the first and last sample) hold every
/// sample of `marker` within `tolerance_mm` under `recovery`.
fn holds(
    motion: &Motion,
    marker: usize,
    keys: &[usize],
    recovery: Recovery,
    tolerance_mm: f64,
) -> bool {
    let one = mokey_core::channels::ChannelKeys {
        markers: vec![marker],
        keys: vec![keys.to_vec()],
        errors: vec![0.0],
    };
    let curves = mokey_core::channels::ChannelCurves::fit(motion, &one, recovery);
    let positions = curves.positions();
    let n = motion.marker_count();
    let mm = motion.units.metres_per_unit().unwrap_or(1e-3) * 1e3;
    (0..motion.frame_count()).all(|f| {
        let o = motion.frame(f)[marker];
        !mokey_core::motion::is_present(o)
            || (positions[f * n + marker] - o).length() * mm <= tolerance_mm * (1.0 + 1e-12)
    })
}

#[test]
fn to_a_tolerance_each_marker_has_its_fewest_keys_and_every_sample_within() {
    // 14 frames: every subset of the 12 inner frames can be tried.
    for (name, from) in [
        ("opensim-core/test_walking.trc", 300),
        ("kineticstoolkit/kinematics_tennis_serve.c3d", 600),
    ] {
        let motion = excerpt(name, from, 14);
        for recovery in [Recovery::Linear, Recovery::Cubic] {
            for tolerance in [0.5, 2.0, 10.0] {
                let keys = mokey_core::channels::within(&motion, recovery, tolerance, 64);
                if tolerance == 0.5 {
                    // The search below has something to beat.
                    assert!(keys.keys.iter().any(|k| k.len() > 3), "{name} {recovery:?}");
                }
                for (c, &marker) in keys.markers.iter().enumerate() {
                    let own = &keys.keys[c];
                    assert!(
                        holds(&motion, marker, own, recovery, tolerance),
                        "{name} {recovery:?} {tolerance}"
                    );
                    // No set of fewer keys holds: try them all.
                    let present: Vec<usize> = (0..14)
                        .filter(|&f| mokey_core::motion::is_present(motion.frame(f)[marker]))
                        .collect();
                    let inner = &present[1..present.len() - 1];
                    for mask in 0u32..(1 << inner.len()) {
                        if (mask.count_ones() as usize) + 2 >= own.len() {
                            continue;
                        }
                        let mut fewer = vec![present[0]];
                        fewer.extend(
                            inner
                                .iter()
                                .enumerate()
                                .filter(|(i, _)| mask >> i & 1 == 1)
                                .map(|(_, &f)| f),
                        );
                        fewer.push(present[present.len() - 1]);
                        assert!(
                            !holds(&motion, marker, &fewer, recovery, tolerance),
                            "{name} {recovery:?} {tolerance} mm: marker {marker} holds with {} keys, not {}",
                            fewer.len(),
                            own.len()
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn a_looser_tolerance_never_takes_a_marker_more_keys() {
    let motion = excerpt("opensim-core/test_walking.c3d", 100, 400);
    for recovery in [Recovery::Linear, Recovery::Cubic] {
        let tight = mokey_core::channels::within(&motion, recovery, 1.0, 128);
        let loose = mokey_core::channels::within(&motion, recovery, 4.0, 128);
        assert_eq!(tight.markers, loose.markers);
        for (t, l) in tight.keys.iter().zip(&loose.keys) {
            assert!(
                l.len() <= t.len(),
                "{recovery:?}: {} keys at 4 mm, {} at 1 mm",
                l.len(),
                t.len()
            );
        }
        assert!(loose.total_keys() < tight.total_keys());
    }
}
