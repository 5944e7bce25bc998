//! `mokey export` (issue 25): the glTF asset holds the key frames and
//! nothing else — a key exactly where the source has the sample at a key
//! frame, its value the source's position there in metres and glTF's axes,
//! at frame / rate seconds — read back with the `gltf` crate. The
//! independent checks (the Khronos validator, three.js's playback) are
//! `scripts/gltf-check.sh`.

#![expect(
    clippy::unwrap_used,
    reason = "helpers outside #[test] fns fail loudly too"
)]

mod common;

use common::{export_fixture, mokey, scratch};
use mokey_core::motion::is_present;
use mokey_tests::{fixtures_dir, poses};
use serde_json::Value;

/// Exports `name` with the default request but linear recovery, and
/// reads the asset back.
fn export(name: &str, file: &str) -> (Value, gltf::Gltf) {
    export_with(name, file, &["--recovery", "linear"])
}

/// [`export`] with more flags.
fn export_with(name: &str, file: &str, flags: &[&str]) -> (Value, gltf::Gltf) {
    let (report, bytes) = export_fixture(name, file, flags);
    (report, gltf::Gltf::from_slice(&bytes).unwrap())
}

/// Every key of every channel, against the source.
fn keys_are_the_sources_samples_at_key_frames(name: &str, file: &str, z_up: bool) {
    let (report, asset) = export(name, file);
    let (_, p) = poses(name);
    let names = p.skeleton().names();
    let n = p.node_count();
    assert_eq!(report["gltf"]["turned_from_z_up"], z_up, "{name}");
    let anchors: Vec<usize> = report["keyframes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f.as_u64().unwrap() as usize)
        .collect();
    assert_eq!(
        report["reference_frames"], 0,
        "{name}: the default keeps no reference frames"
    );
    let blob = asset.blob.clone().unwrap_or_else(|| {
        // A .gltf: the buffer is its data URI.
        let uri = asset.buffers().next().unwrap().source();
        let gltf::buffer::Source::Uri(uri) = uri else {
            panic!("{name}: no buffer")
        };
        use base64::Engine as _;
        base64::engine::general_purpose::STANDARD
            .decode(uri.split_once(',').unwrap().1)
            .unwrap()
    });
    let nodes: Vec<_> = asset.nodes().collect();
    assert_eq!(nodes.len(), n + 1, "{name}: a node per marker and the root");
    for (i, node) in nodes.iter().take(n).enumerate() {
        assert_eq!(node.name(), Some(names[i].as_str()), "{name}: node {i}");
    }
    let animation = asset.animations().next().unwrap();
    let mpu = p.metres_per_unit();
    let turn = |q: glam::DVec3| {
        let m = q * mpu;
        if z_up {
            [m.x, m.z, -m.y]
        } else {
            [m.x, m.y, m.z]
        }
    };
    let mut keys = 0;
    let mut with_channel = vec![false; n];
    for channel in animation.channels() {
        let node = channel.target().node().index();
        assert!(node < n, "{name}: only marker nodes move");
        assert_eq!(
            channel.target().property(),
            gltf::animation::Property::Translation
        );
        assert_eq!(
            channel.sampler().interpolation(),
            gltf::animation::Interpolation::Linear
        );
        with_channel[node] = true;
        let reader = channel.reader(|_| Some(blob.as_slice()));
        let times: Vec<f32> = reader.read_inputs().unwrap().collect();
        let gltf::animation::util::ReadOutputs::Translations(values) =
            reader.read_outputs().unwrap()
        else {
            panic!("{name}: translations")
        };
        let values: Vec<[f32; 3]> = values.collect();
        // A key exactly at each key frame where the source has the sample.
        let expected: Vec<usize> = anchors
            .iter()
            .copied()
            .filter(|&f| is_present(p.original(f)[node]))
            .collect();
        assert_eq!(times.len(), expected.len(), "{name} {}", names[node]);
        for ((t, v), &f) in times.iter().zip(&values).zip(&expected) {
            assert_eq!(
                *t,
                (f as f64 / p.rate_hz()) as f32,
                "{name} {}",
                names[node]
            );
            let want = turn(p.original(f)[node]);
            for k in 0..3 {
                assert!(
                    (f64::from(v[k]) - want[k]).abs() < 1e-5,
                    "{name} {} frame {f}: {v:?} against {want:?}",
                    names[node]
                );
            }
        }
        keys += times.len();
    }
    assert_eq!(report["gltf"]["keys"], keys, "{name}");
    // A node without a channel has no sample at any key frame.
    for (node, has) in with_channel.iter().enumerate() {
        if !has {
            assert!(
                anchors.iter().all(|&f| !is_present(p.original(f)[node])),
                "{name}: {} has samples at key frames but no channel",
                names[node]
            );
        }
    }
}

#[test]
fn the_asset_holds_the_sources_samples_at_key_frames_and_nothing_else() {
    // Y-up captures: one with gaps (bmc's walk, 27 virtual markers never
    // present), one as .gltf.
    keys_are_the_sources_samples_at_key_frames("bmc/walk.trc", "bmc.glb", false);
    keys_are_the_sources_samples_at_key_frames("opensim-core/walk_free_01.trc", "free.gltf", false);
    keys_are_the_sources_samples_at_key_frames("opensim-core/hist_walk1.trc", "hist.glb", true);
    // Z-up captures, turned to +Y up.
    keys_are_the_sources_samples_at_key_frames("opensim-core/test_walking.c3d", "walk.glb", true);
    keys_are_the_sources_samples_at_key_frames(
        "opensim-core/std_walking2_markers.trc",
        "std.glb",
        true,
    );
}

#[test]
fn the_reported_error_is_the_assets_and_a_5_percent_asset_is_smaller_than_its_source() {
    for name in [
        "opensim-core/test_walking.trc",
        "bmc/Gait.c3d",
        "pybvh/cmu_12_01_walk.bvh",
    ] {
        let (report, _) = export(name, "size.glb");
        let bytes = report["gltf"]["bytes"].as_u64().unwrap();
        let source = report["gltf"]["source_bytes"].as_u64().unwrap();
        assert!(
            bytes < source / 10,
            "{name}: {bytes} bytes against the source's {source}"
        );
        let e = report["mean_error_mm"].as_f64().unwrap();
        assert!(e.is_finite() && e > 0.0, "{name}: {e}");
    }
}

#[test]
fn cubic_recovery_exports_as_cubicspline_keys_with_the_error_extract_measured() {
    for name in [
        "opensim-core/test_walking.trc",
        "bmc/walk.trc",
        "pybvh/cmu_12_01_walk.bvh",
    ] {
        // The default recovery is cubic.
        let (report, asset) = export_with(name, "cubic.glb", &[]);
        let (linear, _) = export(name, "linear.glb");
        let (_, p) = poses(name);
        let blob = asset.blob.clone().unwrap();
        let anchors = report["keyframes"].as_array().unwrap().len();
        let mut keys = 0;
        for channel in asset.animations().next().unwrap().channels() {
            assert_eq!(
                channel.sampler().interpolation(),
                gltf::animation::Interpolation::CubicSpline,
                "{name}"
            );
            let reader = channel.reader(|_| Some(blob.as_slice()));
            let times = reader.read_inputs().unwrap().count();
            let values = match reader.read_outputs().unwrap() {
                gltf::animation::util::ReadOutputs::Translations(v) => v.count(),
                gltf::animation::util::ReadOutputs::Rotations(v) => v.into_f32().count(),
                _ => panic!("{name}: translations or rotations"),
            };
            // In-tangent, value and out-tangent per key.
            assert_eq!(values, 3 * times, "{name}");
            assert!(times <= anchors);
            keys += times;
        }
        assert_eq!(report["gltf"]["keys"], keys, "{name}");
        // The asset as written plays what extract measured (f32 aside),
        // at a fraction of the linear asset's error.
        let path = fixtures_dir().join(name);
        let run = mokey(&[
            "extract",
            "--json",
            "--recovery",
            "cubic",
            path.to_str().unwrap(),
        ]);
        let extract: Value = serde_json::from_slice(&run.stdout).unwrap();
        let (e, want) = (
            report["mean_error_mm"].as_f64().unwrap(),
            extract["mean_error_mm"].as_f64().unwrap(),
        );
        assert!(
            (e - want).abs() < 0.01,
            "{name}: {e} as written, {want} extracted"
        );
        let l = linear["mean_error_mm"].as_f64().unwrap();
        assert!(e < 0.5 * l, "{name}: cubic {e} mm, linear {l} mm");
        assert_eq!(report["recovery"], "cubic", "{name}");
        // A skeleton's cubic recovery is its joint tree, moved as glTF moves
        // one: rotations and the root's path on curves.
        assert_eq!(
            report["gltf"]["hierarchy"],
            name.ends_with(".bvh"),
            "{name}"
        );
        assert!(p.frame_count() > anchors);
    }
}

#[test]
fn a_channel_of_one_key_is_linear_since_cubicspline_needs_two() {
    // Markers present at one key frame only (gaps elsewhere), and a take of
    // few frames: the validator refuses a CUBICSPLINE sampler of one key.
    for name in [
        "opensim-core/exampleFormat.trc",
        "opensim-core/dataWithBlanksForMissingMarkers.trc",
    ] {
        let (_, asset) = export_with(name, "one.glb", &[]);
        let blob = asset.blob.clone().unwrap();
        let mut one = 0;
        for channel in asset.animations().next().unwrap().channels() {
            let reader = channel.reader(|_| Some(blob.as_slice()));
            let times = reader.read_inputs().unwrap().count();
            let want = if times < 2 {
                one += 1;
                gltf::animation::Interpolation::Linear
            } else {
                gltf::animation::Interpolation::CubicSpline
            };
            assert_eq!(channel.sampler().interpolation(), want, "{name}");
        }
        assert!(one > 0, "{name}: no channel of one key");
    }
}

#[test]
fn what_cannot_be_exported_is_refused_with_exit_2() {
    let file = fixtures_dir().join("opensim-core/init100.trc");
    let out = scratch("refused.glb");
    let slerp = mokey(&[
        "export",
        file.to_str().unwrap(),
        out.to_str().unwrap(),
        "--recovery",
        "slerp",
    ]);
    assert_eq!(slerp.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&slerp.stderr).contains("linear recovery"));
    let obj = mokey(&[
        "export",
        file.to_str().unwrap(),
        scratch("refused.obj").to_str().unwrap(),
    ]);
    assert_eq!(obj.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&obj.stderr).contains(".glb or .gltf"));
}

#[test]
fn a_skeleton_with_slerp_exports_as_its_joint_tree_and_plays_mokeys_recovery() {
    let name = "pybvh/cmu_12_01_walk.bvh";
    let file = fixtures_dir().join(name);
    let out = scratch("tree.glb");
    let run = mokey(&[
        "export",
        "--json",
        "--recovery",
        "slerp",
        file.to_str().unwrap(),
        out.to_str().unwrap(),
    ]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let report: Value = serde_json::from_slice(&run.stdout).unwrap();
    assert_eq!(report["gltf"]["hierarchy"], true);
    let extract = mokey(&[
        "extract",
        "--json",
        "--recovery",
        "slerp",
        file.to_str().unwrap(),
    ]);
    let extracted: Value = serde_json::from_slice(&extract.stdout).unwrap();
    // Every sample is present in a BVH, so the asset plays exactly Mokey's
    // slerp recovery, but for f32.
    let (written, recovered) = (
        report["mean_error_mm"].as_f64().unwrap(),
        extracted["mean_error_mm"].as_f64().unwrap(),
    );
    assert!(
        (written - recovered).abs() < 1e-3,
        "{written} against {recovered}"
    );
    let asset = gltf::Gltf::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    let blob = asset.blob.clone().unwrap();
    let (loaded, _) = poses(name);
    let skeleton = &loaded.skeleton;
    let nodes: Vec<_> = asset.nodes().collect();
    assert_eq!(nodes.len(), skeleton.len() + 1);
    // The tree is the skeleton's: each joint's children are its own.
    for (i, node) in nodes.iter().take(skeleton.len()).enumerate() {
        assert_eq!(node.name(), Some(skeleton.names()[i].as_str()));
        let mut children: Vec<usize> = node.children().map(|c| c.index()).collect();
        children.sort_unstable();
        let want: Vec<usize> = (0..skeleton.len())
            .filter(|&c| skeleton.parent(c) == Some(i))
            .collect();
        assert_eq!(children, want, "{}", skeleton.names()[i]);
    }
    let animation = asset.animations().next().unwrap();
    let mut rotations = 0;
    for channel in animation.channels() {
        let reader = channel.reader(|_| Some(blob.as_slice()));
        if let Some(gltf::animation::util::ReadOutputs::Rotations(r)) = reader.read_outputs() {
            rotations += 1;
            let keys: Vec<[f32; 4]> = r.into_f32().collect();
            for q in &keys {
                let norm = q.iter().map(|x| x * x).sum::<f32>().sqrt();
                assert!((norm - 1.0).abs() < 1e-5, "a unit quaternion: {q:?}");
            }
            // Consecutive keys on one side: glTF's slerp takes Mokey's arc.
            for w in keys.windows(2) {
                let dot: f32 = (0..4).map(|k| w[0][k] * w[1][k]).sum();
                assert!(dot >= 0.0, "{:?} then {:?}", w[0], w[1]);
            }
        }
    }
    assert!(rotations > 10, "{rotations} rotation channels");
}
