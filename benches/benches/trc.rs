//! TRC parse and write throughput (MB/s, frames/s) and skeleton inference on
//! a ≥ 10 000-frame motion tiled from `opensim-core/test_walking.trc`
//! (40 markers, 250 Hz); BVH parse and forward kinematics on the CMU walk
//! tiled to ≥ 10 000 frames.

/// The system allocator with large blocks on huge pages (see `alloc/`).
#[global_allocator]
static ALLOCATOR: mokey_alloc::HugePages = mokey_alloc::HugePages;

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
    // What `mokey info` does: the rows checked and counted, no positions.
    g.bench_function("summarize", |b| {
        b.iter(|| {
            trc::summarize(black_box(text.as_bytes()), &ReadOptions::default())
                .map(|s| s.frame_count())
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

    // C3D: the Vicon walk's frames (float, 40 points and 12 analog channels)
    // repeated to ≥ 10 000 frames.
    let c3d = tiled_c3d("opensim-core/test_walking.c3d", 10_000);
    let options = mokey_core::c3d::ReadOptions::default();
    let frames_c3d = mokey_core::c3d::read(&c3d, &options)
        .expect("tiled C3D reads")
        .motion
        .frame_count();
    eprintln!(
        "tiled C3D: {frames_c3d} frames, {:.1} MB",
        c3d.len() as f64 / 1e6
    );
    let mut g = c.benchmark_group("c3d");
    g.sample_size(20);
    g.throughput(Throughput::Bytes(c3d.len() as u64));
    g.bench_function("read", |b| {
        b.iter(|| mokey_core::c3d::read(black_box(&c3d), &options).map(|f| f.motion.frame_count()))
    });
    g.finish();
}

/// A C3D fixture with its frames repeated until at least `min_frames` (at
/// most 65 535, the header's limit), the header's last frame set to match.
fn tiled_c3d(name: &str, min_frames: usize) -> Vec<u8> {
    let bytes = mokey_tests::fixture(name);
    let frames = mokey_core::c3d::read(&bytes, &mokey_core::c3d::ReadOptions::default())
        .expect("fixture reads")
        .motion
        .frame_count();
    let data_block = usize::from(u16::from_le_bytes([bytes[16], bytes[17]]));
    let start = (data_block - 1) * 512;
    let per_frame = (bytes.len() - start) / frames;
    let data = &bytes[start..start + frames * per_frame];
    let copies = min_frames.div_ceil(frames).min(65_535 / frames);
    let mut out = bytes[..start].to_vec();
    for _ in 0..copies {
        out.extend_from_slice(data);
    }
    let first = u16::from_le_bytes([bytes[6], bytes[7]]);
    let last = first + u16::try_from(copies * frames - 1).expect("below 65 535");
    out[8..10].copy_from_slice(&last.to_le_bytes());
    let count = u16::try_from(copies * frames).expect("below 65 535");
    set_param(&mut out, "POINT", "FRAMES", &count.to_le_bytes());
    let end = [last.to_le_bytes(), [0, 0]].concat();
    set_param(&mut out, "TRIAL", "ACTUAL_END_FIELD", &end);
    out
}

/// Overwrites the data of an Intel C3D file's parameter `GROUP:NAME`.
fn set_param(bytes: &mut [u8], group: &str, name: &str, value: &[u8]) {
    let mut at = (usize::from(bytes[0]) - 1) * 512 + 4;
    let mut group_id = None;
    loop {
        let len = usize::from(i8::from_ne_bytes([bytes[at]]).unsigned_abs());
        let id = i8::from_ne_bytes([bytes[at + 1]]);
        if len == 0 {
            break;
        }
        let label = &bytes[at + 2..at + 2 + len];
        let next = at + 2 + len;
        let offset = i16::from_le_bytes([bytes[next], bytes[next + 1]]);
        if id < 0 && label == group.as_bytes() {
            group_id = Some(-id);
        } else if id > 0 && Some(id) == group_id && label == name.as_bytes() {
            let data = next + 4 + usize::from(bytes[next + 3]);
            bytes[data..data + value.len()].copy_from_slice(value);
            return;
        }
        if offset <= 0 {
            break;
        }
        at = next + usize::from(offset.unsigned_abs());
    }
    panic!("{group}:{name} not found");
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
