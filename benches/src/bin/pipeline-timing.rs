//! The pipeline timed by itself, for running the same code natively and as
//! wasm (`scripts/bench-wasm.sh` runs it under node's WASI): the real
//! `test_walking.trc` is compiled in, tiled to 10 478 frames, and each
//! algorithm's full pipeline (representation, extraction, recovery,
//! measures) is timed, best of 5, printed as `name ms frames_per_s`.

/// The system allocator with large blocks on huge pages (see `alloc/`).
#[global_allocator]
static ALLOCATOR: mokey_alloc::HugePages = mokey_alloc::HugePages;

use std::time::Instant;

use mokey_core::extract::{self, Algorithm, Params};
use mokey_core::pipeline::{self, Request, Target};
use mokey_core::pose::Poses;
use mokey_core::recover::Recovery;
use mokey_core::trc::{self, ReadOptions};
use mokey_core::{Motion, Skeleton};

const FIXTURE: &[u8] = include_bytes!("../../../tests/fixtures/opensim-core/test_walking.trc");

fn main() {
    let one = trc::read(
        FIXTURE,
        &ReadOptions {
            zeros_are_missing: true,
        },
    )
    .expect("fixture reads")
    .motion;
    let copies = 13;
    let frames = copies * one.frame_count();
    let mut positions = Vec::new();
    for _ in 0..copies {
        positions.extend_from_slice(one.positions());
    }
    let motion = Motion::new(
        one.marker_names.clone(),
        one.frame_rate_hz,
        one.units.clone(),
        (1..=frames as i64).collect(),
        (0..frames).map(|k| k as f64 / one.frame_rate_hz).collect(),
        positions,
    );
    let (skeleton, _) = Skeleton::infer(&motion);
    // Arguments pick steps by name (all when none), for profiling one.
    let only: Vec<String> = std::env::args().skip(1).collect();
    let wanted = |name: &str| only.is_empty() || only.iter().any(|o| o == name);
    // Runs per step (best of them is printed); more for a profiler; 0
    // prints the steps' names only.
    let runs: usize = std::env::var("PIPELINE_TIMING_RUNS")
        .ok()
        .and_then(|r| r.parse().ok())
        .unwrap_or(5);
    let time = |name: &str, f: &dyn Fn() -> f64| {
        if !wanted(name) {
            return;
        }
        if runs == 0 {
            println!("{name}");
            return;
        }
        let mut best = f64::INFINITY;
        let mut check = 0.0;
        for _ in 0..runs {
            let t = Instant::now();
            check = f();
            best = best.min(t.elapsed().as_secs_f64());
        }
        println!(
            "{name} {:.2} {:.0} {check:.4}",
            best * 1e3,
            frames as f64 / best
        );
    };
    time("parse_trc", &|| {
        trc::read(FIXTURE, &ReadOptions::default()).map_or(0.0, |f| f.motion.frame_count() as f64)
    });
    time("representation", &|| {
        Poses::from_markers(&motion, &skeleton).frame_count() as f64
    });
    for algorithm in [
        Algorithm::Cluster1,
        Algorithm::Cluster3,
        Algorithm::Cluster4,
        Algorithm::Uniform,
        Algorithm::Simplify,
    ] {
        let target = if algorithm.is_clustering() {
            Target::Threshold(3.0)
        } else {
            Target::Rate(0.05)
        };
        let request = Request {
            algorithm,
            target,
            params: Params::default(),
            recovery: Recovery::Linear,
            refine: false,
            contact_keys: false,
            weights: mokey_core::weights::Weights::default(),
        };
        time(algorithm.as_str(), &|| {
            let poses = Poses::from_markers(&motion, &skeleton);
            pipeline::run(&poses, &motion, &request).map_or(f64::NAN, |o| o.measures.mean_error_mm)
        });
    }
    // Cluster 4's pipeline in its parts, on poses computed once: the root
    // geometry, the clustering alone, and the rest (key-frame file,
    // recovery, measures).
    let poses = Poses::from_markers(&motion, &skeleton);
    let request4 = Request {
        algorithm: Algorithm::Cluster4,
        target: Target::Threshold(3.0),
        params: Params::default(),
        recovery: Recovery::Linear,
        refine: false,
        contact_keys: false,
        weights: mokey_core::weights::Weights::default(),
    };
    time("cluster4_geometry", &|| {
        extract::root_geometry(&poses, &request4.params).0.len() as f64
    });
    time("cluster4_select", &|| {
        pipeline::select(&poses, &request4, &mut None)
            .map_or(f64::NAN, |(s, _)| s.keyframe_count() as f64)
    });
    if wanted("cluster4_finish") {
        let (selection4, theta4) = pipeline::select(&poses, &request4, &mut None).expect("selects");
        time("cluster4_finish", &|| {
            pipeline::finish(&poses, &motion, &request4, selection4.clone(), theta4)
                .measures
                .mean_error_mm
        });
    }
    // The app's precompute for its default (the optimum at 5 %, linear) on
    // the bundled 806-frame walk, and the window at 5 % on the long take.
    let walk_poses = Poses::from_markers(&one, &Skeleton::infer(&one).0);
    time("optimum_table_walk_5%", &|| {
        let n = walk_poses.frame_count();
        let count = Target::Rate(0.05).count(n).unwrap_or(2);
        let table = extract::SegmentCosts::new(
            &walk_poses,
            Recovery::Linear,
            extract::default_bound(n, count),
        );
        table.optimal(count).1
    });
    for (name, algorithm, refine) in [
        ("window@5%", Algorithm::Window, false),
        ("window+refine@5%", Algorithm::Window, true),
    ] {
        let request = Request {
            algorithm,
            target: Target::Rate(0.05),
            params: Params::default(),
            recovery: Recovery::Linear,
            refine,
            contact_keys: false,
            weights: mokey_core::weights::Weights::default(),
        };
        time(name, &|| {
            let poses = Poses::from_markers(&motion, &skeleton);
            pipeline::run(&poses, &motion, &request).map_or(f64::NAN, |o| o.measures.mean_error_mm)
        });
    }
    // The clusterings at a target rate: the θ search included.
    for algorithm in [
        Algorithm::Cluster1,
        Algorithm::Cluster3,
        Algorithm::Cluster4,
    ] {
        let request = Request {
            algorithm,
            target: Target::Rate(0.05),
            params: Params::default(),
            recovery: Recovery::Linear,
            refine: false,
            contact_keys: false,
            weights: mokey_core::weights::Weights::default(),
        };
        time(&format!("{}@5%", algorithm.as_str()), &|| {
            let poses = Poses::from_markers(&motion, &skeleton);
            pipeline::run(&poses, &motion, &request)
                .map_or(f64::NAN, |o| o.selection.keyframe_count() as f64)
        });
    }
}
