//! HTR: the thesis' excerpt (§8.2), round trips with every BVH fixture
//! (BVH → HTR → BVH gives the same joint positions), hand-checked forward
//! kinematics with base rotations, scale and bone tips, and bad input.
#![expect(clippy::unwrap_used, reason = "tests")]

use glam::{DQuat, DVec3};
use mokey_core::articulated::{Articulated, EulerOrder};
use mokey_core::{Location, bvh, htr};
use mokey_tests::fixture;

const BVH_FIXTURES: [&str; 3] = [
    "mass-snu/backflip.bvh",
    "mass-snu/walk.bvh",
    "pybvh/cmu_12_01_walk.bvh",
];

fn max_gap(a: &mokey_core::Motion, b: &mokey_core::Motion) -> f64 {
    assert_eq!(a.marker_names, b.marker_names);
    assert_eq!(a.frame_count(), b.frame_count());
    a.positions()
        .iter()
        .zip(b.positions())
        .map(|(p, q)| (*p - *q).abs().max_element())
        .fold(0.0, f64::max)
}

#[test]
fn bvh_to_htr_to_bvh_keeps_every_joint_position() {
    for name in BVH_FIXTURES {
        let original = bvh::read(&fixture(name)).unwrap();
        let positions = original.to_motion();
        let figure = original.articulated();
        // The figure's own forward kinematics is the BVH reader's.
        assert!(max_gap(&figure.forward(), &positions) < 1e-9, "{name}");

        for order in ["ZYX", "XYZ", "YZX"] {
            let options = htr::WriteOptions {
                order: EulerOrder::parse(order).unwrap(),
                ..htr::WriteOptions::default()
            };
            let text = htr::write(&figure, &options);
            let file = htr::read(text.as_bytes()).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert!(file.warnings.is_empty(), "{name}: {:?}", file.warnings);
            assert_eq!(file.frames, original.frames);
            let back = file.articulated();
            let gap = max_gap(&back.forward(), &positions);
            assert!(gap < 1e-7, "{name} via HTR {order}: {gap} cm");

            let bvh_again = bvh::write(&bvh::from_articulated(&back, EulerOrder::ZYX));
            let reread = bvh::read(bvh_again.as_bytes()).unwrap();
            let gap = max_gap(&reread.to_motion(), &positions);
            assert!(
                gap < 1e-7,
                "{name} via HTR {order} and back to BVH: {gap} cm"
            );
        }
    }
}

/// The excerpt with its printing slips repaired and its elided segments
/// filled with neutral synthetic values (zero base, zero motion, SF 1).
fn completed_excerpt() -> String {
    let raw = String::from_utf8(fixture("thesis/htr_excerpt.txt")).unwrap();
    let shown_base = ["Head", "Neck", "Chest"];
    let all = [
        "Head",
        "Neck",
        "Chest",
        "LeftShoulder",
        "RightShoulder",
        "LeftElbow",
        "RightElbow",
        "LeftWrist",
        "RightWrist",
        "Hips",
        "LeftHip",
        "RightHip",
        "LeftKnee",
        "RightKnee",
        "LeftAnkle",
        "RightAnkle",
        "LeftCollar",
        "RightCollar",
    ];
    let mut out = String::new();
    for line in raw.lines() {
        if line.starts_with("```") || line.trim().is_empty() {
            continue; // The page break.
        }
        if line.starts_with(".....") {
            // The two elisions: complete them.
            if line.contains("初始位置") {
                for s in all.iter().filter(|s| !shown_base.contains(s)) {
                    out.push_str(&format!("{s} 0 10 0 0 0 0 10\n"));
                }
            } else {
                for s in &all[1..] {
                    out.push_str(&format!("[{s}]\n1 0 0 0 0 0 0 1\n2 0 0 0 0 0 0 1\n"));
                }
            }
            continue;
        }
        let line = line
            .replace("ChestHips", "Chest Hips")
            .replace("Chest0.000000", "Chest 0.000000");
        out.push_str(&line);
        out.push('\n');
    }
    out
}

#[test]
fn the_thesis_excerpt_as_printed_fails_at_its_first_slip() {
    let raw = fixture("thesis/htr_excerpt.txt");
    let err = htr::read(&raw).unwrap_err();
    // Line 20 of the excerpt is `ChestHips`: one word where two belong.
    assert_eq!(
        err.location,
        Location::Line {
            line: 20,
            field: None
        }
    );
    assert!(err.to_string().contains("expected `child parent`"), "{err}");
}

#[test]
fn the_thesis_excerpt_reads_with_every_value_it_shows() {
    let file = htr::read(completed_excerpt().as_bytes()).unwrap();
    let h = &file.header;
    assert_eq!(
        (h.file_type.as_str(), h.data_type.as_str()),
        ("htr", "HTRS")
    );
    assert_eq!(h.num_segments, Some(18));
    assert_eq!(h.num_frames, Some(2));
    assert_eq!(h.rate_hz, 60.0);
    assert_eq!(h.order, EulerOrder::ZYX);
    assert_eq!(h.units.name, "mm");
    assert!(h.degrees);
    assert_eq!((h.gravity_axis, h.bone_axis), (1, 1));
    assert_eq!(h.scale, 1.0);
    assert_eq!(file.segments.len(), 18);
    assert_eq!(file.frames, 2);
    assert!(file.warnings.is_empty(), "{:?}", file.warnings);
    let seg = |name: &str| file.segments.iter().position(|s| s.name == name).unwrap();
    // Parents first, Hips the root.
    assert_eq!(file.segments[0].name, "Hips");
    assert_eq!(file.segments[seg("Head")].parent, Some(seg("Neck")));
    assert_eq!(file.segments[seg("Chest")].parent, Some(seg("Hips")));
    assert_eq!(file.segments[seg("LeftCollar")].parent, Some(seg("Chest")));
    let head = &file.segments[seg("Head")];
    assert_eq!(
        head.base_translation,
        DVec3::new(0.000003, 141.966248, 0.000002)
    );
    assert_eq!(head.base_rotation, [-37.745777, -8.179454, 6.203664]);
    assert_eq!(head.bone_length, 80.000046);
    assert_eq!(file.segments[seg("Chest")].bone_length, 379.566803);
    assert_eq!(
        file.values[seg("Head")][1],
        [
            -0.000005, 11.559982, -0.000003, -8.967685, -3.106098, 6.445398, 0.999999
        ]
    );

    // Forward kinematics of the head's tip in frame 2, by hand: Head has a
    // tip (a leaf with a bone length), 80.000046 × SF along Y.
    let figure = file.articulated();
    let motion = figure.forward();
    let zyx = |r: [f64; 3]| {
        DQuat::from_rotation_z(r[2].to_radians())
            * DQuat::from_rotation_y(r[1].to_radians())
            * DQuat::from_rotation_x(r[0].to_radians())
    };
    let chain = ["Hips", "Chest", "Neck", "Head"];
    let mut world = DQuat::IDENTITY;
    let mut at = DVec3::ZERO;
    for (k, name) in chain.iter().enumerate() {
        let s = &file.segments[seg(name)];
        let v = file.values[seg(name)][1];
        let t = s.base_translation + DVec3::new(v[0], v[1], v[2]);
        at = if k == 0 { t } else { at + world * t };
        world = world * zyx(s.base_rotation) * zyx([v[3], v[4], v[5]]);
    }
    let tip = at + world * DVec3::new(0.0, 80.000046 * 0.999999, 0.0);
    let k = motion.marker_index("Head_End").unwrap();
    let got = motion.position(1, k).unwrap();
    assert!((got - tip).length() < 1e-9, "{got} vs {tip}");
    let head_at = motion
        .position(1, motion.marker_index("Head").unwrap())
        .unwrap();
    assert!((head_at - at).length() < 1e-9);
}

#[test]
fn scale_factor_and_radians() {
    let text = "[Header]\nFileType htr\nDataType HTRS\nNumSegments 2\nNumFrames 1\nDataFrameRate 100\n\
EulerRotationOrder XYZ\nCalibrationUnits m\nRotationUnits Radians\nGlobalAxisofGravity Z\nBoneLengthAxis X\nScaleFactor 2\n\
[SegmentNames&Hierarchy]\nA GLOBAL\nB A\n[BasePosition]\nA 1 0 0 0 0 0 1\nB 0 0 1 0 0 0 0.5\n\
[A]\n1 0 0 0 0 0 1.5707963267948966 1\n[B]\n1 0 0 0 0 0 0 2\n[EndOfFile]\n";
    let file = htr::read(text.as_bytes()).unwrap();
    assert_eq!((file.header.gravity_axis, file.header.bone_axis), (2, 0));
    let m = file.articulated().forward();
    assert_eq!(m.marker_names, ["A", "B", "B_End"]);
    assert_eq!(m.units.name, "m");
    let p = |name: &str| m.position(0, m.marker_index(name).unwrap()).unwrap();
    // A at 2·(1,0,0), turned 90° about Z; B 2·(0,0,1) above it; B's tip
    // 2 × 0.5 × SF 2 = 2 along X, turned with A.
    assert!((p("A") - DVec3::new(2.0, 0.0, 0.0)).length() < 1e-12);
    assert!((p("B") - DVec3::new(2.0, 0.0, 2.0)).length() < 1e-12);
    assert!((p("B_End") - DVec3::new(2.0, 2.0, 2.0)).length() < 1e-12);
}

#[test]
fn no_data_marks_are_held_with_a_warning() {
    let text = "[Header]\nDataFrameRate 10\nEulerRotationOrder ZYX\nCalibrationUnits mm\nRotationUnits Degrees\n\
[SegmentNames&Hierarchy]\nA GLOBAL\n[BasePosition]\nA 0 0 0 0 0 0 0\n\
[A]\n1 1 2 3 0 0 0 1\n2 9999999 9999999 9999999 9999999 9999999 9999999 9999999\n3 4 5 6 0 0 0 1\n[EndOfFile]\n";
    let file = htr::read(text.as_bytes()).unwrap();
    assert_eq!(file.values[0][1], file.values[0][0]);
    assert!(file.warnings.iter().any(|w| w.message.contains("no-data")));
}

fn error_of(text: &str) -> (usize, String) {
    let e = htr::read(text.as_bytes()).unwrap_err();
    match e.location {
        Location::Line { line, .. } => (line, e.message),
        other => panic!("expected a line, got {other:?}: {e}"),
    }
}

#[test]
fn bad_htr_names_the_line() {
    let head = "[Header]\nDataFrameRate 10\nEulerRotationOrder ZYX\nRotationUnits Degrees\nCalibrationUnits mm\n";
    let (line, msg) = error_of(&format!(
        "{head}[SegmentNames&Hierarchy]\nA GLOBAL\nB Nowhere\n"
    ));
    assert_eq!(line, 8);
    assert!(msg.contains("Nowhere"), "{msg}");
    let (line, msg) = error_of(&format!(
        "{head}[SegmentNames&Hierarchy]\nA GLOBAL\nB GLOBAL\n"
    ));
    assert_eq!(line, 8);
    assert!(msg.contains("second root"), "{msg}");
    let (line, msg) = error_of(&format!(
        "{head}[SegmentNames&Hierarchy]\nA GLOBAL\n[BasePosition]\nA 0 0 zero 0 0 0 0\n"
    ));
    assert_eq!(line, 9);
    assert!(msg.contains("\"zero\""), "{msg}");
    let (line, msg) = error_of(&format!(
        "{head}[SegmentNames&Hierarchy]\nA GLOBAL\n[BasePosition]\nA 0 0 0 0 0 0 0\n[A]\n1 0 0 0 0 0 0 1\n2 0 0 0\n"
    ));
    assert_eq!(line, 12);
    assert!(msg.contains("8 values per frame"), "{msg}");
    let (line, msg) = error_of("[Header]\nDataFrameRate 10\nEulerRotationOrder ZYQ\n");
    assert_eq!(line, 3);
    assert!(msg.contains("rotation order"), "{msg}");
    let (_, msg) = error_of(&format!(
        "{head}[SegmentNames&Hierarchy]\nA GLOBAL\nB A\n[BasePosition]\nA 0 0 0 0 0 0 0\n[A]\n1 0 0 0 0 0 0 1\n"
    ));
    assert!(msg.contains("segment B has no [BasePosition]"), "{msg}");
    assert!(htr::read(b"").is_err());
    assert!(htr::read(b"\xff\xfe garbage").is_err());
}

#[test]
fn htr_loads_through_the_loader() {
    let figure = bvh::read(&fixture("mass-snu/walk.bvh"))
        .unwrap()
        .articulated();
    let text = htr::write(&figure, &htr::WriteOptions::default());
    let loaded = mokey_core::load(
        "walk.htr",
        text.as_bytes(),
        None,
        &mokey_core::LoadOptions::default(),
    )
    .unwrap();
    assert_eq!(loaded.format, mokey_core::Format::Htr);
    assert_eq!(loaded.motion.marker_count(), figure.joint_count());
    let sniffed = mokey_core::load(
        "walk.txt",
        text.as_bytes(),
        None,
        &mokey_core::LoadOptions::default(),
    )
    .unwrap();
    assert_eq!(sniffed.format, mokey_core::Format::Htr);
    let _: &Articulated = loaded.figure.as_ref().unwrap();
}
