//! The knobs beyond the thesis' own: per-marker weights for a tolerance
//! (issue 27) and the thesis' adaptive thresholds (issue 28), read,
//! refused with the place, and repeatable.

mod common;

use common::{mokey, scratch};
use mokey_tests::fixtures_dir;
use serde_json::Value;

fn fixture_path(name: &str) -> String {
    fixtures_dir().join(name).display().to_string()
}

#[test]
fn weights_guard_the_hands_and_feet_and_bad_ones_are_refused_with_the_place() {
    let path = fixture_path("kineticstoolkit/kinematics_tennis_serve.c3d");
    let file = scratch("weights.txt");
    std::fs::write(&file, "# hands and feet\nends\nRFIN=8, LFIN = 8\n").unwrap();
    let at = format!("@{}", file.display());
    let out = mokey(&[
        "extract",
        &path,
        "--max-error",
        "4",
        "--weights",
        &at,
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let weights = v["weights"].as_array().unwrap();
    assert_eq!(weights.len(), 12, "{weights:?}");
    let fin = weights
        .iter()
        .find(|w| w["marker"] == "Derrick:RFIN")
        .unwrap();
    assert_eq!(
        (fin["weight"].as_f64(), fin["tolerance_mm"].as_f64()),
        (Some(8.0), Some(0.5))
    );
    for (spec, says) in [
        (
            "RFIN=x",
            "--weights: line 1, `RFIN=x`: the weight is not a number",
        ),
        ("NOSE=2", "no marker or joint named \"NOSE\""),
        ("RFIN", "expected NAME=WEIGHT or ends"),
    ] {
        let out = mokey(&["extract", &path, "--max-error", "4", "--weights", spec]);
        assert_eq!(out.status.code(), Some(2), "{spec}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(says), "{spec}: {err}");
    }
    std::fs::write(&file, "ends\nRFIN=-1\n").unwrap();
    let out = mokey(&["extract", &path, "--max-error", "4", "--weights", &at]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("weights.txt: line 2"), "{err}");
    // Weights bound a tolerance: without one they are refused.
    let out = mokey(&["extract", &path, "--weights", "ends"]);
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn adaptive_thresholds_run_in_one_pass_and_repeat_with_their_seed() {
    let path = fixture_path("opensim-core/hist_walk1.trc");
    let run = |extra: &[&str]| {
        let mut args = vec![
            "extract",
            path.as_str(),
            "--algorithm",
            "cluster1",
            "--json",
        ];
        args.extend_from_slice(extra);
        mokey(&args)
    };
    let keys = |o: &std::process::Output| {
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let v: Value = serde_json::from_slice(&o.stdout).unwrap();
        v["keyframes"].as_array().unwrap().clone()
    };
    let a = keys(&run(&["--adaptive", "2", "--seed", "5"]));
    assert_eq!(a, keys(&run(&["--adaptive", "2", "--seed", "5"])));
    assert_ne!(a, keys(&run(&["--adaptive", "2", "--seed", "6"])));
    keys(&run(&["--adaptive", "1", "--count", "30"]));
    for (extra, says) in [
        (&["--adaptive", "3"][..], "--adaptive: expected 1 or 2"),
        (&["--adaptive", "1", "--threshold", "5"][..], "adaptive"),
    ] {
        let o = run(extra);
        assert_eq!(o.status.code(), Some(2), "{extra:?}");
        assert!(
            String::from_utf8_lossy(&o.stderr).contains(says),
            "{extra:?}"
        );
    }
    let o = mokey(&[
        "extract",
        &path,
        "--algorithm",
        "cluster4",
        "--adaptive",
        "1",
    ]);
    assert_eq!(o.status.code(), Some(2));
}
