//! Property tests: the reader never panics, whatever the bytes; writing
//! then reading is the identity on generated motions; the (near-)optimum
//! gives a proper key-frame set on any of them.

use glam::DVec3;
use mokey_core::trc::{self, ReadOptions, WriteOptions};
use mokey_core::{Motion, Units};
use mokey_tests::fixture;
use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..4096)) {
        let _ = trc::read(&bytes, &ReadOptions::default());
    }

    #[test]
    fn edited_real_files_never_panic(
        which in 0usize..3,
        edits in proptest::collection::vec((any::<prop::sample::Index>(), 0u8..3, any::<u8>()), 1..12),
    ) {
        let name = ["opensim-core/exampleFormat.trc", "trc-data-reader/test_file_05.trc", "opensim-core/dataWithNaNsOfDifferentCases.trc"][which];
        let mut bytes = fixture(name);
        apply(&mut bytes, &edits);
        if let Ok(file) = trc::read(&bytes, &ReadOptions::default()) {
            let _ = mokey_core::Skeleton::infer(&file.motion);
        }
    }

    #[test]
    fn write_then_read_is_the_identity(motion in motions()) {
        let text = trc::write(&motion, &WriteOptions::default());
        let back = trc::read(text.as_bytes(), &ReadOptions::default()).expect("written file reads").motion;
        prop_assert_eq!(&back.marker_names, &motion.marker_names);
        prop_assert_eq!(back.frame_rate_hz, motion.frame_rate_hz);
        prop_assert_eq!(&back.units, &motion.units);
        prop_assert_eq!(&back.frame_numbers, &motion.frame_numbers);
        prop_assert_eq!(&back.times_secs, &motion.times_secs);
        for (p, q) in back.positions().iter().zip(motion.positions()) {
            prop_assert!((p.is_nan() && q.is_nan()) || p == q, "{} vs {}", p, q);
        }
    }
}

fn coordinate() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -5000.0f64..5000.0,
        1 => any::<f64>().prop_filter("finite", |v| v.is_finite()),
        1 => Just(0.0),
    ]
}

fn sample() -> impl Strategy<Value = DVec3> {
    prop_oneof![
        6 => (coordinate(), coordinate(), coordinate()).prop_map(|(x, y, z)| DVec3::new(x, y, z)),
        1 => Just(DVec3::NAN),
    ]
}

prop_compose! {
    fn motions()(
        markers in 1usize..7,
        frames in 0usize..30,
    )(
        names in proptest::collection::hash_set("[A-Za-z][A-Za-z0-9_.]{0,8}", markers),
        rate in prop_oneof![Just(100.0), Just(119.88012), 0.5f64..2000.0],
        units in prop_oneof![Just("mm"), Just("m"), Just("cm")],
        first_frame in -5i64..500,
        start in -10.0f64..10.0,
        positions in proptest::collection::vec(sample(), frames * markers),
        frames in Just(frames),
    ) -> Motion {
        let names: Vec<String> = names.into_iter().collect();
        let frame_numbers = (0..frames as i64).map(|k| first_frame + k).collect();
        let times = (0..frames).map(|k| start + k as f64 / rate).collect();
        Motion::new(names, rate, Units::new(units), frame_numbers, times, positions)
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn arbitrary_and_edited_bvh_never_panic(
        bytes in proptest::collection::vec(any::<u8>(), 0..2048),
        edits in proptest::collection::vec((any::<prop::sample::Index>(), 0u8..3, any::<u8>()), 1..10),
    ) {
        let _ = mokey_core::bvh::read(&bytes);
        let mut real = fixture("pybvh/cmu_12_01_walk.bvh");
        real.truncate(12_000);
        apply(&mut real, &edits);
        if let Ok(f) = mokey_core::bvh::read(&real) {
            let _ = f.to_motion();
            let _ = f.skeleton();
        }
    }
}

/// Byte edits of a real file: 0 replaces, 1 deletes, 2 inserts.
fn apply(bytes: &mut Vec<u8>, edits: &[(prop::sample::Index, u8, u8)]) {
    for (at, op, byte) in edits {
        if bytes.is_empty() {
            break;
        }
        let i = at.index(bytes.len());
        match op {
            0 => bytes[i] = *byte,
            1 => {
                bytes.remove(i);
            }
            _ => bytes.insert(i, *byte),
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]

    /// The near-optimum on any motion, any grid and any count: no panic,
    /// and a proper key-frame set of the count asked (first and last frame
    /// included, increasing).
    #[test]
    fn the_near_optimum_always_gives_the_count(
        motion in motions(),
        stride in 1usize..5,
        count in 0usize..40,
        slerp in any::<bool>(),
    ) {
        use mokey_core::extract::SegmentCosts;
        use mokey_core::pose::Poses;
        use mokey_core::recover::Recovery;
        let (skeleton, _) = mokey_core::Skeleton::infer(&motion);
        let poses = Poses::from_markers(&motion, &skeleton);
        let n = poses.frame_count();
        let mode = if slerp { Recovery::Slerp } else { Recovery::Linear };
        let table = SegmentCosts::with_stride(&poses, mode, 12, stride);
        let (keys, _) = table.near_optimal(&poses, count);
        prop_assert_eq!(keys.len(), count.clamp(2.min(n), n));
        prop_assert!(keys.windows(2).all(|w| w[0] < w[1]), "{:?}", keys);
        if n > 0 {
            prop_assert_eq!(keys[0], 0);
            prop_assert_eq!(*keys.last().unwrap(), n - 1);
            // The grid's own optimum, and so the optimum (stride 1), too.
            let (grid, _) = table.optimal(count);
            prop_assert_eq!(grid[0], 0);
            prop_assert_eq!(*grid.last().unwrap(), n - 1);
            prop_assert!(grid.windows(2).all(|w| w[0] < w[1]), "{:?}", grid);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// The key-frame file, its presence mask included, reads back as it was
    /// written: a real take's selection (a fixture with gaps) with any mask
    /// over its samples and any key frames.
    #[test]
    fn key_file_write_then_read_is_the_identity_mask_included(
        absent in proptest::collection::vec(any::<bool>(), 5 * 14),
        inner in proptest::collection::btree_set(1usize..4, 0..3),
        which in 0usize..2,
    ) {
        use mokey_core::keyfile::KeyFile;
        let name = ["opensim-core/dataWithNaNsOfDifferentCases.trc", "opensim-core/dataWithEformat.trc"][which];
        let (loaded, poses) = mokey_tests::poses(name);
        let frames = poses.frame_count();
        let mut keys = vec![0];
        keys.extend(inner.iter().copied().filter(|&k| k < frames - 1));
        keys.push(frames - 1);
        let selection = mokey_core::extract::Selection::from_keyframes(frames, &keys);
        let mut file = KeyFile::new(
            &poses,
            &selection,
            loaded.motion.frame_numbers[0],
            loaded.motion.times_secs[0],
            &loaded.motion.units.name,
            "uniform",
            mokey_core::recover::Recovery::Linear,
            "count=3",
        );
        // The fixture's own mask first, then any mask at all.
        let own = file.presence.clone();
        prop_assert_eq!(&KeyFile::from_bytes(&file.to_bytes()).unwrap(), &file);
        let n = poses.node_count();
        let positions: Vec<DVec3> = (0..frames * n)
            .map(|i| if absent[i % absent.len()] { mokey_core::motion::MISSING } else { DVec3::ONE })
            .collect();
        file.presence = Some(mokey_core::presence::Presence::of_positions(&positions, n));
        let back = KeyFile::from_bytes(&file.to_bytes()).unwrap();
        prop_assert_eq!(&back, &file);
        prop_assert_ne!(own.map(|p| p.missing_count()), None);
        // What recovers from it blanks exactly the mask's samples.
        let shown = back.recover_as_source();
        for (p, q) in shown.iter().zip(&positions) {
            prop_assert_eq!(mokey_core::motion::is_present(*p), mokey_core::motion::is_present(*q));
        }
    }
}
