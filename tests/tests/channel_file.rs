//! What per-channel keys recover, and their key file (issue 29, part 2):
//! the curves' error is exactly what the split's tables said it would be;
//! the file holds the curves bit for bit, keys only at the source's
//! samples; a damaged file is refused with the byte, never a panic.

use mokey_core::channels::{ChannelCurves, ChannelTables};
use mokey_core::keyfile::ChannelFile;
use mokey_core::motion::is_present;
use mokey_core::recover::Recovery;
use mokey_core::{Location, Motion};
use mokey_tests::poses;

/// A fixture's motion and its per-channel curves at `per_channel` keys a
/// marker on average (segments up to 64 frames).
fn curves(name: &str, recovery: Recovery, per_channel: usize) -> (Motion, ChannelCurves, Vec<f64>) {
    let (loaded, _) = poses(name);
    let motion = loaded.motion;
    let tables = ChannelTables::new(&motion, recovery, 64);
    let keys = tables.split(per_channel * tables.channel_count());
    let curves = ChannelCurves::fit(&motion, &keys, recovery);
    (motion, curves, keys.errors)
}

#[test]
fn the_curves_recover_exactly_the_error_the_tables_counted() {
    // A walk with long gaps, and a serve with every sample.
    for name in [
        "opensim-core/test_walking.c3d",
        "kineticstoolkit/kinematics_tennis_serve.c3d",
    ] {
        for recovery in [Recovery::Linear, Recovery::Cubic] {
            let (motion, curves, errors) = curves(name, recovery, 20);
            let positions = curves.positions();
            let n = motion.marker_count();
            let mm = motion.units.metres_per_unit().unwrap() * 1e3;
            assert_eq!(curves.curves.len(), errors.len());
            for (c, expected) in curves.curves.iter().zip(&errors) {
                let mut sum = 0.0;
                for f in 0..motion.frame_count() {
                    let o = motion.frame(f)[c.marker];
                    if is_present(o) {
                        sum += (positions[f * n + c.marker] - o).length() * mm;
                    }
                }
                assert!(
                    (sum - expected).abs() <= 1e-6 * expected.max(1.0),
                    "{name} {recovery:?} marker {}: recovered {sum} mm, the table said {expected}",
                    c.marker
                );
                // Keys at samples the source has, and its value there.
                for (&k, v) in c.keys.iter().zip(&c.values) {
                    assert_eq!(*v, motion.frame(k)[c.marker]);
                }
                let segments = if recovery == Recovery::Cubic {
                    c.keys.len() - 1
                } else {
                    0
                };
                assert_eq!(c.tangents.len(), segments);
            }
        }
    }
}

#[test]
fn the_file_holds_the_curves_bit_for_bit() {
    for recovery in [Recovery::Linear, Recovery::Cubic] {
        let (motion, curves, _) = curves("opensim-core/test_walking.c3d", recovery, 10);
        let file = ChannelFile::new(&motion, curves.clone(), "per-channel");
        let bytes = file.to_bytes();
        assert_eq!(&bytes[..8], b"MOKEYKC1");
        let read = ChannelFile::from_bytes(&bytes).unwrap();
        assert_eq!(read, file, "{recovery:?}");
        assert_eq!(read.curves.positions(), curves.positions());
        // Blank where the source was: nothing invented.
        let as_source = read.recover_as_source();
        for (r, o) in as_source.iter().zip(motion.positions()) {
            assert_eq!(is_present(*r), is_present(*o));
        }
        // The pose key-frame reader refuses it by name.
        let e = mokey_core::keyfile::KeyFile::from_bytes(&bytes).unwrap_err();
        assert!(e.message.contains("MOKEYKF5"), "{e}");
    }
}

#[test]
fn a_damaged_file_is_refused_with_the_byte_and_never_panics() {
    let (motion, curves, _) = curves("opensim-core/walk_free_01.trc", Recovery::Cubic, 6);
    let file = ChannelFile::new(&motion, curves, "per-channel");
    let bytes = file.to_bytes();
    let body = miniz_oxide::inflate::decompress_to_vec(&bytes[8..]).unwrap();
    let pack = |body: &[u8]| {
        let mut out = b"MOKEYKC1".to_vec();
        out.extend_from_slice(&miniz_oxide::deflate::compress_to_vec(body, 1));
        out
    };
    // Every cut of the body: an error at a byte, never a panic.
    for cut in 0..body.len() {
        let e = ChannelFile::from_bytes(&pack(&body[..cut])).unwrap_err();
        assert!(
            matches!(e.location, Location::Byte(b) if b as usize <= cut),
            "{cut}: {e}"
        );
    }
    // Every byte flipped: read or refused, never a panic.
    for at in 0..body.len() {
        let mut b = body.clone();
        b[at] ^= 0xff;
        let _ = ChannelFile::from_bytes(&pack(&b));
    }
    let mut extra = body.clone();
    extra.push(0);
    assert!(
        ChannelFile::from_bytes(&pack(&extra))
            .unwrap_err()
            .message
            .contains("follow")
    );
    assert!(ChannelFile::from_bytes(b"MOKEYKC2").is_err());
}
