//! TRC parse and write throughput (MB/s, frames/s) and skeleton inference on
//! a ≥ 10 000-frame motion tiled from `opensim-core/test_walking.trc`
//! (40 markers, 250 Hz).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use mokey_core::trc::{self, ReadOptions, WriteOptions};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let motion = mokey_benches::tiled_motion("opensim-core/test_walking.trc", 10_000);
    let text = trc::write(&motion, &WriteOptions::default());
    let frames = motion.frame_count() as u64;
    eprintln!(
        "tiled motion: {} frames, {} markers, {:.1} MB of TRC",
        frames,
        motion.marker_count(),
        text.len() as f64 / 1e6
    );

    let mut g = c.benchmark_group("trc");
    g.sample_size(20);
    g.throughput(Throughput::Bytes(text.len() as u64));
    g.bench_function("read", |b| {
        b.iter(|| {
            trc::read(black_box(text.as_bytes()), &ReadOptions::default())
                .map(|f| f.motion.frame_count())
        })
    });
    g.bench_function("write", |b| {
        b.iter(|| trc::write(black_box(&motion), &WriteOptions::default()).len())
    });
    g.throughput(Throughput::Elements(frames));
    g.bench_function("infer_skeleton", |b| {
        b.iter(|| mokey_core::Skeleton::infer(black_box(&motion)).0.root())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
