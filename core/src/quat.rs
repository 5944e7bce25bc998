//! Quaternion tools on glam's `DQuat` (thesis ch. 3, SPEC §4): distance in
//! degrees, short-arc slerp with the near-zero fallback, nlerp, exp / log /
//! pow, and the smallest rotation between two directions.
//!
//! q and −q are the same rotation: every function here treats them alike.

use glam::{DQuat, DVec3};

/// Below this angle (radians) between two quaternions on the 4-sphere,
/// slerp falls back to normalised lerp (thesis §7.2: sin θ → 0).
const SLERP_EPSILON: f64 = 1e-6;

/// The angle of the rotation `q2 q1⁻¹` in degrees, in [0, 180]:
/// `2·acos(|⟨q1, q2⟩|)`. The absolute value makes q and −q one rotation.
///
/// # Preconditions
/// `q1` and `q2` are unit quaternions (as are [`chord_deg`]'s and
/// [`distance_rad`]'s).
#[must_use]
#[inline]
pub fn distance_deg(q1: DQuat, q2: DQuat) -> f64 {
    let x2 = half_chord_sq(q1, q2);
    if x2 < NEAR_X2 {
        DEG_4 * x2.sqrt() * asin_series(x2)
    } else {
        (4.0 * x2.sqrt().min(1.0).asin()).to_degrees()
    }
}

/// The chord between two rotations in [`distance_deg`]'s units:
/// `(4·180/π)·x` for the half chord x = min(|q1 − q2|, |q1 + q2|)/2, where
/// the angle is `(4·180/π)·asin x`. A metric (the chord of the 3-sphere
/// with q and −q one point) and never above [`distance_deg`] (asin x ≥ x),
/// within 1 % of it below 29°: what the clustering's triangle-inequality
/// bounds are taken in, a square root cheaper than the angle.
#[must_use]
#[inline]
pub fn chord_deg(q1: DQuat, q2: DQuat) -> f64 {
    DEG_4 * half_chord_sq(q1, q2).sqrt()
}

/// [`distance_deg`] in radians, in [0, π].
#[must_use]
#[inline]
pub fn distance_rad(q1: DQuat, q2: DQuat) -> f64 {
    let x2 = half_chord_sq(q1, q2);
    if x2 < NEAR_X2 {
        4.0 * x2.sqrt() * asin_series(x2)
    } else {
        4.0 * x2.sqrt().min(1.0).asin()
    }
}

/// 4 · 180 / π: radians of `4·asin` to degrees in one product.
const DEG_4: f64 = 4.0 * (180.0 / std::f64::consts::PI);

/// Below this x², `asin x` is its series ([`asin_series`]): x < 0.125.
const NEAR_X2: f64 = 0.125 * 0.125;

/// x² for the half chord x = |q1 ∓ q2| / 2 between two unit quaternions,
/// q2's sign the nearer one: `2·acos(|⟨q1,q2⟩|)` loses half its digits near
/// 0 (acos(1 − ε) ≈ √2ε). The chord c = |q1 − q2| (q2 sign-aligned, so q
/// and −q are one rotation) is 2·sin(φ/2) for their angle φ, and the
/// rotation's angle is 2φ = 4·asin(c/2): full precision everywhere. The
/// sign is the one with the shorter chord. For unit quaternions
/// |q1 − q2|² + |q1 + q2|² = 4, so a |q1 − q2|² below 1.99 is the shorter
/// one, whatever the rounding: the other is then left out (most pairs the
/// clustering compares are near, and canonical, w ≥ 0).
#[inline(always)]
fn half_chord_sq(p: DQuat, q: DQuat) -> f64 {
    let (dx, dy, dz, dw) = (p.x - q.x, p.y - q.y, p.z - q.z, p.w - q.w);
    let minus = (dx * dx + dy * dy) + (dz * dz + dw * dw);
    if minus < 1.99 {
        return 0.25 * minus;
    }
    let (sx, sy, sz, sw) = (p.x + q.x, p.y + q.y, p.z + q.z, p.w + q.w);
    let plus = (sx * sx + sy * sy) + (sz * sz + sw * sw);
    0.25 * minus.min(plus)
}

/// `asin(x) / x` for x² < [`NEAR_X2`]: x + x³/6 + 3x⁵/40 + 5x⁷/112 +
/// 35x⁹/1152 + 63x¹¹/2816 + …, over x; the first omitted term is below
/// 3e-13 of x there. For the small angles clustering mostly sees, a short
/// polynomial instead of a transcendental call.
#[inline(always)]
fn asin_series(x2: f64) -> f64 {
    1.0 + x2
        * (1.0 / 6.0
            + x2 * (3.0 / 40.0 + x2 * (5.0 / 112.0 + x2 * (35.0 / 1152.0 + x2 * (63.0 / 2816.0)))))
}

/// Spherical linear interpolation on the short arc: `t = 0` gives `q1`,
/// `t = 1` gives `q2` (or `−q2`, the same rotation). The same arc the
/// recovery walks (`SlerpArc`).
///
/// # Preconditions
/// `q1` and `q2` are unit quaternions.
#[must_use]
pub fn slerp(q1: DQuat, q2: DQuat, t: f64) -> DQuat {
    SlerpArc::new(q1, q2).at(t)
}

/// Slerp between two fixed rotations, with the arc worked out once.
#[derive(Clone, Copy, Debug)]
pub(crate) struct SlerpArc {
    q1: DQuat,
    q2: DQuat,
    /// The arc's angle (radians), on the short side.
    pub(crate) theta: f64,
    /// 1 / sin θ, or 0 where θ is below [`SLERP_EPSILON`] (then nlerp).
    inv_sin: f64,
}

impl SlerpArc {
    pub(crate) fn new(q1: DQuat, q2: DQuat) -> Self {
        let dot = q1.dot(q2);
        // The short arc (thesis §7.2): −q2 is the same rotation as q2.
        let (q2, dot) = if dot < 0.0 { (-q2, -dot) } else { (q2, dot) };
        let theta = dot.min(1.0).acos();
        let inv_sin = if theta < SLERP_EPSILON {
            0.0
        } else {
            1.0 / theta.sin()
        };
        Self {
            q1,
            q2,
            theta,
            inv_sin,
        }
    }

    /// The rotation at step k of `steps` (t = k / steps), given
    /// `sines[j] = sin(j·θ/steps)` for j = 0..=steps: sin((1 − t)θ) is
    /// `sines[steps − k]`, so one table serves both weights.
    /// The rotation at `t` (0 gives `q1`, 1 gives `q2` or `−q2`).
    pub(crate) fn at(&self, t: f64) -> DQuat {
        if self.inv_sin == 0.0 {
            // sin θ ≈ 0: lim sin(tθ)/sin θ = t, so slerp is lerp (thesis §7.2).
            return nlerp(self.q1, self.q2, t);
        }
        let a = ((1.0 - t) * self.theta).sin() * self.inv_sin;
        let b = (t * self.theta).sin() * self.inv_sin;
        self.weighted(a, b)
    }

    #[inline]
    pub(crate) fn at_step(&self, k: usize, steps: usize, sines: &[f64]) -> DQuat {
        if self.inv_sin == 0.0 {
            // Nearly equal: lerp, the limit of slerp (thesis §7.2).
            return nlerp(self.q1, self.q2, k as f64 / steps as f64);
        }
        let a = sines[steps - k] * self.inv_sin;
        let b = sines[k] * self.inv_sin;
        self.weighted(a, b)
    }

    #[inline]
    fn weighted(&self, a: f64, b: f64) -> DQuat {
        DQuat::from_xyzw(
            a * self.q1.x + b * self.q2.x,
            a * self.q1.y + b * self.q2.y,
            a * self.q1.z + b * self.q2.z,
            a * self.q1.w + b * self.q2.w,
        )
    }
}

/// Normalised linear interpolation on the short arc.
#[must_use]
pub fn nlerp(q1: DQuat, q2: DQuat, t: f64) -> DQuat {
    let q2 = if q1.dot(q2) < 0.0 { -q2 } else { q2 };
    nlerp_aligned(q1, q2, t)
}

fn nlerp_aligned(q1: DQuat, q2: DQuat, t: f64) -> DQuat {
    let q = DQuat::from_xyzw(
        q1.x + t * (q2.x - q1.x),
        q1.y + t * (q2.y - q1.y),
        q1.z + t * (q2.z - q1.z),
        q1.w + t * (q2.w - q1.w),
    );
    normalize_or(q, q1)
}

/// `q / |q|`, or `fallback` when `q` is (near) zero or not finite.
#[must_use]
#[inline]
pub fn normalize_or(q: DQuat, fallback: DQuat) -> DQuat {
    let len = q.length();
    if len > 1e-12 && len.is_finite() {
        q * (1.0 / len)
    } else {
        fallback
    }
}

/// The exponential of a pure quaternion `(v, 0)`: `cos|v| + v̂ sin|v|`.
#[must_use]
pub fn exp(v: DVec3) -> DQuat {
    let angle = v.length();
    if angle < 1e-12 {
        // sin|v|/|v| → 1.
        return normalize_or(DQuat::from_xyzw(v.x, v.y, v.z, 1.0), DQuat::IDENTITY);
    }
    let s = angle.sin() / angle;
    DQuat::from_xyzw(v.x * s, v.y * s, v.z * s, angle.cos())
}

/// The logarithm of a unit quaternion as a pure quaternion `v` with
/// `exp(v) = q`, |v| in [0, π]; for q and −q it gives the short-arc one
/// (|v| ≤ π/2), so `exp(2·log q)` is the rotation of q.
#[must_use]
pub fn log(q: DQuat) -> DVec3 {
    let q = if q.w < 0.0 { -q } else { q };
    let v = DVec3::new(q.x, q.y, q.z);
    let s = v.length();
    if s < 1e-12 {
        return v;
    }
    let angle = s.atan2(q.w);
    v * (angle / s)
}

/// `q^t = exp(t · log q)`: the rotation of q scaled to `t` of its angle.
#[must_use]
pub fn pow(q: DQuat, t: f64) -> DQuat {
    exp(log(q) * t)
}

/// The smallest rotation taking direction `from` to direction `to` (thesis
/// §9.2): axis `from × to`, angle `atan2(|from × to|, from · to)` — not the
/// thesis' `arcsin`, which is wrong past 90°. Parallel directions give the
/// identity; opposite ones a half turn about any axis perpendicular to
/// `from` (the singular case of §9.3). Zero vectors give the identity.
#[must_use]
pub fn swing(from: DVec3, to: DVec3) -> DQuat {
    let (Some(a), Some(b)) = (from.try_normalize(), to.try_normalize()) else {
        return DQuat::IDENTITY;
    };
    swing_unit(a, b)
}

/// [`swing`] for directions already of unit length.
///
/// # Preconditions
/// `a` and `b` are unit vectors.
#[must_use]
#[inline]
pub fn swing_unit(a: DVec3, b: DVec3) -> DQuat {
    swing_to(a, b, 1.0)
}

/// [`swing_unit`] from the unit vector `a` to a vector `b` of length
/// `l > 0` that is not normalised: the same rotation, without dividing `b`
/// by its length. Divisions and square roots share one unit of the CPU,
/// and three divisions fewer per bone make the representation of a long
/// take about a tenth faster.
///
/// # Preconditions
/// `a` is a unit vector; `l` is `b`'s length.
#[must_use]
#[inline]
pub fn swing_to(a: DVec3, b: DVec3, l: f64) -> DQuat {
    let cos_l = a.dot(b);
    if cos_l < (-1.0 + 1e-6) * l {
        // (Nearly) opposite: the half-way vector is ill-conditioned. The
        // rotation about a × b by atan2(|a × b|, a · b) — or, exactly
        // opposite, a half turn about any axis perpendicular to `from`.
        let u = b / l;
        let axis = a.cross(u);
        let sin = axis.length();
        if sin < 1e-12 {
            return DQuat::from_axis_angle(a.any_orthonormal_vector(), std::f64::consts::PI);
        }
        return DQuat::from_axis_angle(axis / sin, sin.atan2(a.dot(u)));
    }
    // The same rotation without trigonometry: the quaternion (a × b̂, 1 + a·b̂)
    // has angle atan2(|a × b̂|, a · b̂) about a × b once normalised (its half
    // angle's tangent is |a × b̂| / (1 + a · b̂)), and (a × b, l + a · b) is
    // that quaternion scaled by l. Parallel gives the identity. Its length
    // is at least l·√(2·10⁻⁶) here, above `normalize_or`'s floor for any
    // bone longer than 10⁻⁹.
    let axis = a.cross(b);
    let q = DQuat::from_xyzw(axis.x, axis.y, axis.z, l + cos_l);
    normalize_or(q, DQuat::IDENTITY)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The recovery's stepping (a table of sines) lands where slerp at
    /// t = k / steps does, on short, long and near-zero arcs.
    #[test]
    fn stepping_an_arc_is_slerp_at_each_step() {
        let axis = DVec3::new(1.0, 2.0, -0.5).normalize_or_zero();
        for angle in [1e-9, 0.01, 1.0, 3.0] {
            let q1 = DQuat::from_axis_angle(DVec3::new(0.0, 0.0, 1.0), 0.3);
            let q2 = q1 * DQuat::from_axis_angle(axis, angle);
            let arc = SlerpArc::new(q1, q2);
            let steps = 7;
            let sines: Vec<f64> = (0..=steps)
                .map(|j| (j as f64 * arc.theta / steps as f64).sin())
                .collect();
            for k in 0..=steps {
                let a = arc.at_step(k, steps, &sines);
                let b = slerp(q1, q2, k as f64 / steps as f64);
                assert!(
                    (a - b).length() < 1e-12,
                    "angle {angle}, step {k}: {a} against {b}"
                );
            }
        }
    }

    /// Numbers in [−1, 1) from a fixed seed (a linear congruential
    /// generator, so the tests need no dependency).
    fn uniform(mut seed: u64) -> impl FnMut() -> f64 {
        move || {
            seed = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        }
    }

    #[test]
    fn the_distance_in_degrees_is_the_one_in_radians_on_both_branches() {
        let mut next = uniform(11);
        let (mut near, mut far) = (0, 0);
        for k in 0..3000 {
            let p = normalize_or(
                DQuat::from_xyzw(next(), next(), next(), next()),
                DQuat::IDENTITY,
            );
            // Near pairs (the series), far ones (asin), both signs, equal
            // and opposite ones.
            let scale = [1e-9, 1e-3, 0.05, 0.2, 1.0, 3.0][k % 6];
            let axis = DVec3::new(next(), next(), next()) * scale;
            let step = DQuat::from_scaled_axis(axis);
            // The step's angle, folded into [0, π].
            let turn = axis.length() % std::f64::consts::TAU;
            let exact = turn.min(std::f64::consts::TAU - turn).to_degrees();
            let q = match k % 7 {
                0 => p,
                1 => -p,
                2 => -(step * p),
                _ => step * p,
            };
            let d = distance_deg(p, q);
            if k % 7 > 1 {
                assert!((d - exact).abs() < 1e-9 * exact + 1e-12, "{d} vs {exact}");
            } else {
                assert_eq!(d, 0.0);
            }
            assert!((distance_rad(p, q).to_degrees() - d).abs() < 1e-9);
            assert_eq!(d.to_bits(), distance_deg(q, p).to_bits(), "symmetric");
            if d > 28.96 {
                far += 1;
            } else {
                near += 1;
            }
        }
        assert!(
            far > 100 && near > 100,
            "both branches: {near} near, {far} far"
        );
    }

    #[test]
    fn the_half_chord_is_the_shorter_of_both_to_the_bit() {
        // Leaving out |q1 + q2| below |q1 − q2|² = 1.99 must not change a
        // bit, above all near ⟨q1, q2⟩ = 0 (a half turn), where the two
        // chords meet.
        let both = |p: DQuat, q: DQuat| {
            let (d, s) = (p - q, p + q);
            let minus = (d.x * d.x + d.y * d.y) + (d.z * d.z + d.w * d.w);
            let plus = (s.x * s.x + s.y * s.y) + (s.z * s.z + s.w * s.w);
            0.25 * minus.min(plus)
        };
        let mut next = uniform(5);
        let mut near_half = 0;
        for k in 0..20_000 {
            let p = normalize_or(
                DQuat::from_xyzw(next(), next(), next(), next()),
                DQuat::IDENTITY,
            );
            let q = normalize_or(
                DQuat::from_xyzw(next(), next(), next(), next()),
                DQuat::IDENTITY,
            );
            // Every other pair made nearly orthogonal on the 3-sphere.
            let q = if k % 2 == 0 {
                normalize_or(q - p * p.dot(q) * (1.0 - 1e-6 * next()), q)
            } else {
                q
            };
            near_half += usize::from(p.dot(q).abs() < 1e-5);
            for (a, b) in [(p, q), (p, -q), (-p, q)] {
                assert_eq!(half_chord_sq(a, b).to_bits(), both(a, b).to_bits());
            }
        }
        assert!(near_half > 5000, "{near_half} pairs near a half turn");
    }

    #[test]
    fn swing_to_a_long_vector_is_the_swing_to_its_direction() {
        let mut next = uniform(7);
        for k in 0..2000 {
            let Some(a) = DVec3::new(next(), next(), next()).try_normalize() else {
                continue;
            };
            // Every tenth nearly opposite to `a`, for the other branch.
            let b = if k % 10 == 0 {
                -a * 3.0 + DVec3::new(next(), next(), next()) * 1e-7
            } else {
                DVec3::new(next(), next(), next()) * 500.0
            };
            let l = b.length();
            let (got, want) = (swing_to(a, b, l), swing_unit(a, b / l));
            assert!((got - want).length() < 1e-12, "{a} {b}: {got} vs {want}");
            if k % 10 != 0 {
                assert!((got * a - b / l).length() < 1e-12);
            }
        }
    }

    #[test]
    fn swing_is_exact_past_ninety_degrees() {
        let from = DVec3::X;
        for deg in [0.0f64, 30.0, 89.0, 90.0, 91.0, 135.0, 179.0, 180.0] {
            let r = deg.to_radians();
            let to = DVec3::new(r.cos(), r.sin(), 0.0) * 3.0;
            let q = swing(from, to);
            let got = q * from;
            assert!((got - to / 3.0).length() < 1e-12, "{deg}: {got}");
            assert!(
                (distance_deg(DQuat::IDENTITY, q) - deg).abs() < 1e-9,
                "{deg}"
            );
        }
    }
}
