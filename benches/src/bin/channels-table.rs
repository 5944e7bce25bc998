//! Per-channel key times (issue 29, part 1): on excerpts of the three
//! marker motions of `docs/experiments/` (stand, walk, swing; 150 frames
//! from the middle), linear and cubic, at 4, 8 and 16 keys per channel:
//! the Lagrange split's total error against the exact allocation (the
//! least there is), and against the pose optimum (every channel keyed at
//! the same frames: the optimum of the whole take at that count), with
//! the time each took. Printed as `motion recovery keys_per_channel split
//! exact split/exact pose_optimum split/pose split_ms exact_ms`; errors
//! are mean mm per sample. Then the same split against the exact
//! allocation on the three BVH fixtures whole, their channels a skeleton's
//! (each joint's rotation, the root's path; slerp and cubic), in the
//! split's own cost (the first-order bound of the node error it
//! minimises, mm summed over frames): `take recovery keys_per_channel
//! split exact split/exact split_ms exact_ms`.

/// The system allocator with large blocks on huge pages (see `alloc/`).
#[global_allocator]
static ALLOCATOR: mokey_alloc::HugePages = mokey_alloc::HugePages;

use std::time::Instant;

use mokey_core::channels::{ChannelTables, joint_tables};
use mokey_core::extract::SegmentCosts;
use mokey_core::recover::Recovery;
use mokey_core::trc::ReadOptions;
use mokey_core::{LoadOptions, Motion};

const MOTIONS: [(&str, &str, bool); 3] = [
    ("stand", "bmc/static_run.trc", false),
    ("walk", "opensim-core/test_walking.trc", true),
    (
        "swing",
        "kineticstoolkit/kinematics_tennis_serve.c3d",
        false,
    ),
];

const FRAMES: usize = 150;
const BOUND: usize = 64;

fn main() {
    println!(
        "motion recovery keys_per_channel split exact split/exact pose_optimum split/pose split_ms exact_ms"
    );
    for (name, path, zeros) in MOTIONS {
        let bytes = mokey_tests::fixture(path);
        let options = LoadOptions {
            trc: ReadOptions {
                zeros_are_missing: zeros,
            },
        };
        let loaded = mokey_core::load(path, &bytes, None, &options)
            .unwrap_or_else(|e| panic!("{path}: {e}"));
        let m = &loaded.motion;
        let n = m.marker_count();
        let from = (m.frame_count() - FRAMES) / 2;
        let cut = Motion::new(
            m.marker_names.clone(),
            m.frame_rate_hz,
            m.units.clone(),
            m.frame_numbers[from..from + FRAMES].to_vec(),
            m.times_secs[from..from + FRAMES].to_vec(),
            m.positions()[from * n..(from + FRAMES) * n].to_vec(),
        );
        for mode in [Recovery::Linear, Recovery::Cubic] {
            let tables = ChannelTables::new(&cut, mode, BOUND);
            let channels = tables.channel_count();
            // The pose optimum: the whole take's table (every marker).
            let (skeleton, _) = mokey_core::Skeleton::infer(&cut);
            let poses = mokey_core::pose::Poses::from_markers(&cut, &skeleton);
            let whole = SegmentCosts::new(&poses, mode, BOUND);
            let samples = (0..FRAMES)
                .map(|f| cut.frame(f).iter().filter(|p| p.is_finite()).count())
                .sum::<usize>() as f64;
            for per in [4_usize, 8, 16] {
                let budget = per * channels;
                let t = Instant::now();
                let split = tables.split(budget);
                let split_ms = t.elapsed().as_secs_f64() * 1e3;
                let t = Instant::now();
                let exact = tables.exact(budget);
                let exact_ms = t.elapsed().as_secs_f64() * 1e3;
                let (keys, _) = whole.optimal_within(per, BOUND);
                let pose = tables.shared(&keys);
                let mean = |total: f64| total / samples;
                let (s, e, p) = (
                    mean(split.total_error()),
                    mean(exact.total_error()),
                    mean(pose.total_error()),
                );
                println!(
                    "{name} {} {per} {s:.4} {e:.4} {:.4} {p:.4} {:.3} {split_ms:.1} {exact_ms:.1}",
                    mode.as_str(),
                    s / e,
                    s / p
                );
            }
        }
    }
    skeletons();
}

/// The split against the exact allocation on each BVH fixture's skeleton.
fn skeletons() {
    println!("take recovery keys_per_channel split exact split/exact split_ms exact_ms");
    for path in [
        "mass-snu/walk.bvh",
        "mass-snu/backflip.bvh",
        "pybvh/cmu_12_01_walk.bvh",
    ] {
        let loaded = mokey_core::load(
            path,
            &mokey_tests::fixture(path),
            None,
            &LoadOptions::default(),
        )
        .unwrap_or_else(|e| panic!("{path}: {e}"));
        let figure = loaded.figure.as_ref().expect("a BVH's rotations");
        let poses = mokey_core::pose::Poses::from_articulated(figure).expect("a valid tree");
        for mode in [Recovery::Slerp, Recovery::Cubic] {
            let tables = joint_tables(&poses, BOUND, mode).expect("bones of fixed length");
            for per in [4_usize, 8, 16] {
                let budget = per * tables.channel_count();
                let t = Instant::now();
                let split = tables.split(budget);
                let split_ms = t.elapsed().as_secs_f64() * 1e3;
                let t = Instant::now();
                let exact = tables.exact(budget);
                let exact_ms = t.elapsed().as_secs_f64() * 1e3;
                let (s, e) = (split.total_error(), exact.total_error());
                println!(
                    "{path} {} {per} {s:.1} {e:.1} {:.4} {split_ms:.1} {exact_ms:.1}",
                    mode.as_str(),
                    s / e
                );
            }
        }
    }
}
