//! `mokey export --per-channel` (issue 29, part 1): each marker its own
//! key frames in the glTF, one budget shared, the error of the file as
//! written below the pose key frames' at the same keys per marker; what
//! it cannot do is refused with why.

mod common;

use common::{json_of, mokey, scratch};
use mokey_tests::fixtures_dir;
use serde_json::Value;

#[test]
fn per_channel_keys_beat_pose_keys_at_the_same_keys_per_marker() {
    for (name, recovery) in [
        ("opensim-core/test_walking.c3d", "cubic"),
        ("opensim-core/test_walking.c3d", "linear"),
        ("kineticstoolkit/kinematics_tennis_serve.c3d", "cubic"),
    ] {
        let path = fixtures_dir().join(name);
        let path = path.to_str().expect("a UTF-8 path");
        let channels = scratch(&format!("{}-{recovery}.glb", name.replace('/', "_")));
        let pose = scratch(&format!("{}-{recovery}-pose.glb", name.replace('/', "_")));
        let v = json_of(&mokey(&[
            "export",
            path,
            channels.to_str().expect("a UTF-8 path"),
            "--per-channel",
            "--rate",
            "0.05",
            "--recovery",
            recovery,
            "--json",
        ]));
        let p = json_of(&mokey(&[
            "export",
            path,
            pose.to_str().expect("a UTF-8 path"),
            "--rate",
            "0.05",
            "--recovery",
            recovery,
            "--json",
        ]));
        let per = v["keys_per_channel"].as_u64().expect("keys per channel");
        let markers = v["channels"].as_u64().expect("channels");
        assert_eq!(v["keys"].as_u64(), Some(per * markers), "{v}");
        // Keys where the source lacks the sample are left out of the file.
        assert!(v["gltf"]["keys"].as_u64().expect("keys") <= per * markers);
        let counts: Vec<u64> = v["channel_keys"]
            .as_array()
            .expect("channel_keys")
            .iter()
            .map(|c| c["keys"].as_u64().expect("keys"))
            .collect();
        assert!(counts.iter().min() < counts.iter().max(), "{counts:?}");
        let (mine, theirs) = (
            v["mean_error_mm"].as_f64().expect("error"),
            p["mean_error_mm"].as_f64().expect("error"),
        );
        assert!(
            mine < theirs,
            "{name} {recovery}: per channel {mine} mm against pose keys {theirs} mm"
        );
    }
}

#[test]
fn what_per_channel_keys_cannot_do_is_refused_with_why() {
    let walk = fixtures_dir().join("mass-snu/walk.bvh");
    let out = scratch("refused.glb");
    for (args, expect) in [
        (
            vec![
                walk.to_str().expect("path"),
                "--per-channel",
                "--recovery",
                "linear",
            ],
            "--mode markers",
        ),
        (
            vec![
                walk.to_str().expect("path"),
                "--per-channel",
                "--mode",
                "markers",
                "--algorithm",
                "optimal",
            ],
            "--algorithm does not apply",
        ),
        (
            vec![
                walk.to_str().expect("path"),
                "--per-channel",
                "--mode",
                "markers",
                "--threshold",
                "5",
            ],
            "--rate or --count",
        ),
    ] {
        let mut all = vec!["export"];
        all.extend(args);
        all.push(out.to_str().expect("path"));
        let o = mokey(&all);
        assert_eq!(o.status.code(), Some(2));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(expect), "{err}");
    }
}

#[test]
fn a_budget_below_one_key_per_segment_bound_is_raised_and_said_so() {
    // 1 091 frames, 2 keys per marker asked: a marker keeps a key at
    // least every 128 frames, so more are written, with a warning.
    // With --share-keys too: the split it is measured against was raised.
    let path = fixtures_dir().join("trc-data-reader/test_file_06_2tab_one_space.trc");
    let out = scratch("raised.glb");
    for share in [&[][..], &["--share-keys"][..]] {
        let mut args = vec![
            "export",
            path.to_str().expect("path"),
            out.to_str().expect("path"),
            "--per-channel",
            "--count",
            "2",
            "--json",
        ];
        args.extend_from_slice(share);
        let v = json_of(&mokey(&args));
        assert_eq!(v["segment_bound"], 128, "{v}");
        let written = v["keys"].as_u64().expect("keys");
        let markers = v["channels"].as_u64().expect("channels");
        if share.is_empty() {
            assert!(written >= markers * (1090_u64.div_ceil(128) + 1), "{v}");
        }
        let warned = v["warnings"]
            .as_array()
            .expect("warnings")
            .iter()
            .any(|w| w["code"] == "key_budget");
        assert!(warned, "{share:?}: {v}");
    }
}

/// A TRC's marker columns, row after row (the frame and time columns left
/// out: a recovery writes times as first + k / rate).
fn marker_rows(path: &std::path::Path) -> Vec<String> {
    std::fs::read_to_string(path)
        .expect("the TRC")
        .lines()
        .skip(6)
        .map(|l| l.split('\t').skip(2).collect::<Vec<_>>().join("\t"))
        .collect()
}

#[test]
fn extract_writes_the_per_channel_key_file_and_recover_rebuilds_what_it_measured() {
    let name = "opensim-core/test_walking.c3d";
    let path = fixtures_dir().join(name);
    let path = path.to_str().expect("a UTF-8 path");
    for recovery in ["linear", "cubic"] {
        let keys = scratch(&format!("walk-{recovery}.mkc"));
        let extracted = scratch(&format!("walk-{recovery}-extract.trc"));
        let recovered = scratch(&format!("walk-{recovery}-recover.trc"));
        let report = json_of(&mokey(&[
            "extract",
            path,
            "--per-channel",
            "--rate",
            "0.05",
            "--recovery",
            recovery,
            "--json",
            "-o",
            keys.to_str().expect("UTF-8"),
            "--recovered-trc",
            extracted.to_str().expect("UTF-8"),
        ]));
        assert_eq!(report["per_channel"], true);
        let bytes = std::fs::read(&keys).expect("the key file");
        assert_eq!(&bytes[..8], b"MOKEYKC1");
        assert_eq!(report["payload_bytes"].as_u64(), Some(bytes.len() as u64));
        let run = mokey(&[
            "recover",
            keys.to_str().expect("UTF-8"),
            "-o",
            recovered.to_str().expect("UTF-8"),
        ]);
        assert!(
            run.status.success(),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
        assert_eq!(
            marker_rows(&extracted),
            marker_rows(&recovered),
            "{recovery}"
        );
        // The same keys as the glTF export's, whose f32 file is within a
        // micrometre of the f64 recovery.
        let glb = scratch(&format!("walk-{recovery}.glb"));
        let exported = json_of(&mokey(&[
            "export",
            path,
            glb.to_str().expect("UTF-8"),
            "--per-channel",
            "--rate",
            "0.05",
            "--recovery",
            recovery,
            "--json",
        ]));
        assert_eq!(exported["channel_keys"], report["channel_keys"]);
        let (a, b) = (
            report["mean_error_mm"].as_f64().expect("measured"),
            exported["mean_error_mm"].as_f64().expect("measured"),
        );
        assert!(
            (a - b).abs() < 1e-3,
            "{recovery}: extract {a} mm, export {b} mm"
        );
    }
}

#[test]
fn a_damaged_per_channel_key_file_and_shared_key_outputs_are_refused() {
    let path = fixtures_dir().join("opensim-core/walk_free_01.trc");
    let path = path.to_str().expect("a UTF-8 path");
    let keys = scratch("damaged.mkc");
    let out = mokey(&[
        "extract",
        path,
        "--per-channel",
        "--rate",
        "0.1",
        "-o",
        keys.to_str().expect("UTF-8"),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut bytes = std::fs::read(&keys).expect("the key file");
    bytes.truncate(bytes.len() / 2);
    std::fs::write(&keys, &bytes).expect("written");
    let run = mokey(&[
        "recover",
        keys.to_str().expect("UTF-8"),
        "-o",
        scratch("x.trc").to_str().expect("UTF-8"),
    ]);
    assert_eq!(run.status.code(), Some(2));
    let e = String::from_utf8_lossy(&run.stderr);
    assert!(e.contains("damaged.mkc") && e.contains("byte"), "{e}");
    let shared = mokey(&[
        "extract",
        path,
        "--per-channel",
        "--rate",
        "0.1",
        "--keyframes-trc",
        scratch("k.trc").to_str().expect("UTF-8"),
    ]);
    assert_eq!(shared.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&shared.stderr).contains("--keyframes-trc"));
}

#[test]
fn to_a_tolerance_every_sample_of_every_marker_is_within_it() {
    let path = fixtures_dir().join("opensim-core/test_walking.c3d");
    let path = path.to_str().expect("a UTF-8 path");
    let mut totals = Vec::new();
    for mm in ["0.5", "2"] {
        let report = json_of(&mokey(&[
            "extract",
            path,
            "--per-channel",
            "--max-error",
            mm,
            "--json",
        ]));
        let tolerance: f64 = mm.parse().expect("a number");
        assert_eq!(report["tolerance_mm"].as_f64(), Some(tolerance));
        let max = report["max_error_mm"].as_f64().expect("measured");
        assert!(
            max <= tolerance * (1.0 + 1e-9),
            "{mm} mm: worst sample {max} mm"
        );
        totals.push(report["keys"].as_u64().expect("keys"));
    }
    assert!(totals[1] < totals[0], "{totals:?}");
    // A frame's mean couples the markers: refused, with why.
    let mean = mokey(&[
        "extract",
        path,
        "--per-channel",
        "--max-error",
        "1",
        "--norm",
        "mean",
    ]);
    assert_eq!(mean.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&mean.stderr).contains("--norm worst"));
}

#[test]
fn a_skeletons_joints_take_their_own_keys_below_the_pose_key_frames_error() {
    for name in ["pybvh/cmu_12_01_walk.bvh", "mass-snu/backflip.bvh"] {
        let path = fixtures_dir().join(name);
        let path = path.to_str().expect("a UTF-8 path");
        let run = |flags: &[&str], out: &str| {
            let out = scratch(out);
            let mut args = vec!["export", path, out.to_str().expect("UTF-8"), "--json"];
            args.extend_from_slice(flags);
            json_of(&mokey(&args))
        };
        let stem = name.replace('/', "_");
        let own = run(
            &["--per-channel", "--recovery", "slerp", "--rate", "0.05"],
            &format!("{stem}-joints.glb"),
        );
        let pose = run(
            &["--recovery", "slerp", "--rate", "0.05"],
            &format!("{stem}-pose.glb"),
        );
        assert_eq!(own["gltf"]["hierarchy"], true);
        let per = own["channel_keys"].as_array().expect("channels");
        assert!(per.iter().any(|c| c["path"] == "translation"));
        assert!(per.iter().all(|c| c["joint"].is_string()));
        let (a, b) = (
            own["mean_error_mm"].as_f64().expect("measured"),
            pose["mean_error_mm"].as_f64().expect("measured"),
        );
        assert!(
            a < 0.5 * b,
            "{name}: per-channel {a} mm, pose key frames {b} mm"
        );
    }
    let path = fixtures_dir().join("pybvh/cmu_12_01_walk.bvh");
    let path = path.to_str().expect("a UTF-8 path");
    let out = scratch("refused-joints.glb");
    let linear = mokey(&[
        "export",
        path,
        out.to_str().expect("UTF-8"),
        "--per-channel",
        "--recovery",
        "linear",
    ]);
    assert_eq!(linear.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&linear.stderr).contains("--recovery slerp or cubic"));
}

#[test]
fn a_skeletons_joints_on_cubic_curves_beat_their_slerp_and_the_pose_key_frames() {
    for name in ["mass-snu/walk.bvh", "mass-snu/backflip.bvh"] {
        let path = fixtures_dir().join(name);
        let path = path.to_str().expect("a UTF-8 path");
        let stem = name.replace('/', "_");
        let export = |flags: &[&str], out: &str| {
            let out = scratch(&format!("{stem}-{out}"));
            let mut args = vec!["export", path, out.to_str().expect("UTF-8"), "--json"];
            args.extend_from_slice(flags);
            json_of(&mokey(&args))
        };
        let error = |v: &Value| v["mean_error_mm"].as_f64().expect("measured");
        let cubic = export(
            &["--per-channel", "--recovery", "cubic", "--rate", "0.05"],
            "joints-cubic.glb",
        );
        let slerp = export(
            &["--per-channel", "--recovery", "slerp", "--rate", "0.05"],
            "joints-slerp.glb",
        );
        let pose = export(&["--recovery", "cubic", "--rate", "0.05"], "pose-cubic.glb");
        assert_eq!(cubic["recovery"], "cubic");
        assert_eq!(cubic["keys"], slerp["keys"]);
        assert!(
            error(&cubic) < 0.5 * error(&slerp),
            "{name}: cubic {} mm, slerp {} mm",
            error(&cubic),
            error(&slerp)
        );
        assert!(
            error(&cubic) < error(&pose),
            "{name}: per-channel cubic {} mm, pose key frames cubic {} mm",
            error(&cubic),
            error(&pose)
        );
        // extract measures the same curves in f64: the file's error (f32
        // values) differs by rounding only.
        let trc = scratch(&format!("{stem}-joints-cubic.trc"));
        let measured = json_of(&mokey(&[
            "extract",
            path,
            "--per-channel",
            "--recovery",
            "cubic",
            "--rate",
            "0.05",
            "--recovered-trc",
            trc.to_str().expect("UTF-8"),
            "--json",
        ]));
        assert_eq!(measured["keys"], cubic["keys"]);
        let gap = (error(&measured) - error(&cubic)).abs();
        assert!(
            gap < 0.01 + 0.01 * error(&cubic),
            "{name}: extract {} mm, the file {} mm",
            error(&measured),
            error(&cubic)
        );
        assert!(measured["payload_bytes"].as_u64().expect("bytes") > 0);
        // The per-joint key file: recover writes what extract measured,
        // sample for sample.
        let keys = scratch(&format!("{stem}-joints-cubic.mkc"));
        let again = scratch(&format!("{stem}-joints-cubic-again.trc"));
        let wrote = json_of(&mokey(&[
            "extract",
            path,
            "--per-channel",
            "--recovery",
            "cubic",
            "--rate",
            "0.05",
            "-o",
            keys.to_str().expect("UTF-8"),
            "--json",
        ]));
        let bytes = std::fs::read(&keys).expect("the key file");
        assert_eq!(&bytes[..8], b"MOKEYKJ1");
        assert_eq!(wrote["payload_bytes"].as_u64(), Some(bytes.len() as u64));
        let back = mokey(&[
            "recover",
            keys.to_str().expect("UTF-8"),
            "-o",
            again.to_str().expect("UTF-8"),
        ]);
        assert!(
            back.status.success(),
            "{}",
            String::from_utf8_lossy(&back.stderr)
        );
        let (first, second) = (marker_rows(&trc), marker_rows(&again));
        assert!(first.len() > 100, "{name}: a short TRC");
        assert_eq!(first, second, "{name}: recover differs from extract");
    }
}
