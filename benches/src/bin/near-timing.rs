//! The app's default timed as a user meets it, on the four motions of
//! `docs/experiments/`: the one precomputation per file (the
//! near-optimum's segment-cost table) and then each change of the rate
//! (the dynamic programme, the banded passes, recovery, measures and the
//! key-frame file), against the optimum's own table. Best of 3, printed
//! as `motion recovery algorithm step ms`; arguments pick motions and
//! `near` skips the optimum (its 2 % tables take a minute natively);
//! `MOKEY_RECOVERY=linear|cubic|slerp` picks one recovery.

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

fn best<T>(mut f: impl FnMut() -> T) -> (f64, T) {
    let mut best = f64::INFINITY;
    let mut out = None;
    for _ in 0..3 {
        let t = Instant::now();
        let v = f();
        best = best.min(t.elapsed().as_secs_f64() * 1e3);
        out = Some(v);
    }
    (best, out.unwrap_or_else(|| unreachable!("ran three times")))
}

fn main() {
    let mut only: Vec<String> = std::env::args().skip(1).collect();
    let near_only = only.iter().any(|a| a == "near");
    only.retain(|a| a != "near");
    for (name, path, bytes, zeros) in MOTIONS {
        if !only.is_empty() && !only.iter().any(|o| o == name) {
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
                let cache = Some(CachedTable::new(recovery, table));
                for rate in [0.02, 0.05, 0.10] {
                    let (ms, out) = best(|| {
                        let mut c = cache.clone();
                        pipeline::run_cached(&poses, &loaded.motion, &request(rate), &mut c)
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
