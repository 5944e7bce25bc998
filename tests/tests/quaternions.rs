//! Quaternion tools (SPEC §4): q and −q are one rotation; slerp hits its
//! ends, stays unit, takes the short arc and is finite for equal and
//! opposite inputs; the distance is symmetric and a metric.

use glam::{DQuat, DVec3};
use mokey_core::quat::{chord_deg, distance_deg, exp, log, nlerp, pow, slerp, swing};
use proptest::prelude::*;

fn rotation() -> impl Strategy<Value = DQuat> {
    (-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0)
        .prop_filter("non-zero", |(x, y, z, w)| {
            x * x + y * y + z * z + w * w > 1e-3
        })
        .prop_map(|(x, y, z, w)| {
            let q = DQuat::from_xyzw(x, y, z, w);
            q * (1.0 / q.length())
        })
}

fn same_rotation(a: DQuat, b: DQuat, tol: f64) -> bool {
    distance_deg(a, b) < tol
}

proptest! {
    #[test]
    fn q_and_minus_q_are_one_rotation(q in rotation(), v in (-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0)) {
        let v = DVec3::new(v.0, v.1, v.2);
        prop_assert!(distance_deg(q, -q) < 1e-6);
        prop_assert!(((q * v) - ((-q) * v)).length() < 1e-12);
        let p = DQuat::from_rotation_z(0.3);
        prop_assert!((distance_deg(q, p) - distance_deg(-q, p)).abs() < 1e-9);
    }

    #[test]
    fn slerp_hits_its_ends_and_stays_unit(a in rotation(), b in rotation(), t in 0.0f64..1.0) {
        prop_assert!(same_rotation(slerp(a, b, 0.0), a, 1e-6));
        prop_assert!(same_rotation(slerp(a, b, 1.0), b, 1e-6));
        let q = slerp(a, b, t);
        prop_assert!((q.length() - 1.0).abs() < 1e-12, "|q| = {}", q.length());
        prop_assert!((nlerp(a, b, t).length() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn slerp_takes_the_short_arc(a in rotation(), b in rotation(), t in 0.0f64..1.0) {
        // The angle travelled is t of the (short) angle between them, and
        // b and −b give the same path.
        let total = distance_deg(a, b);
        prop_assert!(total <= 180.0 + 1e-9);
        let q = slerp(a, b, t);
        prop_assert!((distance_deg(a, q) - t * total).abs() < 1e-6, "{} vs {}", distance_deg(a, q), t * total);
        prop_assert!(same_rotation(q, slerp(a, -b, t), 1e-6));
    }

    #[test]
    fn distance_is_symmetric_and_meets_the_triangle_inequality(a in rotation(), b in rotation(), c in rotation()) {
        prop_assert!((distance_deg(a, b) - distance_deg(b, a)).abs() < 1e-9);
        prop_assert!(distance_deg(a, c) <= distance_deg(a, b) + distance_deg(b, c) + 1e-7);
        prop_assert!(distance_deg(a, a) < 1e-5);
    }

    /// The clustering's bounds rest on this: the chord is a metric on
    /// rotations (q and −q one), never above the angle, and close to it
    /// for small angles.
    #[test]
    fn the_chord_is_a_metric_below_the_angle(a in rotation(), b in rotation(), c in rotation(), t in 0.0f64..1.0) {
        prop_assert_eq!(chord_deg(a, b).to_bits(), chord_deg(b, a).to_bits());
        prop_assert_eq!(chord_deg(a, -b).to_bits(), chord_deg(a, b).to_bits());
        prop_assert!(chord_deg(a, c) <= chord_deg(a, b) + chord_deg(b, c) + 1e-9);
        prop_assert!(chord_deg(a, b) <= distance_deg(a, b));
        prop_assert!(chord_deg(a, a) < 1e-5);
        // Below 29°, within 1 % of the angle.
        let near = slerp(a, b, t * 29.0 / distance_deg(a, b).max(29.0));
        let (s, d) = (chord_deg(a, near), distance_deg(a, near));
        prop_assert!(s <= d && s >= 0.99 * d, "{} against {}", s, d);
    }

    #[test]
    fn exp_log_pow_agree(q in rotation(), t in -2.0f64..2.0) {
        prop_assert!(same_rotation(exp(log(q)), q, 1e-6));
        prop_assert!(same_rotation(pow(q, 1.0), q, 1e-6));
        // pow scales the angle: q^t is slerp from the identity.
        if (0.0..=1.0).contains(&t) {
            prop_assert!(same_rotation(pow(q, t), slerp(DQuat::IDENTITY, q, t), 1e-6));
        }
    }

    #[test]
    fn swing_takes_a_to_b(a in (-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0), b in (-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0)) {
        let (a, b) = (DVec3::new(a.0, a.1, a.2), DVec3::new(b.0, b.1, b.2));
        prop_assume!(a.length() > 1e-3 && b.length() > 1e-3);
        let q = swing(a, b);
        prop_assert!(((q * a.normalize_or_zero()) - b.normalize_or_zero()).length() < 1e-9);
    }
}

#[test]
fn slerp_is_finite_for_equal_and_opposite_inputs() {
    let q = DQuat::from_rotation_y(1.0);
    for t in [0.0, 0.25, 0.5, 1.0] {
        let same = slerp(q, q, t);
        assert!(same.is_finite() && same_rotation(same, q, 1e-9));
        // −q is the same rotation: the short arc is no arc at all.
        let opposite = slerp(q, -q, t);
        assert!(opposite.is_finite() && same_rotation(opposite, q, 1e-9));
    }
    // Two half turns about perpendicular axes are 180° apart: still finite.
    let a = DQuat::from_rotation_x(std::f64::consts::PI);
    let b = DQuat::IDENTITY;
    let mid = slerp(a, b, 0.5);
    assert!(mid.is_finite() && (mid.length() - 1.0).abs() < 1e-12);
}

#[test]
fn swing_of_opposite_and_parallel_directions() {
    let q = swing(DVec3::X, -DVec3::X * 2.0);
    assert!(((q * DVec3::X) + DVec3::X).length() < 1e-12);
    assert_eq!(swing(DVec3::Y, DVec3::Y * 5.0), DQuat::IDENTITY);
    assert_eq!(swing(DVec3::ZERO, DVec3::Y), DQuat::IDENTITY);
}
