use super::gaps::fill_gaps;
use super::*;
use crate::trc::{self, ReadOptions};

/// Root path, rotations, lengths, valid samples, reference directions.
type Reference = (Vec<DVec3>, Vec<DQuat>, Vec<f64>, Vec<bool>, Vec<DVec3>);

/// The representation as it was computed before it streamed: the whole
/// motion gap-filled first, then bone by bone. What
/// [`Poses::from_markers`] must give, bit for bit.
fn reference_poses(motion: &Motion, skeleton: &Skeleton) -> Reference {
    let n = motion.marker_count();
    let frames = motion.frame_count();
    let filled = fill_gaps(motion, skeleton);
    let mut reference = vec![DVec3::ZERO; n];
    let present: Vec<bool> = motion.positions().iter().map(|p| is_present(*p)).collect();
    let mut valid = vec![false; frames * n];
    for f in 0..frames {
        for node in 0..n {
            valid[f * n + node] =
                present[f * n + node] && skeleton.parent(node).is_none_or(|p| present[f * n + p]);
        }
    }
    for node in 0..n {
        if let Some(parent) = skeleton.parent(node) {
            let bone = |f: usize| filled[f * n + node] - filled[f * n + parent];
            let pick = (0..frames)
                .find(|&f| valid[f * n + node] && bone(f).length() > MIN_BONE)
                .or_else(|| (0..frames).find(|&f| bone(f).length() > MIN_BONE));
            reference[node] = pick
                .and_then(|f| bone(f).try_normalize())
                .unwrap_or(DVec3::X);
        }
    }
    let mut rotations = Vec::new();
    let mut lengths = Vec::new();
    let mut roots = Vec::new();
    for f in 0..frames {
        roots.push(filled[f * n + skeleton.root()]);
        for node in 0..n {
            let Some(parent) = skeleton.parent(node) else {
                rotations.push(DQuat::IDENTITY);
                lengths.push(0.0);
                continue;
            };
            let b = filled[f * n + node] - filled[f * n + parent];
            let l = b.length();
            lengths.push(l);
            rotations.push(if l > MIN_BONE {
                canonical(quat::swing_to(reference[node], b, l))
            } else if f > 0 {
                rotations[(f - 1) * n + node]
            } else {
                DQuat::IDENTITY
            });
        }
    }
    (roots, rotations, lengths, valid, reference)
}

fn assert_same(motion: &Motion, skeleton: &Skeleton, what: &str) {
    let poses = Poses::from_markers(motion, skeleton);
    let (roots, rotations, lengths, valid, reference) = reference_poses(motion, skeleton);
    // The first entry that differs, bit for bit.
    fn first_difference<T: PartialEq>(a: &[T], b: &[T]) -> Option<usize> {
        (a.len() != b.len())
            .then_some(a.len().min(b.len()))
            .or_else(|| a.iter().zip(b).position(|(x, y)| x != y))
    }
    let v3 = |v: &[DVec3]| {
        v.iter()
            .map(|p| p.to_array().map(f64::to_bits))
            .collect::<Vec<_>>()
    };
    let q4 = |v: &[DQuat]| {
        v.iter()
            .map(|q| q.to_array().map(f64::to_bits))
            .collect::<Vec<_>>()
    };
    let l1 = |v: &[f64]| v.iter().map(|l| l.to_bits()).collect::<Vec<_>>();
    for (part, at) in [
        (
            "root path",
            first_difference(&v3(&poses.root_positions), &v3(&roots)),
        ),
        (
            "reference directions",
            first_difference(&v3(&poses.rig.reference), &v3(&reference)),
        ),
        (
            "rotations",
            first_difference(&q4(&poses.rotations), &q4(&rotations)),
        ),
        (
            "lengths",
            first_difference(&l1(&poses.lengths), &l1(&lengths)),
        ),
    ] {
        assert!(at.is_none(), "{what}: {part} differ first at entry {at:?}");
    }
    assert_eq!(poses.valid, valid, "{what}: valid");
}

#[test]
fn the_streamed_representation_is_the_whole_motion_one_bit_for_bit() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/fixtures");
    let mut files = Vec::new();
    for group in std::fs::read_dir(&dir).expect("fixtures") {
        let group = group.expect("entry").path();
        if group.is_dir() {
            for file in std::fs::read_dir(&group).expect("group") {
                let file = file.expect("entry").path();
                if file.extension().is_some_and(|e| e == "trc") {
                    files.push(file);
                }
            }
        }
    }
    let mut compared = 0;
    for file in files {
        let bytes = std::fs::read(&file).expect("fixture");
        for zeros_are_missing in [false, true] {
            let Ok(read) = trc::read(&bytes, &ReadOptions { zeros_are_missing }) else {
                continue;
            };
            let motion = read.motion;
            let (skeleton, _) = Skeleton::infer(&motion);
            assert_same(
                &motion,
                &skeleton,
                &format!("{} zeros {zeros_are_missing}", file.display()),
            );
            compared += 1;
        }
    }
    assert!(compared >= 20, "{compared} fixture readings compared");
}

#[test]
fn gaps_of_every_kind_stream_as_they_fill() {
    // A synthetic chain of six markers over 40 frames: a leading gap, a
    // trailing gap, gaps inside, one marker never seen (it sits on its
    // parent, a zero bone), one on top of its parent for a while (no
    // direction: held), one turning past opposite its reference.
    let n = 6;
    let frames = 40;
    let mut positions = Vec::new();
    for f in 0..frames {
        let t = f as f64 * 0.1;
        for m in 0..n {
            let mut p = DVec3::new(
                m as f64 * 100.0,
                (t * (m + 1) as f64).sin() * 30.0,
                t * 10.0,
            );
            if m == 5 {
                // Turns about the z axis past a half turn from its start.
                p = DVec3::new(
                    400.0 + 100.0 * (t * 1.2).cos(),
                    100.0 * (t * 1.2).sin(),
                    t * 10.0,
                );
            }
            let missing = match m {
                1 => f < 5,
                2 => f >= 33 || (10..14).contains(&f),
                3 => true,
                4 => (20..25).contains(&f) || f % 7 == 3,
                _ => false,
            };
            positions.push(if missing { DVec3::NAN } else { p });
        }
    }
    // Marker 4 on its parent (3, never seen, so on 2) for frames 26–28.
    for f in 26..29 {
        positions[f * n + 4] = positions[f * n + 2];
    }
    // Bone 5 exactly opposite its reference (+x, from frame 0) at frame
    // 29 and nearly opposite at 30: the swing's other branch.
    positions[29 * n + 5] = positions[29 * n + 4] - DVec3::new(100.0, 0.0, 0.0);
    positions[30 * n + 5] = positions[30 * n + 4] - DVec3::new(100.0, 1e-5, 0.0);
    let motion = Motion::new(
        (0..n).map(|m| format!("M{m}")).collect(),
        100.0,
        crate::motion::Units::new("mm"),
        (1..=frames as i64).collect(),
        (0..frames).map(|f| f as f64 / 100.0).collect(),
        positions,
    );
    let skeleton = Skeleton::from_parents(
        (0..n).map(|m| format!("M{m}")).collect(),
        vec![None, Some(0), Some(1), Some(2), Some(3), Some(4)],
        crate::skeleton::SkeletonSource::Inferred,
    )
    .expect("a chain");
    assert_same(&motion, &skeleton, "synthetic gaps");
}
