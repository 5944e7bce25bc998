//! Keys shared across channels that move together (issue 29): at the
//! bytes of the per-channel split, the shared keys never take more bytes,
//! recover better where anything is shared, keep every channel's keys on
//! its own samples, and give each group one set of key frames; markers
//! that move as one share, and where nothing pays the answer is the
//! split's.

use glam::DVec3;
use mokey_core::Motion;
use mokey_core::channels::{ChannelKeys, ChannelTables, KeyBytes, segment_bound};
use mokey_core::motion::is_present;
use mokey_core::recover::Recovery;
use mokey_tests::poses;

/// What every answer holds: the groups partition the channels, a group's
/// channels have the same keys, each channel's keys are its samples with
/// its first and last, and the errors are the tables' at those keys.
fn check_keys(name: &str, motion: &Motion, keys: &ChannelKeys, groups: &[Vec<usize>]) {
    let mut all: Vec<usize> = groups.concat();
    all.sort_unstable();
    assert_eq!(all, (0..keys.markers.len()).collect::<Vec<_>>(), "{name}");
    for g in groups {
        for &c in g {
            assert_eq!(keys.keys[c], keys.keys[g[0]], "{name}: group {g:?}");
        }
    }
    for (c, k) in keys.keys.iter().enumerate() {
        let m = keys.markers[c];
        let present: Vec<usize> = (0..motion.frame_count())
            .filter(|&f| is_present(motion.frame(f)[m]))
            .collect();
        assert!(k.iter().all(|f| present.binary_search(f).is_ok()), "{name}");
        assert_eq!(k.first(), present.first(), "{name}");
        assert_eq!(k.last(), present.last(), "{name}");
        assert!(k.windows(2).all(|w| w[0] < w[1]), "{name}");
    }
}

#[test]
fn on_real_walks_shared_keys_take_no_more_bytes_and_recover_better() {
    for (name, rate) in [
        ("bmc/walk.trc", 0.02),
        ("bmc/walk.trc", 0.05),
        ("opensim-core/hist_walk1.trc", 0.02),
    ] {
        let (loaded, _) = poses(name);
        let motion = &loaded.motion;
        let frames = motion.frame_count();
        let count = ((frames as f64 * rate).round() as usize).max(2);
        for mode in [Recovery::Linear, Recovery::Cubic] {
            let tables = ChannelTables::new(motion, mode, segment_bound(frames, count));
            let channels = tables.channel_count();
            let bytes = KeyBytes::gltf(&vec![3; channels], mode == Recovery::Cubic);
            let budget = count * channels;
            let shared = tables.shared_split(budget, &bytes);
            let split = tables.split(budget);
            // Measured against the split itself.
            assert_eq!(shared.budget_bytes, bytes.of(&split), "{name}");
            assert_eq!(shared.split, split, "{name}");
            assert!(bytes.of(&shared.keys) <= shared.budget_bytes, "{name}");
            assert!(
                shared.groups.len() < channels,
                "{name} {mode:?} {rate}: nothing shared"
            );
            let (s, e) = (shared.keys.total_error(), split.total_error());
            assert!(s < e, "{name} {mode:?} {rate}: shared {s} against {e}");
            check_keys(name, motion, &shared.keys, &shared.groups);
            // Each error is the table's at its keys: recomputed by the
            // split's own measure of those keys as pose keys of one
            // channel.
            for (c, k) in shared.keys.keys.iter().enumerate() {
                let alone = tables.shared(k);
                assert!(
                    (alone.errors[c] - shared.keys.errors[c]).abs()
                        <= 1e-9 * (1.0 + alone.errors[c]),
                    "{name}: channel {c}"
                );
            }
        }
    }
}

/// A synthetic take (mm, 100 Hz): markers "a" and "b" are one rigid body
/// (b 40 mm from a, the body turning), "c" moves on its own timing.
fn two_together_one_apart(frames: usize) -> Motion {
    let mut positions = Vec::new();
    for f in 0..frames {
        let t = f as f64 / 100.0;
        let a = DVec3::new(300.0 * (2.0 * t).sin(), 50.0 * (5.0 * t).cos(), 10.0 * t);
        positions.push(a);
        positions.push(a + 40.0 * DVec3::new((3.0 * t).cos(), 0.0, (3.0 * t).sin()));
        positions.push(DVec3::new(
            200.0 * (7.0 * t + 1.0).cos(),
            0.0,
            80.0 * (3.0 * t).sin(),
        ));
    }
    mokey_tests::synthetic_motion(&["a", "b", "c"], positions)
}

#[test]
fn markers_that_move_as_one_share_their_keys() {
    let frames = 300;
    let motion = two_together_one_apart(frames);
    let tables = ChannelTables::new(&motion, Recovery::Linear, 64);
    // Only the key times to save (no set overhead, which on three
    // channels would pay for keying everything together).
    let bytes = KeyBytes {
        values: vec![12; 3],
        time: 4,
        set: 0,
    };
    let shared = tables.shared_split(3 * 20, &bytes);
    assert_eq!(shared.groups, vec![vec![0, 1], vec![2]], "{shared:?}");
    check_keys("synthetic", &motion, &shared.keys, &shared.groups);
    assert!(shared.keys.total_error() < shared.split.total_error());
    assert!(bytes.of(&shared.keys) <= shared.budget_bytes);
}

#[test]
fn where_sharing_does_not_pay_the_answer_is_the_split() {
    // A still marker and a swinging one: nothing moves together, and
    // with keys' times free (no bytes to save) nothing is shared.
    let motion = mokey_tests::still_and_swinging(100);
    let tables = ChannelTables::new(&motion, Recovery::Linear, 99);
    let free = KeyBytes {
        values: vec![12, 12],
        time: 0,
        set: 0,
    };
    let shared = tables.shared_split(20, &free);
    assert_eq!(shared.groups, vec![vec![0], vec![1]]);
    assert_eq!(shared.keys, tables.split(20));
}

/// The take `keys` recover on a skeleton, its mean error (mm).
fn joint_error(poses: &mokey_core::pose::Poses, keys: &ChannelKeys, recovery: Recovery) -> f64 {
    let curves = mokey_core::channels::JointCurves::fit(poses, keys.clone(), recovery);
    mokey_core::measure::measure(poses, &curves.positions(), 0, 0)
        .mean_error()
        .expect("a skeleton has every sample")
}

#[test]
fn on_a_skeleton_shared_keys_stay_only_where_the_figure_is_nearer() {
    // A joint's table is its own error, the figure's only to first order:
    // what the product keeps is judged on the figure recovered.
    let mut kept_shared = 0;
    for name in ["mass-snu/backflip.bvh", "mass-snu/walk.bvh"] {
        let (loaded, poses) = mokey_tests::skeletal(name);
        let frames = poses.frame_count();
        let count = ((frames as f64 * 0.02).round() as usize).max(2);
        for recovery in [Recovery::Slerp, Recovery::Cubic] {
            let bound = segment_bound(frames, count);
            let tables = mokey_core::channels::joint_tables(&poses, bound, recovery).unwrap();
            let budget = count * tables.channel_count();
            let shared = tables.shared_for(budget, (&loaded.motion, &poses), recovery);
            let split = joint_error(&poses, &shared.split, recovery);
            let kept = joint_error(&poses, &shared.keys, recovery);
            if shared.groups.len() == tables.channel_count() {
                assert_eq!(shared.keys, shared.split, "{name} {recovery:?}");
            } else {
                kept_shared += 1;
                assert!(kept < split, "{name} {recovery:?}: {kept} against {split}");
            }
        }
    }
    assert!(kept_shared > 0, "nothing shared on either skeleton");
}
