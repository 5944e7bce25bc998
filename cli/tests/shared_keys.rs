//! `--share-keys` (issue 29): per-channel keys where channels that move
//! together share their key times, written as glTF with one input
//! accessor per set of key times; at no more bytes than the per-channel
//! split's file, and with less error as played back, on real takes; what
//! it cannot do is refused.

mod common;

use std::collections::BTreeSet;

use common::{export_fixture, mokey};

/// The distinct input accessors of the asset's samplers.
fn input_accessors(bytes: &[u8]) -> usize {
    let asset = gltf::Gltf::from_slice(bytes).expect("a glTF asset");
    let inputs: BTreeSet<usize> = asset
        .animations()
        .flat_map(|a| a.samplers().map(|s| s.input().index()).collect::<Vec<_>>())
        .collect();
    inputs.len()
}

#[test]
fn shared_keys_write_fewer_key_time_sets_in_no_more_bytes_with_less_error() {
    for (name, flags) in [
        ("bmc/walk.trc", ["--recovery", "linear", "--rate", "0.05"]),
        (
            "opensim-core/hist_walk1.trc",
            ["--recovery", "cubic", "--rate", "0.02"],
        ),
        (
            "mass-snu/walk.bvh",
            ["--recovery", "slerp", "--rate", "0.02"],
        ),
    ] {
        let (alone, alone_bytes) = export_fixture(
            name,
            "alone.glb",
            &[&["--per-channel"], &flags[..]].concat(),
        );
        let (shared, shared_bytes) = export_fixture(
            name,
            "shared.glb",
            &[&["--per-channel", "--share-keys"], &flags[..]].concat(),
        );
        let sets = shared["shared_keys"]["key_sets"].as_u64().unwrap() as usize;
        let channels = shared["channels"].as_u64().unwrap() as usize;
        assert!(
            sets < channels,
            "{name}: {sets} sets of {channels} channels"
        );
        // One input accessor per set of key times (on a skeleton, a joint
        // that never turns has no channel at all).
        let (inputs, alone_inputs) = (
            input_accessors(&shared_bytes),
            input_accessors(&alone_bytes),
        );
        assert!(
            inputs < alone_inputs,
            "{name}: {inputs} against {alone_inputs}"
        );
        if !name.ends_with(".bvh") {
            assert_eq!((inputs, alone_inputs), (sets, channels), "{name}");
        }
        assert!(alone["shared_keys"].is_null());
        assert_eq!(
            shared["gltf"]["bytes"].as_u64().unwrap() as usize,
            shared_bytes.len()
        );
        assert!(
            shared_bytes.len() <= alone_bytes.len(),
            "{name}: {} bytes against {}",
            shared_bytes.len(),
            alone_bytes.len()
        );
        let (s, a) = (
            shared["mean_error_mm"].as_f64().unwrap(),
            alone["mean_error_mm"].as_f64().unwrap(),
        );
        assert!(s < a, "{name}: {s} mm against {a} mm");
    }
}

#[test]
fn share_keys_is_refused_where_it_cannot_apply() {
    let walk = mokey_tests::fixtures_dir().join("bmc/walk.trc");
    let walk = walk.to_str().unwrap();
    let out = common::scratch("refused.glb");
    let out = out.to_str().unwrap();
    // Not without per-channel keys.
    let run = mokey(&["export", walk, out, "--share-keys"]);
    assert!(!run.status.success());
    assert!(String::from_utf8_lossy(&run.stderr).contains("--per-channel"));
    // Not to a tolerance (each marker's fewest keys within it).
    let run = mokey(&[
        "extract",
        walk,
        "--per-channel",
        "--share-keys",
        "--max-error",
        "2",
    ]);
    assert!(!run.status.success());
    let said = String::from_utf8_lossy(&run.stderr);
    assert!(
        said.contains("--share-keys") && said.contains("--max-error"),
        "{said}"
    );
}
