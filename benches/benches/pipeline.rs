//! The full pipeline — representation, extraction, recovery, measures — on
//! a 10 000-frame, 40-marker motion tiled from `opensim-core/test_walking.trc`
//! (zeros read as gaps), for every algorithm, both recoveries: the
//! clusterings at θ = 3°, the others at 5 % key frames; throughput in
//! frames per second. The optimum runs on 5 000 frames.

/// The system allocator with large blocks on huge pages (see `alloc/`).
#[global_allocator]
static ALLOCATOR: mokey_alloc::HugePages = mokey_alloc::HugePages;

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use mokey_core::extract::{self, Algorithm, Params};
use mokey_core::pipeline::{self, Request, Target};
use mokey_core::pose::Poses;
use mokey_core::recover::Recovery;
use mokey_core::trc::ReadOptions;
use mokey_core::{Motion, Skeleton};

fn setup(frames: usize) -> (Motion, Skeleton) {
    let motion = mokey_benches::tiled_motion_with(
        "opensim-core/test_walking.trc",
        frames,
        ReadOptions {
            zeros_are_missing: true,
        },
    );
    let (skeleton, _) = Skeleton::infer(&motion);
    (motion, skeleton)
}

fn bench(c: &mut Criterion) {
    let (motion, skeleton) = setup(10_000);
    let frames = motion.frame_count() as u64;
    eprintln!(
        "pipeline motion: {frames} frames, {} markers",
        motion.marker_count()
    );
    let poses = Poses::from_markers(&motion, &skeleton);

    let mut g = c.benchmark_group("pipeline");
    g.sample_size(10);
    g.throughput(Throughput::Elements(frames));
    g.bench_function("representation", |b| {
        b.iter(|| Poses::from_markers(black_box(&motion), &skeleton).frame_count())
    });
    // Clusterings run at a fixed θ (the pipeline as a user runs it at a
    // setting); the rate each one lands on is printed.
    let theta = 3.0;
    let thetas: Vec<(Algorithm, f64)> = [
        Algorithm::Cluster1,
        Algorithm::Cluster2,
        Algorithm::Cluster3,
        Algorithm::Cluster4,
    ]
    .into_iter()
    .map(|a| {
        let s = extract::cluster(
            &poses,
            a,
            &Params {
                threshold_deg: theta,
                ..Params::default()
            },
        );
        eprintln!(
            "{} at θ = {theta}°: {} key frames, {} reference frames",
            a.as_str(),
            s.keyframe_count(),
            s.reference_count()
        );
        (a, theta)
    })
    .collect();
    for recovery in [Recovery::Linear, Recovery::Slerp] {
        for algorithm in [
            Algorithm::Cluster1,
            Algorithm::Cluster2,
            Algorithm::Cluster3,
            Algorithm::Cluster4,
            Algorithm::Window,
            Algorithm::Uniform,
            Algorithm::Simplify,
            Algorithm::NearOptimal,
        ] {
            let target = match thetas.iter().find(|(a, _)| *a == algorithm) {
                Some((_, theta)) => Target::Threshold(*theta),
                None => Target::Rate(0.05),
            };
            let request = Request {
                algorithm,
                target,
                params: Params::default(),
                recovery,
                refine: false,
                contact_keys: false,
                weights: mokey_core::weights::Weights::default(),
            };
            g.bench_function(
                BenchmarkId::new(
                    format!("{}_{}", algorithm.as_str(), recovery.as_str()),
                    frames,
                ),
                |b| {
                    b.iter(|| {
                        let poses = Poses::from_markers(&motion, &skeleton);
                        pipeline::run(&poses, &motion, black_box(&request))
                            .map(|o| o.measures.mean_error_mm)
                    })
                },
            );
        }
    }
    g.finish();

    let (motion, skeleton) = setup(5_000);
    let poses = Poses::from_markers(&motion, &skeleton);
    let frames = motion.frame_count() as u64;
    let mut g = c.benchmark_group("optimal");
    g.sample_size(10);
    g.throughput(Throughput::Elements(frames));
    let request = Request {
        algorithm: Algorithm::Optimal,
        target: Target::Rate(0.05),
        params: Params::default(),
        recovery: Recovery::Linear,
        refine: false,
        contact_keys: false,
        weights: mokey_core::weights::Weights::default(),
    };
    g.bench_function(BenchmarkId::new("optimal_linear_5pct", frames), |b| {
        b.iter(|| {
            pipeline::run(&poses, &motion, black_box(&request)).map(|o| o.measures.mean_error_mm)
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
