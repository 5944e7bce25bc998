//! Foot skate (issue 27, part 3): `extract --json` reports the skating
//! ratio of the source and of the recovered motion, and on the walking
//! fixtures the default (cubic, near-optimal at 5 %) keeps the feet as
//! planted as the source had them (within 0.01), where linear recovery
//! does not on every take.
#![expect(clippy::unwrap_used, reason = "tests")]

mod common;

use common::mokey;
use mokey_tests::WALKS;
use serde_json::Value;

fn skate(file: &str, extra: &[&str]) -> Value {
    let path = mokey_tests::fixtures_dir().join(file).display().to_string();
    let mut args = vec!["extract", path.as_str(), "--json"];
    args.extend_from_slice(extra);
    let out = mokey(&args);
    assert!(
        out.status.success(),
        "{file}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    v["foot_skate"].clone()
}

fn ratio(v: &Value, which: &str) -> f64 {
    v[which]["ratio"].as_f64().unwrap()
}

#[test]
fn the_default_keeps_the_feet_as_planted_as_the_source() {
    let mut linear_over = 0;
    for file in WALKS {
        let s = skate(file, &[]);
        let feet = s["feet"].as_array().unwrap();
        assert!(feet.len() >= 4, "{file}: feet {feet:?}");
        let (source, recovered) = (ratio(&s, "source"), ratio(&s, "recovered"));
        assert!((0.0..=1.0).contains(&source), "{file}: {source}");
        assert!(
            recovered <= source + 0.01,
            "{file}: the recovery skates {recovered:.4} against the source's {source:.4}"
        );
        assert!(s["source"]["contact_pairs"].as_u64().unwrap() > 0, "{file}");
        // With contact keys on (the target, at the default 5 %).
        let c = skate(file, &["--contact-keys"]);
        let held = ratio(&c, "recovered");
        assert!(
            held <= source + 0.01,
            "{file}: with contact keys the recovery skates {held:.4} against {source:.4}"
        );
        assert!(
            !c["events"].as_array().unwrap().is_empty(),
            "{file}: no contact event"
        );
        let l = skate(file, &["--recovery", "linear"]);
        assert_eq!(
            ratio(&l, "source"),
            source,
            "{file}: the source's is the source's"
        );
        if ratio(&l, "recovered") > source + 0.01 {
            linear_over += 1;
        }
    }
    // The measure tells recoveries apart: linear lets the feet slide more.
    assert!(
        linear_over >= 2,
        "linear over the bound on {linear_over} takes"
    );
}

#[test]
fn feet_are_named_in_the_report_and_a_shank_is_not_a_foot() {
    let s = skate("opensim-core/walk_free_01.trc", &["--algorithm", "uniform"]);
    let feet: Vec<&str> = s["feet"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f.as_str().unwrap())
        .collect();
    assert!(
        feet.contains(&"R.Heel") && feet.contains(&"L.Toe.Tip"),
        "{feet:?}"
    );
    assert!(!feet.iter().any(|f| f.contains("Shank")), "{feet:?}");
    assert_eq!(s["up"], "y");
}
