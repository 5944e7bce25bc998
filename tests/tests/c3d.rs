//! The C3D reader on the real fixtures, checked against ezc3d's reading of
//! them (`fixtures/c3d_expectations.json`, `scripts/c3d-expectations.py`);
//! the same capture as C3D and as TRC agreeing; every processor type and
//! value format on synthetic files written here; and broken files that
//! give errors or warnings, never a panic.
#![expect(clippy::unwrap_used, reason = "tests")]

use mokey_core::c3d::{self, Processor, ReadOptions};
use mokey_core::{Location, WarningCode};
use mokey_tests::{fixture, json};

fn read(name: &str) -> c3d::C3dFile {
    c3d::read(&fixture(name), &ReadOptions::default()).unwrap_or_else(|e| panic!("{name}: {e}"))
}

#[test]
fn every_c3d_fixture_reads_as_ezc3d_reads_it() {
    let expected = json("c3d_expectations.json");
    let files = expected.as_object().unwrap();
    assert_eq!(files.len(), 4);
    for (name, e) in files {
        let file = read(name);
        let m = &file.motion;
        assert_eq!(
            m.frame_count() as u64,
            e["frames"].as_u64().unwrap(),
            "{name}"
        );
        assert_eq!(
            m.marker_count() as u64,
            e["markers"].as_u64().unwrap(),
            "{name}"
        );
        assert_eq!(m.frame_rate_hz, e["rate"].as_f64().unwrap(), "{name}");
        assert_eq!(m.units.name, e["units"].as_str().unwrap(), "{name}");
        assert_eq!(
            m.frame_numbers[0],
            e["first_frame"].as_i64().unwrap(),
            "{name}"
        );
        assert_eq!(
            m.missing_count() as u64,
            e["missing"].as_u64().unwrap(),
            "{name}"
        );
        for (k, label) in e["labels"].as_array().unwrap().iter().enumerate() {
            let label = label.as_str().unwrap();
            let ours = &m.marker_names[k];
            // Repeated labels are made unique: `RTOE`, then `RTOE_2`.
            assert!(
                ours == label || ours.starts_with(&format!("{label}_")),
                "{name}: marker {k} is {ours}, ezc3d says {label}"
            );
        }
        for s in e["samples"].as_array().unwrap() {
            let f = s["frame"].as_u64().unwrap() as usize;
            let k = s["marker"].as_u64().unwrap() as usize;
            match (m.position(f, k), s["xyz"].as_array()) {
                (None, None) => {}
                (Some(p), Some(xyz)) => {
                    for (ours, theirs) in p.to_array().iter().zip(xyz) {
                        let theirs = theirs.as_f64().unwrap();
                        assert!(
                            (ours - theirs).abs() <= 1e-6 * theirs.abs().max(1.0),
                            "{name} frame {f} marker {k}: {ours} vs {theirs}"
                        );
                    }
                }
                (a, b) => panic!("{name} frame {f} marker {k}: {a:?} vs {b:?}"),
            }
        }
        let analog = e["analog_per_frame"].as_u64().unwrap();
        assert_eq!(file.analog_per_frame as u64, analog, "{name}");
        let skipped = file
            .warnings
            .iter()
            .any(|w| w.code == WarningCode::AnalogSkipped);
        assert_eq!(
            skipped,
            analog > 0,
            "{name}: the analog channels are named as not read"
        );
    }
}

#[test]
fn processors_and_formats_of_the_fixtures() {
    let gait = read("bmc/Gait.c3d");
    assert_eq!(gait.processor, Processor::Dec);
    assert!(!gait.float_data, "Gait.c3d stores scaled integers");
    assert!(
        gait.warnings
            .iter()
            .any(|w| w.code == WarningCode::DuplicateName),
        "Gait.c3d repeats 6 labels"
    );
    let tennis = read("kineticstoolkit/kinematics_tennis_serve.c3d");
    assert_eq!(tennis.processor, Processor::Intel);
    assert!(tennis.float_data);
    assert_eq!(tennis.motion.units.name, "m");
}

/// The same Vicon capture as C3D and as the TRC a MATLAB script exported
/// from it: after the frame numbering, positions agree to the TRC's printed
/// precision, and the TRC's (0, 0, 0) rows are the C3D's missing samples.
#[test]
fn test_walking_c3d_and_trc_agree() {
    let c3d = read("opensim-core/test_walking.c3d").motion;
    let trc = mokey_core::trc::read(
        &fixture("opensim-core/test_walking.trc"),
        &mokey_core::trc::ReadOptions::default(),
    )
    .unwrap()
    .motion;
    assert_eq!(c3d.marker_names, trc.marker_names);
    assert_eq!(c3d.frame_count(), trc.frame_count());
    assert_eq!(c3d.frame_rate_hz, trc.frame_rate_hz);
    let scale = c3d.units.metres_per_unit().unwrap() / trc.units.metres_per_unit().unwrap();
    let (mut compared, mut gaps, mut worst) = (0, 0, 0.0f64);
    // Both number the frames from the C3D's first frame, 1.
    assert_eq!(c3d.frame_numbers, trc.frame_numbers);
    for (f, &number) in trc.frame_numbers.iter().enumerate() {
        for m in 0..c3d.marker_count() {
            let t = trc.position(f, m).unwrap();
            match c3d.position(f, m) {
                Some(p) => {
                    worst = worst.max((p * scale - t).abs().max_element());
                    compared += 1;
                }
                None => {
                    assert_eq!(t, glam::DVec3::ZERO, "frame {number} marker {m}");
                    gaps += 1;
                }
            }
        }
    }
    assert_eq!(gaps, 10_455);
    assert!(compared > 20_000);
    assert!(worst < 1e-9, "largest difference {worst} mm");
}

/// A C3D file written here, for the processor types and value formats no
/// fixture has: `points` markers over `frames` frames, marker m at frame f
/// at (m + f/10, −m, 1000 + f), marker 1 missing in frame 2.
fn synthetic(processor: Processor, float: bool, points: usize, frames: usize) -> Vec<u8> {
    let big = processor == Processor::Mips;
    let i16b = |v: i16| {
        if big {
            v.to_be_bytes()
        } else {
            v.to_le_bytes()
        }
    };
    let f32b = |v: f32| match processor {
        Processor::Intel => v.to_le_bytes(),
        Processor::Mips => v.to_be_bytes(),
        Processor::Dec => {
            let b = (v * 4.0).to_bits().to_le_bytes();
            [b[2], b[3], b[0], b[1]]
        }
    };
    let scale: f32 = if float { -0.1 } else { 0.1 };
    let rate: f32 = 100.0;
    let mut params = vec![0u8, 0, 1, 83 + processor_code(processor)];
    let group = |params: &mut Vec<u8>, id: i8, name: &str| {
        params.push(u8::try_from(name.len()).unwrap());
        params.push((-id).cast_unsigned());
        params.extend_from_slice(name.as_bytes());
        params.extend_from_slice(&i16b(3));
        params.push(0);
    };
    group(&mut params, 1, "POINT");
    let param = |params: &mut Vec<u8>, name: &str, kind: i8, dims: &[u8], data: &[u8]| {
        params.push(u8::try_from(name.len()).unwrap());
        params.push(1);
        params.extend_from_slice(name.as_bytes());
        let offset = 2 + 1 + 1 + dims.len() + data.len() + 1;
        params.extend_from_slice(&i16b(i16::try_from(offset).unwrap()));
        params.push(kind.cast_unsigned());
        params.push(u8::try_from(dims.len()).unwrap());
        params.extend_from_slice(dims);
        params.extend_from_slice(data);
        params.push(0);
    };
    let n = i16::try_from(points).unwrap();
    param(&mut params, "USED", 2, &[], &i16b(n));
    param(&mut params, "SCALE", 4, &[], &f32b(scale));
    param(&mut params, "RATE", 4, &[], &f32b(rate));
    param(&mut params, "DATA_START", 2, &[], &i16b(3));
    param(
        &mut params,
        "FRAMES",
        2,
        &[],
        &i16b(i16::try_from(frames).unwrap()),
    );
    param(&mut params, "UNITS", -1, &[2], b"mm");
    let labels: Vec<u8> = (0..points)
        .flat_map(|m| format!("MK{m:02}").into_bytes())
        .collect();
    param(
        &mut params,
        "LABELS",
        -1,
        &[4, u8::try_from(points).unwrap()],
        &labels,
    );
    params.extend_from_slice(&[0, 0]); // The terminator: a zero-length name.
    assert!(params.len() <= 512);
    params.resize(512, 0);

    let mut header = vec![0u8; 512];
    header[0] = 2;
    header[1] = 0x50;
    let mut put = |at: usize, b: &[u8]| header[at..at + b.len()].copy_from_slice(b);
    put(2, &i16b(n));
    put(4, &i16b(0));
    put(6, &i16b(1));
    put(8, &i16b(i16::try_from(frames).unwrap()));
    put(12, &f32b(scale));
    put(16, &i16b(3));
    put(20, &f32b(rate));

    let mut data = Vec::new();
    for f in 0..frames {
        for m in 0..points {
            let xyz = [m as f32 + f as f32 / 10.0, -(m as f32), 1000.0 + f as f32];
            let gap = m == 1 && f == 2;
            if float {
                for v in xyz {
                    data.extend_from_slice(&f32b(v));
                }
                data.extend_from_slice(&f32b(if gap { -1.0 } else { 0.5 }));
            } else {
                for v in xyz {
                    data.extend_from_slice(&i16b((v / scale).round() as i16));
                }
                data.extend_from_slice(&i16b(if gap { -1 } else { 0x0105 }));
            }
        }
    }
    [header, params, data].concat()
}

fn processor_code(p: Processor) -> u8 {
    match p {
        Processor::Intel => 1,
        Processor::Dec => 2,
        Processor::Mips => 3,
    }
}

#[test]
fn every_processor_and_value_format_reads() {
    for processor in [Processor::Intel, Processor::Dec, Processor::Mips] {
        for float in [false, true] {
            let label = format!("{processor:?} float={float}");
            let bytes = synthetic(processor, float, 3, 5);
            let file = c3d::read(&bytes, &ReadOptions::default())
                .unwrap_or_else(|e| panic!("{label}: {e}"));
            assert_eq!(file.processor, processor, "{label}");
            assert_eq!(file.float_data, float, "{label}");
            let m = &file.motion;
            assert_eq!(m.marker_names, ["MK00", "MK01", "MK02"], "{label}");
            assert_eq!((m.frame_count(), m.frame_rate_hz), (5, 100.0), "{label}");
            assert_eq!(m.units.name, "mm", "{label}");
            for f in 0..5 {
                for k in 0..3 {
                    let p = m.position(f, k);
                    if k == 1 && f == 2 {
                        assert_eq!(p, None, "{label}");
                        continue;
                    }
                    let p = p.unwrap();
                    let want = [k as f64 + f as f64 / 10.0, -(k as f64), 1000.0 + f as f64];
                    for (a, b) in p.to_array().iter().zip(want) {
                        assert!((a - b).abs() < 1e-3, "{label} f{f} m{k}: {a} vs {b}");
                    }
                }
            }
            assert_eq!(m.missing_count(), 1, "{label}");
        }
    }
}

#[test]
fn a_truncated_file_gives_an_error_or_fewer_frames_with_a_warning() {
    for name in [
        "opensim-core/test_walking.c3d",
        "bmc/Gait.c3d",
        "kineticstoolkit/kinematics_tennis_serve.c3d",
    ] {
        let bytes = fixture(name);
        let full = read(name).motion.frame_count();
        let mut cut = 0;
        while cut < bytes.len() {
            match c3d::read(&bytes[..cut], &ReadOptions::default()) {
                Err(e) => assert!(
                    matches!(e.location, Location::Byte(_)),
                    "{name} cut {cut}: {e}"
                ),
                Ok(file) => {
                    let frames = file.motion.frame_count();
                    assert!(frames < full, "{name} cut {cut}");
                    assert!(
                        file.warnings
                            .iter()
                            .any(|w| w.code == WarningCode::HeaderFrameCount
                                && w.message.contains("complete frames")),
                        "{name} cut at {cut}: {frames} of {full} frames read without a warning"
                    );
                }
            }
            cut += 509;
        }
    }
}

#[test]
fn changed_bytes_never_panic() {
    let mut seed = 0x9E37_79B9_7F4A_7C15u64;
    let mut next = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        seed
    };
    for name in [
        "opensim-core/test_walking.c3d",
        "bmc/Gait.c3d",
        "kineticstoolkit/kinematics_tennis_serve.c3d",
    ] {
        let original = fixture(name);
        for _ in 0..300 {
            let mut bytes = original.clone();
            for _ in 0..4 {
                // The header and parameters, where lies do harm.
                let i = (next() as usize) % 3072;
                bytes[i] = next() as u8;
            }
            let _ = c3d::read(&bytes, &ReadOptions::default());
        }
    }
}

#[test]
fn lies_in_the_parameters_are_errors_at_their_byte() {
    let good = synthetic(Processor::Intel, true, 3, 5);
    let find = |name: &[u8]| good.windows(name.len()).position(|w| w == name).unwrap();
    // The data type of POINT:USED, after its name and 2-byte offset: 3 is
    // no C3D type.
    let used_type = find(b"USED") + 4 + 2;
    let mut bad = good.clone();
    assert_eq!(bad[used_type], 2);
    bad[used_type] = 3;
    let e = c3d::read(&bad, &ReadOptions::default()).unwrap_err();
    assert_eq!(e.location, Location::Byte(used_type as u64), "{e}");
    assert!(e.to_string().contains("data type"), "{e}");
    // A processor byte that is none of the three.
    let mut bad = good.clone();
    bad[512 + 3] = 99;
    let e = c3d::read(&bad, &ReadOptions::default()).unwrap_err();
    assert_eq!(e.location, Location::Byte(515));
    // Zero scale, in the header and in POINT:SCALE (after its name, offset,
    // type and dimension count).
    let scale_at = find(b"SCALE") + 5 + 2 + 1 + 1;
    let mut bad = good;
    bad[12..16].copy_from_slice(&0f32.to_le_bytes());
    bad[scale_at..scale_at + 4].copy_from_slice(&0f32.to_le_bytes());
    assert!(c3d::read(&bad, &ReadOptions::default()).is_err());
}

#[test]
fn c3d_files_load_with_a_pelvis_root() {
    for (name, root) in [
        ("bmc/Gait.c3d", "RASI"),
        ("opensim-core/test_walking.c3d", "LASI"),
        ("trc-data-reader/c3d_test_file_02.c3d", "Sacral"),
        // Motive prefixes each label with the subject's name.
        (
            "kineticstoolkit/kinematics_tennis_serve.c3d",
            "Derrick:LASI",
        ),
    ] {
        let loaded = mokey_core::load(
            name,
            &fixture(name),
            None,
            &mokey_core::LoadOptions::default(),
        )
        .unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(loaded.format, mokey_core::Format::C3d);
        let s = &loaded.skeleton;
        assert_eq!(s.names()[s.root()], root, "{name}");
        assert!(
            !loaded
                .warnings
                .iter()
                .any(|w| w.code == WarningCode::Skeleton),
            "{name}: the root was found by name"
        );
    }
}
