//! Takes compared by their key poses (thesis §7.1.4, issue 28 part 3):
//! a walk repeated three times indexes to the key poses of one; on the
//! real walks the nearest other take is a walk; a walk and a backflip of
//! one skeleton are far apart.
#![expect(clippy::unwrap_used, reason = "tests")]

use mokey_core::pose::Poses;
use mokey_core::similar::{self, TakePoses};
use mokey_tests::{fixture, poses, tiled_motion};

/// The take's distinct key poses, bit for bit, sorted.
fn distinct(take: &TakePoses) -> Vec<Vec<[u64; 3]>> {
    let mut out: Vec<Vec<[u64; 3]>> = (0..take.pose_count())
        .map(|i| {
            take.pose(i)
                .iter()
                .map(|p| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()])
                .collect()
        })
        .collect();
    out.sort();
    out.dedup();
    out
}

fn assert_same_key_poses(name: &str, once: &TakePoses, thrice: &TakePoses) {
    assert!(
        once.pose_count() >= 3,
        "{name}: {} key poses",
        once.pose_count()
    );
    assert_eq!(
        distinct(once),
        distinct(thrice),
        "{name}: {:?} against {:?}",
        once.frames,
        thrice.frames
    );
    assert_eq!(
        similar::compare(once, thrice).distance_deg,
        Some(0.0),
        "{name}"
    );
    // The repetition is there: three times the frames.
    let (a, b) = (once.frame_count, thrice.frame_count);
    assert_eq!(b, 3 * a, "{name}");
}

#[test]
fn a_marker_walk_repeated_three_times_indexes_to_the_key_poses_of_one() {
    let name = "opensim-core/walk_free_01.trc";
    let (loaded, once) = poses(name);
    let tiled = tiled_motion(name, 3 * loaded.motion.frame_count());
    assert_eq!(tiled.frame_count(), 3 * loaded.motion.frame_count());
    // The skeleton of the take itself, so the two differ only in the
    // repetition.
    let thrice = Poses::from_markers(&tiled, &loaded.skeleton);
    assert_same_key_poses(
        name,
        &similar::key_poses(&once),
        &similar::key_poses(&thrice),
    );
}

#[test]
fn a_skeletal_walk_repeated_three_times_indexes_to_the_key_poses_of_one() {
    let name = "mass-snu/walk.bvh";
    let text = String::from_utf8(fixture(name)).unwrap();
    // The BVH with its motion rows written three times (generated here
    // from the real file, not committed).
    let (head, rows) = text.split_at(text.find("Frame Time:").unwrap());
    let (time_line, rows) = rows.split_at(rows.find('\n').unwrap() + 1);
    let frames: usize = head
        .lines()
        .find_map(|l| l.strip_prefix("Frames:"))
        .unwrap()
        .trim()
        .parse()
        .unwrap();
    let head = head.replace(
        &format!("Frames:\t{frames}"),
        &format!("Frames:\t{}", 3 * frames),
    );
    let rows = if rows.ends_with('\n') {
        rows.to_owned()
    } else {
        format!("{rows}\r\n")
    };
    let tiled = format!("{head}{time_line}{rows}{rows}{rows}");
    let read = |bytes: &[u8]| {
        let loaded = mokey_core::load(name, bytes, None, &mokey_core::LoadOptions::default())
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let (p, _, _) = loaded.poses(None).unwrap();
        similar::key_poses_at(&p, 2.0)
    };
    let once = read(text.as_bytes());
    let thrice = read(tiled.as_bytes());
    assert_eq!(thrice.frame_count, 3 * frames);
    assert_same_key_poses(name, &once, &thrice);
}

fn take(name: &str) -> TakePoses {
    let loaded = mokey_core::load(
        name,
        &fixture(name),
        None,
        &mokey_core::LoadOptions::default(),
    )
    .unwrap_or_else(|e| panic!("{name}: {e}"));
    let (p, _, _) = loaded.poses(None).unwrap();
    similar::key_poses(&p)
}

#[test]
fn the_nearest_take_to_a_real_walk_is_a_walk() {
    // The gait-lab walks that share their marker names with other takes,
    // against every labelled fixture but themselves and the other file of
    // the same recording.
    let labels = std::fs::read_to_string(mokey_tests::fixtures_dir().join("labels.tsv")).unwrap();
    let rows: Vec<(String, String, String)> = labels
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| {
            let f: Vec<&str> = l.split('\t').collect();
            (f[0].to_owned(), f[1].to_owned(), f[2].to_owned())
        })
        .collect();
    assert!(rows.len() >= 20, "{} labelled takes", rows.len());
    let takes: Vec<TakePoses> = rows.iter().map(|(f, _, _)| take(f)).collect();
    for query in [
        "opensim-core/dataWithBlanksForMissingMarkers.trc",
        "opensim-core/std_walking2_markers.trc",
        "opensim-core/test_walking.c3d",
        "opensim-core/test_walking.trc",
        "opensim-core/hist_walk1.trc",
        "opensim-core/walk_free_01.trc",
        "bmc/walk.trc",
    ] {
        let q = rows.iter().position(|(f, _, _)| f == query).unwrap();
        let others: Vec<usize> = (0..rows.len())
            .filter(|&c| c != q && (rows[q].2 == "-" || rows[c].2 != rows[q].2))
            .collect();
        let index: Vec<TakePoses> = others.iter().map(|&c| takes[c].clone()).collect();
        let ranked = similar::rank(&takes[q], &index, similar::compare);
        let (nearest, comparison) = ranked[0];
        let (file, label, _) = &rows[others[nearest]];
        assert_eq!(label, "walk", "{query}: nearest {file} {comparison:?}");
        assert!(comparison.shared_bones >= 3, "{query}: {comparison:?}");
        // Ranked nearest first, the incomparable last.
        let d: Vec<Option<f64>> = ranked.iter().map(|(_, c)| c.distance_deg).collect();
        let known: Vec<f64> = d.iter().map_while(|x| *x).collect();
        assert!(known.windows(2).all(|w| w[0] <= w[1]), "{query}: {d:?}");
        assert!(
            d[known.len()..].iter().all(Option::is_none),
            "{query}: {d:?}"
        );
    }
}

#[test]
fn a_take_is_nearest_itself_and_a_walk_is_far_from_a_backflip() {
    let walk = take("mass-snu/walk.bvh");
    let flip = take("mass-snu/backflip.bvh");
    let same = similar::compare(&walk, &walk);
    assert_eq!(same.distance_deg, Some(0.0));
    let apart = similar::compare(&walk, &flip);
    assert_eq!(apart.shared_bones, same.shared_bones);
    let d = apart.distance_deg.unwrap();
    assert!(d > 20.0, "walk against backflip: {d}°");
    // Symmetric.
    let back = similar::compare(&flip, &walk).distance_deg.unwrap();
    assert!((d - back).abs() < 1e-9, "{d} {back}");
    // A CMU walk names its joints otherwise: not comparable, and said so.
    let cmu = take("pybvh/cmu_12_01_walk.bvh");
    let c = similar::compare(&walk, &cmu);
    assert!(c.shared_bones < similar::MIN_SHARED_BONES, "{c:?}");
    assert_eq!(c.distance_deg, None);
}
