//! The tolerance table (issue 27): on the four motions of
//! `docs/experiments/`, in the default mode with the default recovery
//! (cubic) and the worst-marker norm, at 1, 2, 5 and 10 mm: the exact
//! minimum's key count and the single pass's, with the time each took.
//! The plain opening window beside them. Printed as `motion mm exact
//! single window single/exact window/exact exact_ms single_ms window_ms`;
//! arguments pick motions.

/// The system allocator with large blocks on huge pages (see `alloc/`).
#[global_allocator]
static ALLOCATOR: mokey_alloc::HugePages = mokey_alloc::HugePages;

use std::time::Instant;

use mokey_core::LoadOptions;
use mokey_core::measure::Norm;
use mokey_core::recover::Recovery;
use mokey_core::tolerance::{Bound, fewest, opening_window, single_pass};
use mokey_core::trc::ReadOptions;

const MOTIONS: [(&str, &str, bool); 4] = [
    ("stand", "bmc/static_run.trc", false),
    ("walk", "opensim-core/test_walking.trc", true),
    ("turn-over", "mass-snu/backflip.bvh", false),
    (
        "swing",
        "kineticstoolkit/kinematics_tennis_serve.c3d",
        false,
    ),
];

fn main() {
    let only: Vec<String> = std::env::args().skip(1).collect();
    let recovery = std::env::var("MOKEY_RECOVERY")
        .ok()
        .and_then(|r| Recovery::from_name(&r))
        .unwrap_or_default();
    for (name, path, zeros) in MOTIONS {
        if !only.is_empty() && !only.iter().any(|o| o == name) {
            continue;
        }
        let bytes = mokey_tests::fixture(path);
        let options = LoadOptions {
            trc: ReadOptions {
                zeros_are_missing: zeros,
            },
        };
        let loaded = mokey_core::load(path, &bytes, None, &options)
            .unwrap_or_else(|e| panic!("{path}: {e}"));
        let (poses, _, _) = loaded.poses(None).unwrap_or_else(|e| panic!("{path}: {e}"));
        for mm in [1.0, 2.0, 5.0, 10.0] {
            let t = Instant::now();
            let once = single_pass(&poses, recovery, &Bound::new(mm, Norm::Worst), &[]);
            let single_ms = t.elapsed().as_secs_f64() * 1e3;
            let t = Instant::now();
            let window = opening_window(&poses, recovery, &Bound::new(mm, Norm::Worst), &[]);
            let window_ms = t.elapsed().as_secs_f64() * 1e3;
            let t = Instant::now();
            let least = fewest(&poses, recovery, &Bound::new(mm, Norm::Worst), &[]);
            let exact_ms = t.elapsed().as_secs_f64() * 1e3;
            let (k, k1) = (
                least.selection.keyframe_count(),
                once.selection.keyframe_count(),
            );
            let kw = window.selection.keyframe_count();
            println!(
                "{name} {mm} {k} {k1} {kw} {:.3} {:.3} {exact_ms:.1} {single_ms:.1} {window_ms:.1}",
                k1 as f64 / k as f64,
                kw as f64 / k as f64
            );
        }
    }
}
