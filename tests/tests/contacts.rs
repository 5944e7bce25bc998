//! Foot contacts and contact keys (issue 27, part 3) on the walking
//! fixtures: each foot is found with its side and stands on the ground at
//! least once; with contact keys on, every method keeps a key frame at
//! every contact's first and last frame, at the count asked for (when the
//! events fit in it), and a tolerance is still held.

use mokey_core::contact::{events, feet_of};
use mokey_core::extract::Algorithm;
use mokey_core::measure::Norm;
use mokey_core::pipeline::{self, Request, Target};
use mokey_core::recover::Recovery;
use mokey_tests::{WALKS, poses};

#[test]
fn both_feet_are_found_and_stand() {
    for name in WALKS {
        let (_, p) = poses(name);
        let (_, feet) = feet_of(&p);
        let sides: Vec<&str> = feet.iter().map(|f| f.side.as_str()).collect();
        assert_eq!(sides.len(), 2, "{name}: {sides:?}");
        assert!(
            sides.contains(&"left") && sides.contains(&"right"),
            "{name}: {sides:?}"
        );
        let frames = p.frame_count();
        for f in &feet {
            assert!(
                !f.contacts.is_empty(),
                "{name} {}: never on the ground",
                f.side
            );
            for &(a, b) in &f.contacts {
                assert!(a <= b && b < frames, "{name}: {a}..{b}");
            }
            for w in f.contacts.windows(2) {
                assert!(w[0].1 + 1 < w[1].0, "{name}: contacts {w:?} touch");
            }
        }
        let e = events(&feet, frames);
        assert!(!e.is_empty(), "{name}: no event");
        assert!(e.windows(2).all(|w| w[0] < w[1]) && e[0] > 0 && e[e.len() - 1] + 1 < frames);
    }
}

fn request(algorithm: Algorithm, target: Target, recovery: Recovery, refine: bool) -> Request {
    Request {
        algorithm,
        target,
        recovery,
        refine,
        contact_keys: true,
        ..Request::default()
    }
}

#[test]
fn every_method_keeps_a_key_at_every_contact_event() {
    for name in WALKS {
        let (loaded, p) = poses(name);
        let frames = p.frame_count();
        let (_, feet) = feet_of(&p);
        let held = events(&feet, frames);
        let cases = [
            (Algorithm::NearOptimal, Recovery::Cubic, false),
            (Algorithm::NearOptimal, Recovery::Linear, true),
            (Algorithm::Optimal, Recovery::Linear, false),
            (Algorithm::Window, Recovery::Linear, false),
            (Algorithm::Uniform, Recovery::Linear, false),
            (Algorithm::Cluster4, Recovery::Slerp, true),
        ];
        for (algorithm, recovery, refine) in cases {
            let r = request(algorithm, Target::Rate(0.05), recovery, refine);
            assert_eq!(pipeline::holds(&p, &r), held);
            let o = pipeline::run(&p, &loaded.motion, &r).expect("runs");
            let keys = o.selection.keyframes();
            for h in &held {
                assert!(
                    keys.contains(h),
                    "{name} {algorithm:?}: no key at event {h}: {keys:?}"
                );
            }
            let free = Request {
                contact_keys: false,
                ..r.clone()
            };
            let plain = pipeline::run(&p, &loaded.motion, &free).expect("runs");
            if algorithm != Algorithm::Cluster4 {
                // The events take the place of chosen key frames: the
                // count is the method's own unless they outnumber it.
                let k = plain.selection.keyframe_count().max(held.len() + 2);
                assert_eq!(keys.len(), k, "{name} {algorithm:?}");
            }
            if algorithm == Algorithm::Optimal && keys.len() == plain.selection.keyframe_count() {
                // At one count, the optimum holding them costs at least
                // the free one.
                assert!(o.measures.total_error_mm >= plain.measures.total_error_mm * (1.0 - 1e-12));
            }
        }
        for algorithm in [Algorithm::Optimal, Algorithm::NearOptimal] {
            let target = Target::MaxError {
                mm: 5.0,
                norm: Norm::Worst,
            };
            let r = request(algorithm, target, Recovery::Cubic, false);
            let o = pipeline::run(&p, &loaded.motion, &r).expect("runs");
            let keys = o.selection.keyframes();
            assert!(
                held.iter().all(|h| keys.contains(h)),
                "{name} {algorithm:?}"
            );
            let worst = o.measures.worst.map_or(0.0, |w| w.error_mm);
            assert!(worst <= 5.0, "{name} {algorithm:?}: {worst} mm");
        }
    }
}

#[test]
fn the_optimum_holding_frames_is_the_least_error_over_every_key_set_holding_them() {
    // 16 frames of a walk, frames 5 and 11 held, 5 key frames: every set
    // holding 0, 5, 11, 15 and one more, each recovered through the
    // key-frame file.
    let frames = 16;
    let p = mokey_tests::excerpt("opensim-core/hist_walk1.trc", 80, frames);
    let holds = [5, 11];
    for recovery in [Recovery::Linear, Recovery::Cubic] {
        let mut best = (f64::INFINITY, 0);
        for extra in (1..15).filter(|f| !holds.contains(f)) {
            let mut keys = vec![0, 5, 11, 15, extra];
            keys.sort_unstable();
            let s = mokey_core::extract::Selection::from_keyframes(frames, &keys);
            let e = mokey_tests::total_error(&p, &s, recovery);
            if e < best.0 {
                best = (e, extra);
            }
        }
        let table = mokey_core::extract::SegmentCosts::new(&p, recovery, frames - 1);
        let (keys, total) = table.optimal_holding(5, frames - 1, &holds);
        assert!(
            keys.contains(&5) && keys.contains(&11) && keys.len() == 5,
            "{keys:?}"
        );
        assert!(
            keys.contains(&best.1),
            "{recovery:?}: {keys:?}, best extra {}",
            best.1
        );
        assert!(
            (total - best.0).abs() <= 1e-6 * best.0.max(1.0),
            "{recovery:?}: {total} {}",
            best.0
        );
    }
}
