//! Regression on the real fixtures: key-frame counts and errors per
//! algorithm, rate and recovery, against `fixtures/regression.json`. A
//! change that makes any error worse (or changes a count) fails until the
//! table is rewritten on purpose:
//!
//! ```sh
//! MOKEY_UPDATE_REGRESSION=1 cargo test -p mokey-tests --test regression
//! ```

use mokey_core::extract::{Algorithm, Params};
use mokey_core::pipeline::{self, Request, Target};
use mokey_core::recover::Recovery;
use mokey_tests::{fixtures_dir, json, poses};
use serde_json::{Value, json};

const FIXTURES: [(&str, &[Recovery]); 5] = [
    (
        "opensim-core/walk_free_01.trc",
        &[Recovery::Linear, Recovery::Slerp],
    ),
    (
        "opensim-core/init100.trc",
        &[Recovery::Linear, Recovery::Slerp],
    ),
    ("opensim-core/hist_walk1.trc", &[Recovery::Linear]),
    (
        "pose2sim/S00_P00_T01_BalancingTrial_0-100.trc",
        &[Recovery::Linear, Recovery::Slerp],
    ),
    ("trc-data-reader/test_file_03.trc", &[Recovery::Linear]),
];
const RATES: [f64; 2] = [0.05, 0.1];

fn compute() -> Vec<Value> {
    let mut rows = Vec::new();
    for (name, modes) in FIXTURES {
        let (loaded, p) = poses(name);
        for &recovery in modes {
            for algorithm in Algorithm::ALL {
                for rate in RATES {
                    let request = Request {
                        algorithm,
                        target: Target::Rate(rate),
                        params: Params::default(),
                        recovery,
                        refine: false,
                        contact_keys: false,
                        weights: mokey_core::weights::Weights::default(),
                    };
                    let o = pipeline::run(&p, &loaded.motion, &request).expect("the pipeline runs");
                    rows.push(json!({
                        "fixture": name,
                        "algorithm": algorithm.as_str(),
                        "recovery": recovery.as_str(),
                        "rate": rate,
                        "keyframes": o.measures.keyframes,
                        "reference_frames": o.measures.reference_frames,
                        "mean_error_mm": o.measures.mean_error_mm,
                        "max_error_mm": o.measures.max_error_mm,
                    }));
                }
            }
        }
    }
    rows
}

#[test]
fn errors_and_counts_do_not_regress() {
    let rows = compute();
    if std::env::var_os("MOKEY_UPDATE_REGRESSION").is_some() {
        let path = fixtures_dir().join("regression.json");
        let text = serde_json::to_string_pretty(&json!({
            "_comment": "Written by MOKEY_UPDATE_REGRESSION=1 cargo test -p mokey-tests --test regression. Errors in mm; default parameters.",
            "rows": rows,
        }))
        .unwrap();
        std::fs::write(&path, text + "\n").unwrap();
        return;
    }
    let stored = json("regression.json");
    let stored = stored["rows"].as_array().expect("rows");
    assert_eq!(
        stored.len(),
        rows.len(),
        "the table covers other cases: rewrite it on purpose"
    );
    let mut worse = Vec::new();
    for (now, then) in rows.iter().zip(stored) {
        let key = |r: &Value| {
            format!(
                "{} {} {} {}",
                r["fixture"], r["algorithm"], r["recovery"], r["rate"]
            )
        };
        assert_eq!(key(now), key(then), "rows out of order");
        for field in ["keyframes", "reference_frames"] {
            if now[field] != then[field] {
                worse.push(format!(
                    "{}: {field} {} → {}",
                    key(now),
                    then[field],
                    now[field]
                ));
            }
        }
        for field in ["mean_error_mm", "max_error_mm"] {
            let (a, b) = (now[field].as_f64().unwrap(), then[field].as_f64().unwrap());
            if a > b * (1.0 + 1e-9) + 1e-9 {
                worse.push(format!("{}: {field} {b:.6} → {a:.6}", key(now)));
            }
        }
    }
    assert!(
        worse.is_empty(),
        "worse than tests/fixtures/regression.json:\n{}",
        worse.join("\n")
    );
}
