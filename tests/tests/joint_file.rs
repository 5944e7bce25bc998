//! A skeleton's per-channel keys (issue 29, the skeletal mode): each
//! joint's rotation and the root's path on their own keys, slerp or cubic;
//! the split near the exact allocation; the per-joint key file holding the
//! curves bit for bit and refusing damage with the byte, never a panic.

use mokey_core::Location;
use mokey_core::channels::{JointCurves, joint_tables};
use mokey_core::keyfile::{JOINT_MAGIC, JointFile};
use mokey_core::pose::Poses;
use mokey_core::recover::Recovery;
use mokey_tests::skeletal;

/// The curves at `per_channel` keys a channel on average.
fn curves(poses: &Poses, recovery: Recovery, per_channel: usize, bound: usize) -> JointCurves {
    let tables = joint_tables(poses, bound, recovery).expect("a skeleton of fixed bones");
    let keys = tables.split(per_channel * tables.channel_count());
    JointCurves::fit(poses, keys, recovery)
}

/// Mean over frames of the summed node distance (mm) from the source.
fn mean_error(poses: &Poses, recovered: &[glam::DVec3]) -> f64 {
    let frames = poses.frame_count();
    let total: f64 = (0..frames)
        .map(|f| {
            poses
                .original(f)
                .iter()
                .zip(&recovered[f * poses.node_count()..])
                .map(|(o, r)| (*o - *r).length())
                .sum::<f64>()
        })
        .sum();
    total * poses.mm_per_unit() / frames as f64
}

#[test]
fn cubic_turns_recover_a_skeleton_closer_than_slerp_on_the_same_budget() {
    for name in ["mass-snu/walk.bvh", "mass-snu/backflip.bvh"] {
        let (_, poses) = skeletal(name);
        let slerp = curves(&poses, Recovery::Slerp, 8, 64);
        let cubic = curves(&poses, Recovery::Cubic, 8, 64);
        assert_eq!(slerp.total_keys(), cubic.total_keys());
        let (s, c) = (
            mean_error(&poses, &slerp.positions()),
            mean_error(&poses, &cubic.positions()),
        );
        assert!(c < 0.5 * s, "{name}: cubic {c} mm, slerp {s} mm");
        // Every channel keeps its first and last frame, and the take's
        // first and last frames are the source's exactly.
        let n = poses.node_count();
        let last = poses.frame_count() - 1;
        for keys in &cubic.keys.keys {
            assert_eq!((keys[0], keys[keys.len() - 1]), (0, last));
        }
        let recovered = cubic.positions();
        for f in [0, last] {
            for (o, r) in poses.original(f).iter().zip(&recovered[f * n..(f + 1) * n]) {
                assert!((*o - *r).length() < 1e-9, "{name} frame {f}");
            }
        }
    }
}

#[test]
fn the_split_of_a_skeletons_budget_is_within_five_percent_of_the_exact_allocation() {
    let (_, poses) = skeletal("mass-snu/walk.bvh");
    for recovery in [Recovery::Slerp, Recovery::Cubic] {
        let tables = joint_tables(&poses, 40, recovery).expect("fixed bones");
        for per_channel in [4, 8] {
            let budget = per_channel * tables.channel_count();
            let (split, exact) = (tables.split(budget), tables.exact(budget));
            assert_eq!(split.total_keys(), exact.total_keys());
            assert!(
                split.total_error() <= 1.05 * exact.total_error() + 1e-9,
                "{recovery:?} {per_channel}: split {} against exact {}",
                split.total_error(),
                exact.total_error()
            );
        }
    }
}

#[test]
fn the_per_joint_file_holds_the_curves_bit_for_bit() {
    let (loaded, poses) = skeletal("pybvh/cmu_12_01_walk.bvh");
    for recovery in [Recovery::Slerp, Recovery::Cubic] {
        let curves = curves(&poses, recovery, 12, 64);
        let file = JointFile::new(&loaded.motion, curves.clone(), "per-channel");
        let bytes = file.to_bytes();
        assert_eq!(&bytes[..8], JOINT_MAGIC);
        let read = JointFile::from_bytes(&bytes).unwrap();
        assert_eq!(read.curves.positions(), curves.positions(), "{recovery:?}");
        assert_eq!(read.curves.keys.keys, curves.keys.keys);
        assert_eq!(read.curves.rotations, curves.rotations);
        assert_eq!(read.curves.turns, curves.turns);
        assert_eq!(read.curves.path, curves.path);
        assert_eq!(read.to_bytes(), bytes);
        // The other readers refuse it by name.
        let e = mokey_core::keyfile::KeyFile::from_bytes(&bytes).unwrap_err();
        assert!(e.message.contains("MOKEYKF5"), "{e}");
        let e = mokey_core::keyfile::ChannelFile::from_bytes(&bytes).unwrap_err();
        assert!(e.message.contains("MOKEYKC1"), "{e}");
    }
}

#[test]
fn a_damaged_per_joint_file_is_refused_with_the_byte_and_never_panics() {
    let (loaded, poses) = skeletal("mass-snu/walk.bvh");
    let curves = curves(&poses, Recovery::Cubic, 4, 64);
    let bytes = JointFile::new(&loaded.motion, curves, "per-channel").to_bytes();
    let body = miniz_oxide::inflate::decompress_to_vec(&bytes[8..]).unwrap();
    let pack = |body: &[u8]| {
        let mut out = JOINT_MAGIC.to_vec();
        out.extend_from_slice(&miniz_oxide::deflate::compress_to_vec(body, 1));
        out
    };
    for cut in 0..body.len() {
        let e = JointFile::from_bytes(&pack(&body[..cut])).unwrap_err();
        assert!(
            matches!(e.location, Location::Byte(b) if b as usize <= cut),
            "{cut}: {e}"
        );
    }
    for at in 0..body.len() {
        let mut b = body.clone();
        b[at] ^= 0xff;
        let _ = JointFile::from_bytes(&pack(&b));
    }
    let mut extra = body.clone();
    extra.push(0);
    let e = JointFile::from_bytes(&pack(&extra)).unwrap_err();
    assert!(e.message.contains("follow"), "{e}");
    assert!(JointFile::from_bytes(b"MOKEYKJ2").is_err());
}
