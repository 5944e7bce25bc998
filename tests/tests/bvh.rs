//! BVH on the real fixtures: counts from the file's own header, forward
//! kinematics that keeps every bone its OFFSET length, an upright skeleton
//! where the motion says so, and the backflip turning over.
#![expect(
    clippy::unwrap_used,
    reason = "helpers outside #[test] fns fail loudly too"
)]

use mokey_core::LoadOptions;
use mokey_core::bvh;
use mokey_tests::fixture;

/// (file, joints, channels, frames, rate).
const FILES: [(&str, usize, usize, usize, f64); 3] = [
    ("mass-snu/backflip.bvh", 37, 114, 199, 120.0),
    ("mass-snu/walk.bvh", 37, 114, 132, 120.0),
    ("pybvh/cmu_12_01_walk.bvh", 31, 96, 524, 120.0),
];

#[test]
fn counts_match_the_file() {
    for (name, joints, channels, frames, rate) in FILES {
        let f = bvh::read(&fixture(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(f.joint_count(), joints, "{name}");
        assert_eq!(f.channel_count, channels, "{name}");
        assert_eq!(f.frames, frames, "{name}");
        assert_eq!(f.rate_hz(), rate, "{name}");
        assert!(
            f.warnings
                .iter()
                .all(|w| w.code != mokey_core::WarningCode::HeaderFrameCount)
        );
    }
}

#[test]
fn the_first_values_are_the_roots_position() {
    // backflip.bvh's first motion row starts `65.0335 98.2072 -30.3279`.
    let f = bvh::read(&fixture("mass-snu/backflip.bvh")).unwrap();
    let m = f.to_motion();
    let root = m.position(0, 0).unwrap();
    assert_eq!(root.to_array(), [65.0335, 98.2072, -30.3279]);
    // cmu_12_01_walk.bvh's: `0.0265 16.2134 -25.4911`.
    let m = bvh::read(&fixture("pybvh/cmu_12_01_walk.bvh"))
        .unwrap()
        .to_motion();
    assert_eq!(
        m.position(0, 0).unwrap().to_array(),
        [0.0265, 16.2134, -25.4911]
    );
}

#[test]
fn forward_kinematics_keeps_every_bone_its_offset_length() {
    for (name, ..) in FILES {
        let f = bvh::read(&fixture(name)).unwrap();
        let m = f.to_motion();
        for (i, node) in f.nodes.iter().enumerate() {
            let Some(p) = node.parent else { continue };
            if node
                .channels
                .iter()
                .any(|c| matches!(c, bvh::Channel::Position(_)))
            {
                continue;
            }
            let len = node.offset.length();
            for frame in 0..f.frames {
                let d = m
                    .position(frame, i)
                    .unwrap()
                    .distance(m.position(frame, p).unwrap());
                assert!(
                    (d - len).abs() < 1e-9 * (1.0 + len),
                    "{name} {} frame {frame}: {d} vs {len}",
                    node.name
                );
            }
        }
    }
}

fn up(m: &mokey_core::Motion, frame: usize, from: usize, to: usize) -> f64 {
    let d = m.position(frame, to).unwrap() - m.position(frame, from).unwrap();
    d.y / d.length()
}

#[test]
fn walkers_stay_upright_and_the_backflip_turns_over() {
    for (name, hips, head) in [
        ("mass-snu/walk.bvh", "Character1_Hips", "Character1_Head"),
        ("pybvh/cmu_12_01_walk.bvh", "Hips", "Head"),
        (
            "mass-snu/backflip.bvh",
            "Character1_Hips",
            "Character1_Head",
        ),
    ] {
        let m = bvh::read(&fixture(name)).unwrap().to_motion();
        let (h, d) = (m.marker_index(hips).unwrap(), m.marker_index(head).unwrap());
        let ups: Vec<f64> = (0..m.frame_count()).map(|f| up(&m, f, h, d)).collect();
        assert!(ups[0] > 0.9, "{name}: upright at the start ({})", ups[0]);
        let lowest = ups.iter().copied().fold(f64::INFINITY, f64::min);
        if name.contains("backflip") {
            assert!(
                lowest < -0.8,
                "{name}: the head should pass below the hips (min {lowest})"
            );
        } else {
            assert!(
                lowest > 0.8,
                "{name}: a walker stays upright (min {lowest})"
            );
        }
    }
}

#[test]
fn info_convert_and_extract_work_on_bvh() {
    for (name, ..) in FILES {
        let loaded = mokey_core::load(name, &fixture(name), None, &LoadOptions::default()).unwrap();
        assert_eq!(loaded.format, mokey_core::Format::Bvh);
        assert_eq!(
            loaded.skeleton.names()[loaded.skeleton.root()],
            loaded.motion.marker_names[0]
        );
        let poses = mokey_core::pose::Poses::from_markers(&loaded.motion, &loaded.skeleton);
        let all: Vec<usize> = (0..poses.frame_count()).collect();
        let s = mokey_core::extract::Selection::from_keyframes(poses.frame_count(), &all);
        let file = mokey_core::keyfile::KeyFile::new(
            &poses,
            &s,
            1,
            0.0,
            "cm",
            "t",
            mokey_core::recover::Recovery::Slerp,
            "",
        );
        let m = mokey_core::measure::measure(&poses, &file.recover(), all.len(), 0);
        assert!(m.max_error_mm < 1e-6, "{name}: {}", m.max_error_mm);
    }
}

#[test]
fn bad_bvh_names_the_line() {
    let text = String::from_utf8(fixture("mass-snu/backflip.bvh")).unwrap();
    let cases = [
        (
            text.replacen(
                "CHANNELS 3 Zrotation Xrotation Yrotation",
                "CHANNELS 3 Zrotation Xrotation Wrotation",
                1,
            ),
            "unknown channel",
        ),
        (
            text.replacen("OFFSET 0 8.754 -1.339", "OFFSET 0 8.754", 1),
            "three numbers",
        ),
        (
            text.replacen("ROOT Character1_Hips", "JOINT Character1_Hips", 1),
            "outside any joint",
        ),
        (text.replacen("MOTION", "}\nMOTION", 1), "no open joint"),
        (
            format!(
                "{}\nROOT Second\n{{\n}}",
                text.split("MOTION").next().unwrap()
            ),
            "second root",
        ),
    ];
    for (bad, expected) in cases {
        assert_ne!(bad, text, "the edit for {expected:?} must change the file");
        let err = bvh::read(bad.as_bytes())
            .err()
            .unwrap_or_else(|| panic!("{expected}: read"));
        assert!(
            matches!(err.location, mokey_core::Location::Line { .. }),
            "{err}"
        );
        assert!(err.to_string().contains(expected), "{err}");
    }
    // A motion row cut short.
    let mut lines: Vec<&str> = text.lines().collect();
    let last = lines.len() - 1;
    let short = lines[last]
        .trim()
        .rsplit_once(' ')
        .map_or("", |(a, _)| a)
        .to_owned();
    lines[last] = &short;
    let err = bvh::read(lines.join("\n").as_bytes()).expect_err("a short row is an error");
    assert!(err.to_string().contains("channel values"), "{err}");
}

#[test]
fn write_then_read_is_the_identity_on_every_bvh_fixture() {
    for (name, ..) in FILES {
        let f = bvh::read(&fixture(name)).unwrap();
        let text = bvh::write(&f);
        let back = bvh::read(text.as_bytes())
            .unwrap_or_else(|e| panic!("{name}: written BVH does not read: {e}"));
        assert_eq!(back.nodes, f.nodes, "{name}");
        assert_eq!(back.values, f.values, "{name}");
        assert_eq!(back.frame_time_secs, f.frame_time_secs, "{name}");
        assert_eq!(back.frames, f.frames, "{name}");
        // The same joint positions, to the bit.
        assert_eq!(
            back.to_motion().positions(),
            f.to_motion().positions(),
            "{name}"
        );
    }
}
