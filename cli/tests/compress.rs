//! `mokey export --compress` (issue 29, part 3): translations on a
//! power-of-two grid of metres, LINEAR rotations as normalised 16-bit
//! integers, the animation's buffer views through
//! meshoptimizer's codec (`EXT_meshopt_compression`). Read back here by
//! hand (the GLB, its JSON, meshoptimizer's decoder): the decoded keys are
//! the plain asset's keys on the grid, bit for bit, and the error moves by
//! no more than half a grid step. three.js's own decoder plays the same
//! files in `scripts/gltf-check.sh`.

#![expect(
    clippy::unwrap_used,
    reason = "helpers outside #[test] fns fail loudly too"
)]

mod common;

use common::{export_fixture, mokey, scratch};
use mokey_tests::fixtures_dir;
use serde_json::Value;

/// One export: its `--json` report, the GLB's JSON and binary chunk.
struct Asset {
    report: Value,
    json: Value,
    bin: Vec<u8>,
}

fn export(name: &str, out: &str, flags: &[&str]) -> Asset {
    let (report, bytes) = export_fixture(name, out, flags);
    let glb = gltf::binary::Glb::from_slice(&bytes).unwrap();
    Asset {
        report,
        json: serde_json::from_slice(&glb.json).unwrap(),
        bin: glb.bin.map(|b| b.into_owned()).unwrap_or_default(),
    }
}

/// The bytes of buffer view `v` as a reader sees them: decoded by
/// meshoptimizer where the view is compressed.
fn view_bytes(asset: &Asset, v: usize) -> Vec<u8> {
    let view = &asset.json["bufferViews"][v];
    let number = |x: &Value| x.as_u64().unwrap_or(0) as usize;
    let ext = &view["extensions"]["EXT_meshopt_compression"];
    if ext.is_null() {
        let at = number(&view["byteOffset"]);
        return asset.bin[at..at + number(&view["byteLength"])].to_vec();
    }
    assert_eq!(ext["mode"], "ATTRIBUTES");
    assert_eq!(ext["buffer"], 0, "the data is in the GLB's chunk");
    assert_eq!(view["buffer"], 1, "the view's own layout is the fallback's");
    let at = number(&ext["byteOffset"]);
    let encoded = &asset.bin[at..at + number(&ext["byteLength"])];
    let (stride, count) = (number(&ext["byteStride"]), number(&ext["count"]));
    assert_eq!(stride * count, number(&view["byteLength"]));
    // Decoded a 4-byte word at a time (every stride is a multiple of 4).
    let words: Vec<[u8; 4]> = match stride {
        4 => decode::<1>(encoded, count),
        8 => decode::<2>(encoded, count),
        12 => decode::<3>(encoded, count),
        36 => decode::<9>(encoded, count),
        16 => decode::<4>(encoded, count),
        48 => decode::<12>(encoded, count),
        s => panic!("stride {s}"),
    };
    words.concat()
}

fn decode<const W: usize>(encoded: &[u8], count: usize) -> Vec<[u8; 4]> {
    #[derive(Clone, Copy, Default, PartialEq)]
    struct Word([u8; 4]);
    #[derive(Clone, Copy, PartialEq)]
    struct Element<const W: usize>([Word; W]);
    impl<const W: usize> Default for Element<W> {
        fn default() -> Self {
            Self([Word::default(); W])
        }
    }
    let decoded: Vec<Element<W>> = meshopt::decode_vertex_buffer(encoded, count).unwrap();
    decoded
        .iter()
        .flat_map(|e| e.0.iter().map(|w| w.0))
        .collect()
}

/// Every animation output's values, as f32s, in the asset's order.
fn outputs(asset: &Asset) -> Vec<Vec<f32>> {
    let json = &asset.json;
    json["animations"][0]["samplers"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| {
            let a = &json["accessors"][s["output"].as_u64().unwrap() as usize];
            assert_eq!(a["componentType"], 5126, "translations are f32");
            let width = if a["type"] == "VEC3" { 3 } else { 4 };
            let count = a["count"].as_u64().unwrap() as usize;
            let bytes = view_bytes(asset, a["bufferView"].as_u64().unwrap() as usize);
            let at = a["byteOffset"].as_u64().unwrap_or(0) as usize;
            bytes[at..at + 4 * width * count]
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                .collect()
        })
        .collect()
}

fn mean(report: &Value) -> f64 {
    report["mean_error_mm"].as_f64().unwrap()
}

#[test]
fn compressed_keys_are_the_plain_keys_on_the_grid_and_the_file_is_smaller() {
    let name = "opensim-core/test_walking.trc";
    for recovery in ["linear", "cubic"] {
        let plain = export(
            name,
            &format!("plain-{recovery}.glb"),
            &["--recovery", recovery],
        );
        let packed = export(
            name,
            &format!("packed-{recovery}.glb"),
            &["--recovery", recovery, "--compress"],
        );
        let grid = (-17.0f64).exp2();
        let g = &packed.report["gltf"];
        assert_eq!(g["compression"], "EXT_meshopt_compression", "{recovery}");
        assert_eq!(g["grid_mm"].as_f64(), Some(grid * 1e3), "{recovery}");
        assert!(plain.report["gltf"]["compression"].is_null());
        let required = packed.json["extensionsRequired"].as_array().unwrap();
        assert!(required.iter().any(|e| e == "EXT_meshopt_compression"));
        assert_eq!(
            packed.json["buffers"][1]["extensions"]["EXT_meshopt_compression"]["fallback"],
            true
        );
        assert!(packed.json["buffers"][1]["uri"].is_null());
        let (a, b) = (outputs(&plain), outputs(&packed));
        assert_eq!(a.len(), b.len());
        for (x, y) in a.iter().zip(&b) {
            let rounded: Vec<f32> = x
                .iter()
                .map(|&v| ((f64::from(v) / grid).round() * grid) as f32)
                .collect();
            assert_eq!(&rounded, y, "{recovery}: decoded keys, bit for bit");
        }
        // Each key moves by at most half a step per axis: √3/2 of one.
        let moved = (mean(&packed.report) - mean(&plain.report)).abs();
        assert!(
            moved <= 3f64.sqrt() / 2.0 * grid * 1e3,
            "{recovery}: {moved} mm"
        );
        let (small, large) = (
            packed.report["gltf"]["bytes"].as_f64().unwrap(),
            plain.report["gltf"]["bytes"].as_f64().unwrap(),
        );
        assert!(small < 0.8 * large, "{recovery}: {small} against {large}");
    }
}

#[test]
fn per_channel_keys_compress_too() {
    let name = "opensim-core/test_walking.c3d";
    let plain = export(name, "channels-plain.glb", &["--per-channel"]);
    let packed = export(
        name,
        "channels-packed.glb",
        &["--per-channel", "--compress", "--grid-mm", "0.1"],
    );
    let grid = (-14.0f64).exp2();
    assert_eq!(packed.report["gltf"]["grid_mm"].as_f64(), Some(grid * 1e3));
    assert_eq!(packed.report["keys"], plain.report["keys"]);
    for (x, y) in outputs(&plain).iter().zip(&outputs(&packed)) {
        for (&v, &w) in x.iter().zip(y) {
            assert_eq!(((f64::from(v) / grid).round() * grid) as f32, w);
        }
    }
    let moved = (mean(&packed.report) - mean(&plain.report)).abs();
    assert!(moved <= 3f64.sqrt() / 2.0 * grid * 1e3, "{moved} mm");
    assert!(packed.report["gltf"]["bytes"].as_u64() < plain.report["gltf"]["bytes"].as_u64());
}

#[test]
fn where_compressing_saves_nothing_the_asset_is_the_plain_one_and_says_so() {
    // 5 frames of 2 markers: the views are a few dozen bytes each.
    let packed = export(
        "opensim-core/exampleFormat.trc",
        "tiny.glb",
        &["--compress"],
    );
    assert!(packed.report["gltf"]["compression"].is_null());
    assert!(packed.json["extensionsUsed"].is_null());
    assert_eq!(packed.json["buffers"].as_array().unwrap().len(), 1);
    // Nor is the grid applied: the file is the plain export, byte for byte.
    assert!(packed.report["gltf"]["grid_mm"].is_null());
    let plain = export("opensim-core/exampleFormat.trc", "tiny-plain.glb", &[]);
    assert_eq!(packed.json, plain.json);
    assert_eq!(packed.bin, plain.bin);
    assert_eq!(
        packed.report["mean_error_mm"],
        plain.report["mean_error_mm"]
    );
}

#[test]
fn a_grid_that_is_not_a_length_is_refused_with_exit_2() {
    let file = fixtures_dir().join("opensim-core/init100.trc");
    let out = scratch("refused.glb");
    for bad in ["-1", "nan", "5000"] {
        let run = mokey(&[
            "export",
            file.to_str().unwrap(),
            out.to_str().unwrap(),
            "--grid-mm",
            bad,
        ]);
        assert_eq!(run.status.code(), Some(2), "{bad}");
        assert!(
            String::from_utf8_lossy(&run.stderr).contains("--grid-mm"),
            "{bad}: {}",
            String::from_utf8_lossy(&run.stderr)
        );
    }
}

/// The sampler outputs of LINEAR rotation channels, by target node: each
/// key's four components as the file stores them (normalised `SHORT`s
/// dequantised as glTF says, or f32s).
fn rotations(asset: &Asset) -> std::collections::BTreeMap<u64, Vec<[f64; 4]>> {
    let json = &asset.json;
    let animation = &json["animations"][0];
    animation["channels"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["target"]["path"] == "rotation")
        .map(|c| {
            let sampler = &animation["samplers"][c["sampler"].as_u64().unwrap() as usize];
            (c["target"]["node"].as_u64().unwrap(), sampler)
        })
        .filter(|(_, s)| s["interpolation"] == "LINEAR")
        .map(|(node, s)| {
            let a = &json["accessors"][s["output"].as_u64().unwrap() as usize];
            let count = a["count"].as_u64().unwrap() as usize;
            let bytes = view_bytes(asset, a["bufferView"].as_u64().unwrap() as usize);
            let at = a["byteOffset"].as_u64().unwrap_or(0) as usize;
            let values: Vec<f64> = if a["componentType"] == 5122 {
                assert_eq!(a["normalized"], true);
                bytes[at..at + 8 * count]
                    .chunks_exact(2)
                    .map(|b| (f64::from(i16::from_le_bytes([b[0], b[1]])) / 32767.0).max(-1.0))
                    .collect()
            } else {
                assert_eq!(a["componentType"], 5126);
                bytes[at..at + 16 * count]
                    .chunks_exact(4)
                    .map(|b| f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]])))
                    .collect()
            };
            let keys = values
                .chunks_exact(4)
                .map(|v| [v[0], v[1], v[2], v[3]])
                .collect();
            (node, keys)
        })
        .collect()
}

#[test]
fn a_skeletons_rotations_compress_to_the_nearest_16_bit_step() {
    for name in ["mass-snu/backflip.bvh", "pybvh/cmu_12_01_walk.bvh"] {
        let stem = name.replace('/', "_");
        let flags = ["--recovery", "slerp"];
        let plain = export(name, &format!("{stem}-slerp-plain.glb"), &flags);
        let packed = export(
            name,
            &format!("{stem}-slerp-packed.glb"),
            &["--recovery", "slerp", "--compress"],
        );
        assert_eq!(packed.report["gltf"]["rotations"], "i16", "{name}");
        assert_eq!(plain.report["gltf"]["rotations"], "f32", "{name}");
        let (a, b) = (rotations(&plain), rotations(&packed));
        assert!(!b.is_empty(), "{name}: no LINEAR rotation channels");
        let step = 1.0 / 32767.0;
        for (node, x) in &a {
            let Some(y) = b.get(node) else {
                // Held still: every key within half a step of the node's
                // rotation, which is unit (f32).
                let r = &packed.json["nodes"][*node as usize]["rotation"];
                let r: Vec<f64> = (0..4).map(|i| r[i].as_f64().unwrap()).collect();
                for p in x {
                    for (u, v) in p.iter().zip(&r) {
                        assert!(
                            (u - v).abs() <= 0.5 * step + 1e-7,
                            "{name}: {p:?} held at {r:?}"
                        );
                    }
                }
                let length = r.iter().map(|v| v * v).sum::<f64>().sqrt();
                assert!((length - 1.0).abs() < 1e-6, "{name}: {length}");
                continue;
            };
            assert_eq!(x.len(), y.len(), "{name}");
            for (p, q) in x.iter().zip(y) {
                // The nearest step to the key, component by component (to
                // f32's rounding), so unit to within a step.
                for (u, v) in p.iter().zip(q) {
                    assert!(
                        (u - v).abs() <= 0.5 * step + 1e-7,
                        "{name}: {p:?} against {q:?}"
                    );
                }
                let length = q.iter().map(|v| v * v).sum::<f64>().sqrt();
                assert!((length - 1.0).abs() <= step, "{name}: length {length}");
            }
        }
        // The error the file plays: moved by the rounding only.
        let moved = (mean(&packed.report) - mean(&plain.report)).abs();
        assert!(
            moved < 0.05 + 0.01 * mean(&plain.report),
            "{name}: {moved} mm"
        );
        let (small, large) = (
            packed.report["gltf"]["bytes"].as_f64().unwrap(),
            plain.report["gltf"]["bytes"].as_f64().unwrap(),
        );
        assert!(small < 0.95 * large, "{name}: {small} against {large}");
    }
}

#[test]
fn a_zero_grid_keeps_every_value_and_compresses_losslessly() {
    // `--grid-mm 0`: nothing rounded, rotations f32 too; the codec alone.
    for name in ["mass-snu/backflip.bvh", "pybvh/cmu_12_01_walk.bvh"] {
        let stem = name.replace('/', "_");
        let plain = export(
            name,
            &format!("{stem}-slerp-plain0.glb"),
            &["--recovery", "slerp"],
        );
        let packed = export(
            name,
            &format!("{stem}-slerp-lossless.glb"),
            &["--recovery", "slerp", "--compress", "--grid-mm", "0"],
        );
        let g = &packed.report["gltf"];
        assert_eq!(g["rotations"], "f32", "{name}");
        assert_eq!(g["compression"], "EXT_meshopt_compression", "{name}");
        assert!(g["grid_mm"].is_null(), "{name}");
        assert_eq!(rotations(&plain), rotations(&packed), "{name}");
        assert_eq!(
            packed.report["mean_error_mm"],
            plain.report["mean_error_mm"]
        );
        assert!(
            g["bytes"].as_u64().unwrap() < plain.report["gltf"]["bytes"].as_u64().unwrap(),
            "{name}"
        );
    }
}
