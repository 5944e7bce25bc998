//! TRC parse and write throughput (MB/s, frames/s) and skeleton inference on
//! a ≥ 10 000-frame motion tiled from `opensim-core/test_walking.trc`
//! (40 markers, 250 Hz); BVH parse and forward kinematics on the CMU walk
//! tiled to ≥ 10 000 frames.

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

    // BVH: the CMU walk's motion rows repeated to ≥ 10 000 frames.
    let bvh = tiled_bvh("pybvh/cmu_12_01_walk.bvh", 10_000);
    let file = mokey_core::bvh::read(bvh.as_bytes()).expect("tiled BVH reads");
    let frames_bvh = file.frames as u64;
    eprintln!(
        "tiled BVH: {frames_bvh} frames, {:.1} MB",
        bvh.len() as f64 / 1e6
    );
    let mut g = c.benchmark_group("bvh");
    g.sample_size(20);
    g.throughput(Throughput::Bytes(bvh.len() as u64));
    g.bench_function("read", |b| {
        b.iter(|| mokey_core::bvh::read(black_box(bvh.as_bytes())).map(|f| f.frames))
    });
    g.throughput(Throughput::Elements(frames_bvh));
    g.bench_function("forward_kinematics", |b| {
        b.iter(|| black_box(&file).to_motion().frame_count())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);

/// A BVH fixture with its motion rows repeated until at least `min_frames`.
fn tiled_bvh(name: &str, min_frames: usize) -> String {
    let text = String::from_utf8(mokey_tests::fixture(name)).expect("BVH is text");
    let (head, motion) = text.split_once("MOTION").expect("a MOTION section");
    let rows: Vec<&str> = motion
        .lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .skip(2)
        .collect();
    let copies = min_frames.div_ceil(rows.len().max(1));
    let frame_time = motion
        .lines()
        .find_map(|l| l.trim().strip_prefix("Frame Time:").map(str::trim))
        .unwrap_or("0.0083333");
    let mut out = format!(
        "{head}MOTION\nFrames: {}\nFrame Time: {frame_time}\n",
        copies * rows.len()
    );
    for _ in 0..copies {
        for r in &rows {
            out.push_str(r);
            out.push('\n');
        }
    }
    out
}
