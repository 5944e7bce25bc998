//! The app's default timed as a user meets it, on the four motions of
//! `docs/experiments/`: the one precomputation per file (the
//! near-optimum's segment-cost table) and then each change of the rate
//! (the dynamic programme, the banded passes, recovery, measures and the
//! key-frame file), against the optimum's own table. Best of 3, printed
//! as `motion recovery algorithm step ms`; arguments pick motions and
//! `near` skips the optimum (its 2 % tables take a minute natively);
//! `MOKEY_RECOVERY=linear|cubic|slerp` picks one recovery, `MOKEY_RUNS=N`
//! times each rate change best of N. `stand-x8` (only
//! when named) is the browser test's 12 000-frame drop: the stand tiled
//! eight times (synthetic by construction), with the dropped file's whole
//! request at 5 % timed first, as the app's engine runs it.

/// The system allocator with large blocks on huge pages (see `alloc/`).
#[global_allocator]
static ALLOCATOR: mokey_alloc::HugePages = mokey_alloc::HugePages;

use std::time::Instant;

use mokey_core::LoadOptions;
use mokey_core::pipeline::{self, CachedTable, Request, Target};
use mokey_core::recover::Recovery;
use mokey_core::trc::ReadOptions;

/// (name, file name, bytes, zeros are gaps): compiled in, so the same
/// binary runs as wasm under node's WASI (`scripts/bench-wasm.sh near`).
const MOTIONS: [(&str, &str, &[u8], bool); 4] = [
    (
        "stand",
        "static_run.trc",
        include_bytes!("../../../tests/fixtures/bmc/static_run.trc"),
        false,
    ),
    (
        "walk",
        "test_walking.trc",
        include_bytes!("../../../tests/fixtures/opensim-core/test_walking.trc"),
        true,
    ),
    (
        "turn-over",
        "backflip.bvh",
        include_bytes!("../../../tests/fixtures/mass-snu/backflip.bvh"),
        false,
    ),
    (
        "swing",
        "kinematics_tennis_serve.c3d",
        include_bytes!("../../../tests/fixtures/kineticstoolkit/kinematics_tennis_serve.c3d"),
        false,
    ),
];

fn best<T>(f: impl FnMut() -> T) -> (f64, T) {
    best_of(3, f)
}

fn best_of<T>(runs: usize, mut f: impl FnMut() -> T) -> (f64, T) {
    let mut best = f64::INFINITY;
    let mut out = None;
    for _ in 0..runs.max(1) {
        let t = Instant::now();
        let v = f();
        best = best.min(t.elapsed().as_secs_f64() * 1e3);
        out = Some(v);
    }
    (
        best,
        out.unwrap_or_else(|| unreachable!("ran at least once")),
    )
}

/// The browser test's tiled take (`scripts/browser-test.sh`): a TRC's rows
/// `copies` times, frames and times renumbered at 150 Hz.
fn tiled(bytes: &[u8], copies: usize) -> Vec<u8> {
    let text = String::from_utf8_lossy(bytes);
    let lines: Vec<&str> = text.split('\n').collect();
    let rows: Vec<&str> = lines[5..]
        .iter()
        .copied()
        .filter(|l| {
            let first = l.split('\t').next().unwrap_or("").trim();
            !first.is_empty() && first.bytes().all(|b| b.is_ascii_digit())
        })
        .collect();
    let mut head: Vec<String> = lines[..5].iter().map(|l| (*l).to_owned()).collect();
    let mut fields: Vec<String> = head[2].split('\t').map(str::to_owned).collect();
    fields[2] = (rows.len() * copies).to_string();
    fields[7] = fields[2].clone();
    head[2] = fields.join("\t");
    let mut out = head;
    out.push(String::new());
    for k in 0..copies {
        for r in &rows {
            let mut f: Vec<String> = r.split('\t').map(str::to_owned).collect();
            let n = k * rows.len() + f[0].trim().parse::<usize>().unwrap_or(0);
            f[0] = n.to_string();
            f[1] = format!("{:.5}", (n as f64 - 1.0) / 150.0);
            out.push(f.join("\t"));
        }
    }
    (out.join("\n") + "\n").into_bytes()
}

fn main() {
    let mut only: Vec<String> = std::env::args().skip(1).collect();
    let near_only = only.iter().any(|a| a == "near");
    // `MOKEY_RUNS=N`: each rate change timed best of N (3 unless set), on
    // one table kept in place as the app's engine keeps it; a warm
    // minimum over many runs tells two builds apart on a noisy machine.
    let change_runs = std::env::var("MOKEY_RUNS")
        .ok()
        .and_then(|n| n.parse().ok())
        .unwrap_or(3);
    only.retain(|a| a != "near");
    let stand = tiled(MOTIONS[0].2, 8);
    let x8 = ("stand-x8", "static_run_x8.trc", stand.as_slice(), false);
    let named = |n: &str| only.iter().any(|o| o == n);
    let all = MOTIONS.into_iter().chain(named("stand-x8").then_some(x8));
    for (name, path, bytes, zeros) in all {
        if !only.is_empty() && !named(name) {
            continue;
        }
        let options = LoadOptions {
            trc: ReadOptions {
                zeros_are_missing: zeros,
            },
        };
        let loaded =
            mokey_core::load(path, bytes, None, &options).unwrap_or_else(|e| panic!("{path}: {e}"));
        let (poses, _, _) = loaded.poses(None).unwrap_or_else(|e| panic!("{path}: {e}"));
        for recovery in [Recovery::Linear, Recovery::Cubic, Recovery::Slerp] {
            // `MOKEY_RECOVERY=cubic` (say) times that recovery alone.
            if std::env::var("MOKEY_RECOVERY").is_ok_and(|r| r != recovery.as_str()) {
                continue;
            }
            for algorithm in [
                mokey_core::extract::Algorithm::NearOptimal,
                mokey_core::extract::Algorithm::Optimal,
            ] {
                if near_only && algorithm != mokey_core::extract::Algorithm::NearOptimal {
                    continue;
                }
                let request = |rate: f64| Request {
                    algorithm,
                    target: Target::Rate(rate),
                    recovery,
                    ..Request::default()
                };
                if name == "stand-x8" {
                    // The dropped file's request, from nothing: the
                    // first run (as the app's first), then the best of 3.
                    for step in ["request-0.05-first", "request-0.05"] {
                        let runs = if step.ends_with("first") { 1 } else { 3 };
                        let mut ms = f64::INFINITY;
                        let mut mean = f64::NAN;
                        for _ in 0..runs {
                            let t = Instant::now();
                            let out = pipeline::run(&poses, &loaded.motion, &request(0.05));
                            ms = ms.min(t.elapsed().as_secs_f64() * 1e3);
                            mean = out.map_or(f64::NAN, |o| o.measures.mean_error_mm);
                        }
                        println!(
                            "{name} {} {} {step} {ms:.1} mean {mean:.4}",
                            recovery.as_str(),
                            algorithm.as_str()
                        );
                    }
                }
                // The table for the lowest rate the slider starts from.
                let need = pipeline::table_need(&request(0.02), &poses)
                    .unwrap_or_else(|| unreachable!("the optimum by rate"));
                let (ms, table) = best(|| {
                    let mut b = need.builder(&poses);
                    b.advance(&poses, usize::MAX);
                    b.finish()
                });
                let Some(table) = table else { continue };
                println!(
                    "{name} {} {} table:bound={}:stride={} {ms:.1}",
                    recovery.as_str(),
                    algorithm.as_str(),
                    need.bound,
                    need.stride
                );
                // The app's engine keeps its table in place between
                // changes (no copy), as here.
                let mut cache = Some(CachedTable::new(recovery, table));
                for rate in [0.02, 0.05, 0.10] {
                    let (ms, out) = best_of(change_runs, || {
                        pipeline::run_cached(&poses, &loaded.motion, &request(rate), &mut cache)
                    });
                    let mean = out.map_or(f64::NAN, |o| o.measures.mean_error_mm);
                    println!(
                        "{name} {} {} change-to-{rate} {ms:.1} mean {mean:.4}",
                        recovery.as_str(),
                        algorithm.as_str()
                    );
                }
            }
        }
    }
}
