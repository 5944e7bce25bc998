//! The skeletal mode (SPEC §3) on every BVH fixture and on HTR written from
//! them: the representation rebuilds forward kinematics exactly, all frames
//! as key frames recover with no error, the optimum is never beaten, the
//! key-frame file recovers bit for bit, and marker data is refused.
#![expect(clippy::unwrap_used, reason = "tests")]

use mokey_core::extract::{self, Algorithm, Params, Selection};
use mokey_core::keyfile::KeyFile;
use mokey_core::measure::measure;
use mokey_core::pipeline::{self, Request, Target};
use mokey_core::pose::Poses;
use mokey_core::recover::Recovery;
use mokey_core::{LoadOptions, Mode, bvh, htr, load};
use mokey_tests::{RECOVERIES, fixture};

const BVH: [&str; 3] = [
    "mass-snu/backflip.bvh",
    "mass-snu/walk.bvh",
    "pybvh/cmu_12_01_walk.bvh",
];

fn skeletal(name: &str) -> (mokey_core::Loaded, Poses) {
    let loaded = load(name, &fixture(name), None, &LoadOptions::default()).unwrap();
    assert_eq!(loaded.default_mode(), Mode::Skeletal, "{name}");
    let (poses, mode, warnings) = loaded.poses(None).unwrap();
    assert_eq!(mode, Mode::Skeletal);
    assert!(warnings.is_empty(), "{name}: {warnings:?}");
    assert!(poses.rig().local);
    (loaded, poses)
}

fn total(p: &Poses, s: &Selection, mode: Recovery) -> f64 {
    let file = KeyFile::new(p, s, 1, 0.0, "cm", "test", mode, "");
    measure(p, &file.recover(), s.keyframe_count(), s.reference_count()).total_error_mm
}

#[test]
fn the_representation_rebuilds_forward_kinematics() {
    for name in BVH {
        let (loaded, p) = skeletal(name);
        let n = p.node_count();
        let mut out = vec![glam::DVec3::ZERO; n];
        let mut worst = 0.0f64;
        for f in 0..p.frame_count() {
            p.reconstruct_into(&p.pose(f), &mut out);
            for (a, b) in out.iter().zip(loaded.motion.frame(f)) {
                worst = worst.max((*a - *b).length());
            }
        }
        assert!(worst < 1e-9, "{name}: {worst} cm");
        // Twist is in the frame: some joint turns about its own bone.
        let twists = (0..n).any(|i| {
            (0..p.frame_count()).any(|f| {
                let q = p.rotations(f)[i];
                let axis = p.reference()[i];
                let along = glam::DVec3::new(q.x, q.y, q.z).dot(axis).abs();
                along > 1e-3
            })
        });
        assert!(
            twists || n == 0,
            "{name}: no rotation about a bone axis at all"
        );
    }
}

#[test]
fn every_frame_a_key_frame_recovers_exactly() {
    for name in BVH {
        let (_, p) = skeletal(name);
        let all: Vec<usize> = (0..p.frame_count()).collect();
        let s = Selection::from_keyframes(p.frame_count(), &all);
        for mode in RECOVERIES {
            let file = KeyFile::new(&p, &s, 1, 0.0, "cm", "test", mode, "");
            let m = measure(&p, &file.recover(), s.keyframe_count(), 0);
            assert!(
                m.max_error_mm < 1e-6,
                "{name} {mode:?}: {} mm",
                m.max_error_mm
            );
        }
    }
}

#[test]
fn the_optimum_is_never_beaten_at_its_count() {
    for name in ["mass-snu/walk.bvh", "mass-snu/backflip.bvh"] {
        let (_, p) = skeletal(name);
        let n = p.frame_count();
        for mode in RECOVERIES {
            let count = Target::Rate(0.1).count(n).unwrap();
            let best = total(&p, &extract::optimal(&p, mode, count), mode);
            let mut rivals = vec![
                ("uniform", extract::uniform(n, count)),
                ("simplify", extract::simplify(&p, mode, Some(count), None)),
            ];
            for a in [
                Algorithm::Cluster1,
                Algorithm::Cluster2,
                Algorithm::Cluster3,
                Algorithm::Cluster4,
            ] {
                rivals.push((
                    a.as_str(),
                    mokey_core::search::cluster_to_count(&p, a, &Params::default(), count).1,
                ));
            }
            for (rival, s) in rivals {
                let anchors = s.keyframe_count() + s.reference_count();
                let opt = if anchors == count {
                    best
                } else {
                    total(&p, &extract::optimal(&p, mode, anchors), mode)
                };
                let theirs = total(&p, &s, mode);
                assert!(
                    opt <= theirs * (1.0 + 1e-9) + 1e-9,
                    "{name} {mode:?}: optimal {opt} > {rival} {theirs} at {anchors} anchors"
                );
            }
        }
    }
}

#[test]
fn the_two_modes_differ_only_where_they_should() {
    // Linear recovery interpolates positions between exact anchors, so the
    // optimum's error at a count is the same in both modes; slerp
    // interpolates the representation itself, so the modes differ.
    let name = "mass-snu/backflip.bvh";
    let (loaded, skel) = skeletal(name);
    let (markers, _, _) = loaded.poses(Some(Mode::Markers)).unwrap();
    assert!(!markers.rig().local);
    let count = Target::Rate(0.05).count(skel.frame_count()).unwrap();
    let lin = |p: &Poses| {
        total(
            p,
            &extract::optimal(p, Recovery::Linear, count),
            Recovery::Linear,
        )
    };
    let (a, b) = (lin(&skel), lin(&markers));
    assert!((a - b).abs() <= 1e-9 * a.max(1.0), "{a} vs {b}");
    let sl = |p: &Poses| {
        total(
            p,
            &extract::optimal(p, Recovery::Slerp, count),
            Recovery::Slerp,
        )
    };
    let (a, b) = (sl(&skel), sl(&markers));
    assert!(
        (a - b).abs() > 1e-3 * a,
        "slerp on local rotations should not equal slerp on swings: {a} vs {b}"
    );
}

#[test]
fn the_key_frame_file_recovers_bit_for_bit_in_the_skeletal_mode() {
    let name = "mass-snu/walk.bvh";
    let (loaded, p) = skeletal(name);
    for algorithm in [Algorithm::Cluster4, Algorithm::Optimal] {
        for recovery in RECOVERIES {
            let request = Request {
                algorithm,
                target: Target::Rate(0.1),
                params: Params::default(),
                recovery,
                refine: false,
                contact_keys: false,
                weights: mokey_core::weights::Weights::default(),
            };
            let o = pipeline::run(&p, &loaded.motion, &request).unwrap();
            let back = KeyFile::from_bytes(&o.keyfile_bytes).unwrap();
            assert!(back.rig.local, "the file says it is skeletal");
            assert_eq!(back, o.keyfile);
            for (a, b) in back.recover().iter().zip(&o.recovered) {
                assert_eq!(
                    a.to_array().map(f64::to_bits),
                    b.to_array().map(f64::to_bits)
                );
            }
        }
    }
}

#[test]
fn htr_written_from_bvh_extracts_as_the_bvh_does() {
    let name = "mass-snu/walk.bvh";
    let (_, from_bvh) = skeletal(name);
    let figure = bvh::read(&fixture(name)).unwrap().articulated();
    let text = htr::write(&figure, &htr::WriteOptions::default());
    let loaded = load("walk.htr", text.as_bytes(), None, &LoadOptions::default()).unwrap();
    let (from_htr, mode, _) = loaded.poses(None).unwrap();
    assert_eq!(mode, Mode::Skeletal);
    let count = Target::Rate(0.1).count(from_bvh.frame_count()).unwrap();
    for recovery in RECOVERIES {
        let a = extract::optimal(&from_bvh, recovery, count);
        let b = extract::optimal(&from_htr, recovery, count);
        let (ea, eb) = (
            total(&from_bvh, &a, recovery),
            total(&from_htr, &b, recovery),
        );
        assert!(
            (ea - eb).abs() <= 1e-6 * ea.max(1.0),
            "{recovery:?}: {ea} vs {eb}"
        );
    }
}

#[test]
fn marker_data_has_no_skeletal_mode() {
    let name = "opensim-core/walk_free_01.trc";
    let loaded = load(name, &fixture(name), None, &LoadOptions::default()).unwrap();
    assert_eq!(loaded.default_mode(), Mode::Markers);
    let err = loaded.poses(Some(Mode::Skeletal)).unwrap_err();
    assert!(err.to_string().contains("needs joint rotations"), "{err}");
}

#[test]
fn the_windows_bounds_never_change_its_key_frames_in_the_skeletal_mode() {
    // Slerp's bound carries each joint's turn down the chain below it: on
    // every BVH fixture, at fixed tolerances and at those a search settles
    // on, the window's key frames are those of measuring every frame.
    for name in BVH {
        let (_, p) = skeletal(name);
        for mode in RECOVERIES {
            let searched = mokey_tests::searched_window_tolerances(&p, mode);
            for tolerance in [2.0, 20.0].into_iter().chain(searched) {
                mokey_tests::assert_window_exact(&p, mode, tolerance, name);
            }
        }
    }
}

/// A synthetic BVH (generated here, not captured): a still root and a
/// chain of `joints` joints 30 cm apart, the first of which swings about
/// two axes at uneven speeds while every joint below it holds its local
/// rotation. Each joint's own turn is then zero below the first, and its
/// bone is carried only by the turns above it.
fn swinging_chain_bvh(joints: usize, frames: usize) -> String {
    let mut text = String::from("HIERARCHY\nROOT Base\n{\n  OFFSET 0 0 0\n");
    text += "  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n";
    for j in 1..=joints {
        text += &format!(
            "JOINT J{j}\n{{\n  OFFSET 0 30 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n"
        );
    }
    text += "End Site\n{\n  OFFSET 0 30 0\n}\n";
    for _ in 0..=joints {
        text += "}\n";
    }
    text += &format!("MOTION\nFrames: {frames}\nFrame Time: 0.01\n");
    for f in 0..frames {
        let t = f as f64;
        let z = 70.0 * (t / 37.0).sin() + 25.0 * (t / 11.0).sin();
        let x = 40.0 * (t / 23.0).cos();
        let mut row = vec![0.0; 6 + 3 * joints];
        // The first joint's Z and X rotations; the base and the other
        // joints hold still (the last one bent, so the chain is not
        // straight).
        row[6] = z;
        row[7] = x;
        if joints > 2 {
            row[6 + 3 * (joints - 1)] = 35.0;
        }
        let cells: Vec<String> = row.iter().map(|v| format!("{v:.6}")).collect();
        text += &cells.join(" ");
        text += "\n";
    }
    text
}

#[test]
fn the_slerp_windows_bound_carries_a_joints_turn_down_the_chain() {
    // Under slerp a joint's bone is carried by its parent's world rotation,
    // whose turn between two ends is bounded by the sum of the turns above
    // it. On a chain that swings from its first joint only, a bound that
    // took each joint's own turn would miss the whole swing below the first
    // bone; the window's key frames must still be those of measuring every
    // frame, at fixed tolerances and at those a search settles on.
    let figure = bvh::read(swinging_chain_bvh(6, 600).as_bytes())
        .unwrap()
        .articulated();
    let p = Poses::from_articulated(&figure).unwrap();
    assert!(p.rig().local);
    let searched = mokey_tests::searched_window_tolerances(&p, Recovery::Slerp);
    let mut keys = Vec::new();
    for tolerance in [0.5, 2.0, 10.0].into_iter().chain(searched) {
        mokey_tests::assert_window_exact(&p, Recovery::Slerp, tolerance, "swinging chain");
        keys.push(mokey_core::window::window(&p, Recovery::Slerp, tolerance).keyframe_count());
    }
    // The tolerances make windows of many sizes, all past two key frames.
    assert!(keys.iter().all(|&k| k > 2), "{keys:?}");
    assert!(keys[0] > keys[2], "{keys:?}");
}
