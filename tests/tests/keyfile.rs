//! The key-frame file (SPEC §10) on real fixtures: recovery from it bit
//! for bit, in one pass or segment by segment, every earlier version still
//! read, and broken or self-contradicting files refused with their byte.

use mokey_core::extract::{Algorithm, Params};
use mokey_core::keyfile::KeyFile;
use mokey_core::measure::measure;
use mokey_core::pipeline::{self, Request, Target};
use mokey_core::pose::Poses;
use mokey_core::recover::Recovery;
use mokey_tests::{RECOVERIES, SMALL_FIXTURES, poses};

#[test]
fn the_key_frame_file_recovers_bit_for_bit() {
    for name in SMALL_FIXTURES {
        let (loaded, p) = poses(name);
        for algorithm in [Algorithm::Cluster3, Algorithm::Cluster4, Algorithm::Optimal] {
            for recovery in RECOVERIES {
                let request = Request {
                    algorithm,
                    target: Target::Rate(0.1),
                    params: Params::default(),
                    recovery,
                    refine: false,
                    contact_keys: false,
                    weights: mokey_core::weights::Weights::default(),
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
    for name in SMALL_FIXTURES {
        let (_, p) = poses(name);
        for recovery in RECOVERIES {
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
            let views: Vec<_> = anchors.iter().map(|a| a.view()).collect();
            let tangents = if recovery == Recovery::Cubic {
                mokey_core::cubic::fit(&p, &views)
            } else {
                mokey_core::cubic::Fitted::default()
            };
            let all = mokey_core::recover::recover(p.rig(), frames, &anchors, recovery, &tangents);
            let mut expected = vec![glam::DVec3::ZERO; frames * n];
            for (i, w) in anchors.windows(2).enumerate() {
                let mut seg = if recovery == Recovery::Cubic {
                    let (points, turns) = tangents.segment(i, n, p.rig().local);
                    mokey_core::recover::Segment::cubic(
                        p.rig(),
                        views[i],
                        views[i + 1],
                        points,
                        turns,
                    )
                } else {
                    mokey_core::recover::Segment::new(p.rig(), &w[0], &w[1], recovery)
                };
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
    assert_eq!(&new[..8], b"MOKEYKF5");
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
    assert_eq!(
        e.location,
        mokey_core::diagnostics::Location::Byte(at as u64)
    );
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
