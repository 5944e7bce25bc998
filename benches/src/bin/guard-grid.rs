//! Cluster 4's mean recovery error (mm, linear, θ searched for 5 % and 10 %
//! key frames) on the real fixtures for several root-speed guards (m/s; below
//! the guard κ and τ are 0), or with `--lowpass` several root low-pass
//! cutoffs (Hz, 0 for none): how `Guards::default().min_speed_m_per_s` and
//! `Params::default().smoothing_hz` were chosen (`docs/decisions.md`).
//! `guard-grid [--lowpass] [VALUE …]`; the defaults are 0.001 0.02 0.05 0.1
//! m/s and 2 0 4 6 Hz. The last line gives, per value, the geometric mean
//! of the error ratios to the first value's.

use mokey_core::extract::Algorithm;
use mokey_core::pipeline::{self, Request, Target};
use mokey_core::recover::Recovery;
use mokey_core::{LoadOptions, load, trc};

/// (name, fixture, zeros read as gaps): the experiments' four motions, then
/// every other fixture long enough for 5 % to mean a few key frames.
const MOTIONS: [(&str, &str, bool); 17] = [
    ("stand", "bmc/static_run.trc", false),
    ("walk", "opensim-core/test_walking.trc", true),
    ("turn over", "mass-snu/backflip.bvh", false),
    (
        "swing",
        "kineticstoolkit/kinematics_tennis_serve.c3d",
        false,
    ),
    ("walk_free_01", "opensim-core/walk_free_01.trc", false),
    ("hist_walk1", "opensim-core/hist_walk1.trc", false),
    ("bmc walk", "bmc/walk.trc", false),
    ("init100", "opensim-core/init100.trc", false),
    ("test_file_03", "trc-data-reader/test_file_03.trc", false),
    (
        "balancing",
        "pose2sim/S00_P00_T01_BalancingTrial_0-100.trc",
        false,
    ),
    (
        "test_file_06",
        "trc-data-reader/test_file_06_2tab_one_space.trc",
        false,
    ),
    (
        "NaNs with spaces",
        "opensim-core/dataWithNaNsWithSpaces.trc",
        false,
    ),
    (
        "blanks",
        "opensim-core/dataWithBlanksForMissingMarkers.trc",
        false,
    ),
    (
        "std_walking2",
        "opensim-core/std_walking2_markers.trc",
        false,
    ),
    ("cmu walk", "pybvh/cmu_12_01_walk.bvh", false),
    ("snu walk", "mass-snu/walk.bvh", false),
    ("Gait.c3d", "bmc/Gait.c3d", false),
];

fn main() {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let lowpass = args.first().is_some_and(|a| a == "--lowpass");
    if lowpass {
        args.remove(0);
    }
    let unit = if lowpass { "Hz" } else { "m/s" };
    let mut values: Vec<f64> = args.iter().map(|s| s.parse().expect("a number")).collect();
    if values.is_empty() {
        values = if lowpass {
            vec![2.0, 0.0, 4.0, 6.0]
        } else {
            vec![0.001, 0.02, 0.05, 0.1]
        };
    }
    print!("| motion |");
    for v in &values {
        print!(" {v} {unit} 5 % | {v} {unit} 10 % |");
    }
    println!();
    println!("|---|{}", "---|---|".repeat(values.len()));
    // ln(error / the first value's error), per value.
    let mut logs = vec![Vec::new(); values.len()];
    for (name, path, zeros_are_missing) in MOTIONS {
        let bytes = mokey_tests::fixture(path);
        let options = LoadOptions {
            trc: trc::ReadOptions { zeros_are_missing },
        };
        let loaded = load(path, &bytes, None, &options).expect("the fixture loads");
        let (poses, _, _) = loaded.poses(None).expect("the fixture has poses");
        print!("| {name} |");
        let mut first = [0.0; 2];
        for (j, &v) in values.iter().enumerate() {
            for (r, rate) in [0.05, 0.1].into_iter().enumerate() {
                let mut request = Request {
                    algorithm: Algorithm::Cluster4,
                    target: Target::Rate(rate),
                    recovery: Recovery::Linear,
                    ..Request::default()
                };
                if lowpass {
                    request.params.smoothing_hz = (v > 0.0).then_some(v);
                } else {
                    request.params.guards.min_speed_m_per_s = v;
                }
                let out = pipeline::run(&poses, &loaded.motion, &request).expect("runs");
                let e = out.measures.mean_error_mm;
                if j == 0 {
                    first[r] = e;
                }
                logs[j].push((e / first[r]).ln());
                print!(" {e:.3} |");
            }
        }
        println!();
    }
    print!("| geometric mean of the ratios to {} {unit} |", values[0]);
    for l in &logs {
        let g = (l.iter().sum::<f64>() / l.len() as f64).exp();
        print!(" {g:.4} | |");
    }
    println!();
}
