//! The thesis' sequential C-means (§7.1.2, issue 28 part 2): on a motion
//! of three held poses it splits the frames exactly by pose, and on real
//! captures it gives the count asked for, or up to three fewer (the first
//! and last frames can be a cluster's own key frame).

use mokey_core::extract::{Algorithm, Params, cmeans, cmeans_partition};
use mokey_core::pipeline::{self, Request, Target};
use mokey_core::pose::Poses;
use mokey_tests::motions::{chain, repeated_cycle};

#[test]
fn three_held_poses_split_exactly_by_pose() {
    // 0°, 30°, 60°, each held 10 frames, three cycles: 90 frames. Time
    // plays no part, so each pose's 30 frames are one cluster.
    let m = repeated_cycle(10, 3);
    let p = Poses::from_markers(&m, &chain());
    let (of, passes) = cmeans_partition(&p, &Params::default(), 3);
    let pose = |f: usize| (f / 10) % 3;
    for f in 0..90 {
        for g in 0..90 {
            assert_eq!(
                of[f] == of[g],
                pose(f) == pose(g),
                "frames {f} and {g}: {of:?}"
            );
        }
    }
    assert!(passes < 10, "{passes} passes");
    // Key frames: each pose's first frame (all members are at its mean),
    // with the last frame.
    let s = cmeans(&p, &Params::default(), 5);
    assert_eq!(s.keyframes(), vec![0, 10, 20, 89]);
}

#[test]
fn on_real_captures_it_keeps_to_the_count() {
    for name in [
        "opensim-core/hist_walk1.trc",
        "mass-snu/backflip.bvh",
        "kineticstoolkit/kinematics_tennis_serve.c3d",
    ] {
        let (loaded, p) = mokey_tests::poses(name);
        for rate in [0.02, 0.05, 0.1] {
            let r = Request {
                algorithm: Algorithm::CMeans,
                target: Target::Rate(rate),
                ..Request::default()
            };
            let o = pipeline::run(&p, &loaded.motion, &r).expect("runs");
            let asked = Target::Rate(rate).count(p.frame_count()).unwrap_or(2);
            let k = o.measures.keyframes;
            assert!(
                k <= asked && k + 3 >= asked,
                "{name} {rate}: {k} of {asked}"
            );
        }
        // θ is no knob of C-means.
        let r = Request {
            algorithm: Algorithm::CMeans,
            target: Target::Threshold(5.0),
            ..Request::default()
        };
        assert!(pipeline::run(&p, &loaded.motion, &r).is_err());
    }
}
