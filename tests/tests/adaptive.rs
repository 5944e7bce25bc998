//! The thesis' threshold adjustment (§7.1.2, issue 28 part 1) on a
//! hand-made motion with a known answer and on real captures: one pass,
//! seeded draws that repeat, and how near the target each scheme lands.

use mokey_core::extract::{Adapt, AdaptScheme, Algorithm, Params};
use mokey_core::pipeline::{self, Request, Target};
use mokey_core::pose::Poses;
use mokey_tests::motions::{alternation, chain};

fn adaptive(scheme: AdaptScheme, seed: u64, count: usize) -> Request {
    Request {
        algorithm: Algorithm::Cluster1,
        target: Target::Count(count),
        params: Params {
            adapt: Some(Adapt { scheme, seed }),
            ..Params::default()
        },
        ..Request::default()
    }
}

#[test]
fn on_a_two_pose_alternation_both_schemes_miss_the_target_as_the_thesis_found() {
    // 400 frames alternating two poses every 10 frames, target 20 key
    // frames. Every frame after the second pose's first is one of the two
    // centres to rounding (index about 1e-7°). Scheme 1 halves θ at each
    // such frame, so θ sinks below the rounding and the rounding then
    // makes key frames: it lands at 109, over five times the target.
    // Scheme 2 opens with probability about 1/2 while θ is small and
    // the count behind the target's pace, and once past the target its θ
    // grows by half each frame: it lands 4–6 over (24–26). The measured
    // failure, reported as the thesis reported it ("basically
    // infeasible").
    let m = alternation(400, 10, 40.0);
    let p = Poses::from_markers(&m, &chain());
    for seed in [1, 2, 3] {
        let one = pipeline::run(&p, &m, &adaptive(AdaptScheme::One, seed, 20)).expect("runs");
        let k1 = one.measures.keyframes;
        assert!(k1 >= 100, "seed {seed}: scheme 1 at {k1}");
        let two = pipeline::run(&p, &m, &adaptive(AdaptScheme::Two, seed, 20)).expect("runs");
        let k2 = two.measures.keyframes;
        assert!((22..=30).contains(&k2), "seed {seed}: scheme 2 at {k2}");
    }
}

#[test]
fn a_seed_repeats_its_run_and_another_seed_draws_otherwise() {
    let (loaded, p) = mokey_tests::poses("opensim-core/hist_walk1.trc");
    let count = 22;
    for scheme in [AdaptScheme::One, AdaptScheme::Two] {
        let a = pipeline::run(&p, &loaded.motion, &adaptive(scheme, 7, count)).expect("runs");
        let b = pipeline::run(&p, &loaded.motion, &adaptive(scheme, 7, count)).expect("runs");
        assert!(
            a.selection == b.selection,
            "{scheme:?}: the same seed, another run"
        );
        if scheme == AdaptScheme::Two {
            // Scheme 2 draws at every frame; scheme 1 only where the index
            // falls between θ and 2θ, which can be never.
            let c = pipeline::run(&p, &loaded.motion, &adaptive(scheme, 8, count)).expect("runs");
            assert!(
                a.selection != c.selection,
                "{scheme:?}: another seed, the same run"
            );
        }
    }
    // Only Cluster 1 at a count or a rate.
    let mut r = adaptive(AdaptScheme::One, 1, count);
    r.algorithm = Algorithm::Cluster4;
    assert!(pipeline::run(&p, &loaded.motion, &r).is_err());
    let mut r = adaptive(AdaptScheme::Two, 1, count);
    r.target = Target::Threshold(5.0);
    assert!(pipeline::run(&p, &loaded.motion, &r).is_err());
}
