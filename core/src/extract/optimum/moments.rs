//! The cubic fit's sums over a row of segments from one anchor
//! ([`Moments`]): each sample added once, every segment's normal equations
//! read off them.

use super::lanes::{Block, Columns, LANES, Mask, masked, sub};
use crate::cubic::f32_round_one;

/// Every marker's sums over its samples after an anchor `a`, from which
/// the cubic fit's normal equations follow for any segment `a`–`b`: with
/// τ = t − a, the count, Σ τᵏ for k = 2…6, and Σ τᵏ (o − x_a) for
/// k = 1…3. The tangents' weights are polynomials in u = τ / (b − a)
/// (`u(1 − u)²` and `u²(u − 1)`), so each of the fit's sums is a
/// combination of these: a row of segments from one anchor sums each
/// sample once, not once per segment. Kept in blocks of markers
/// ([`super::lanes`]); each marker's sums are added in frame order.
#[derive(Clone, Debug, Default)]
pub(super) struct Moments {
    /// The samples' count (exact in an f64).
    count: Vec<Block>,
    /// Σ τᵏ for k = 2…6 (index k − 2).
    p: [Vec<Block>; 5],
    /// Σ τᵏ (o − x_a) for k = 1…3 (index k − 1).
    q: [Columns; 3],
}

impl Moments {
    /// τ¹ … τ⁶.
    pub(super) fn powers(tau: f64) -> [f64; 6] {
        let t2 = tau * tau;
        let t3 = t2 * tau;
        [tau, t2, t3, t2 * t2, t3 * t2, t3 * t3]
    }

    /// No samples, for `blocks` blocks of markers.
    pub(super) fn reset(&mut self, blocks: usize) {
        for v in std::iter::once(&mut self.count).chain(&mut self.p) {
            v.clear();
            v.resize(blocks, [0.0; LANES]);
        }
        for q in &mut self.q {
            q.reset(blocks);
        }
    }

    /// Adds a frame's samples `o` (where `present`), at `powers` of its τ,
    /// against the anchor's positions `x`.
    pub(super) fn add(
        &mut self,
        powers: &[f64; 6],
        present: &[Mask],
        [ox, oy, oz]: [&[Block]; 3],
        [xx, xy, xz]: [&[Block]; 3],
    ) {
        let n = self.count.len();
        let (present, ox, oy, oz) = (&present[..n], &ox[..n], &oy[..n], &oz[..n]);
        let (xx, xy, xz) = (&xx[..n], &xy[..n], &xz[..n]);
        let count = &mut self.count[..n];
        let [p2, p3, p4, p5, p6] = &mut self.p;
        let mut p = [
            &mut p2[..n],
            &mut p3[..n],
            &mut p4[..n],
            &mut p5[..n],
            &mut p6[..n],
        ];
        let [q1, q2, q3] = &mut self.q;
        let mut q = [
            [&mut q1.x[..n], &mut q1.y[..n], &mut q1.z[..n]],
            [&mut q2.x[..n], &mut q2.y[..n], &mut q2.z[..n]],
            [&mut q3.x[..n], &mut q3.y[..n], &mut q3.z[..n]],
        ];
        for k in 0..n {
            let mask = present[k];
            if mask == [0; LANES] {
                continue;
            }
            let r = [
                sub(&ox[k], &xx[k]),
                sub(&oy[k], &xy[k]),
                sub(&oz[k], &xz[k]),
            ];
            add(&mut count[k], &mask, |_| 1.0);
            for (pj, tj) in p.iter_mut().zip(&powers[1..]) {
                add(&mut pj[k], &mask, |_| *tj);
            }
            for (qj, tj) in q.iter_mut().zip(powers) {
                for (qc, rc) in qj.iter_mut().zip(&r) {
                    add(&mut qc[k], &mask, |l| rc[l] * tj);
                }
            }
        }
    }

    /// Block `k`'s fitted tangent offsets on the segment of chord `delta`
    /// = x_b − x_a (x, y, z) and `inv` = 1 / (b − a), as `[out, into]` by
    /// coordinate, rounded to f32 as the key-frame file stores them. Each
    /// lane's normal equations, with uᵏ-sums Uₖ = Σ τᵏ·invᵏ:
    /// Σw₀² = U₂ − 4U₃ + 6U₄ − 4U₅ + U₆, Σw₀w₁ = −U₃ + 3U₄ − 3U₅ + U₆,
    /// Σw₁² = U₄ − 2U₅ + U₆, and against the residual from the chord
    /// r = (o − x_a) − u·Δ: Σw₀r = Q₁ − 2Q₂ + Q₃ − Δ(U₂ − 2U₃ + U₄),
    /// Σw₁r = Q₃ − Q₂ − Δ(U₄ − U₃), Qₖ = Σ τᵏ(o − x_a)·invᵏ; solved as
    /// [`crate::cubic::Normal`] solves them (one sample: the minimum-norm
    /// offsets through it; none, or a singular system: the line), with
    /// one division per lane and a product per offset. A lane with no
    /// sample (the padding too) gets 0.
    pub(super) fn tangents(&self, k: usize, delta: [&Block; 3], inv: f64) -> [[Block; 3]; 2] {
        let i2 = inv * inv;
        let i3 = i2 * inv;
        let p = |j: usize| &self.p[j][k];
        let mut out = [[[0.0; LANES]; 3]; 2];
        for l in 0..LANES {
            let (u2, u3, u4, u5, u6) = (
                p(0)[l] * i2,
                p(1)[l] * i3,
                p(2)[l] * i2 * i2,
                p(3)[l] * i3 * i2,
                p(4)[l] * i3 * i3,
            );
            let s00 = u2 - 4.0 * u3 + 6.0 * u4 - 4.0 * u5 + u6;
            let s01 = -u3 + 3.0 * u4 - 3.0 * u5 + u6;
            let s11 = u4 - 2.0 * u5 + u6;
            let (c0, c1) = (u2 - 2.0 * u3 + u4, u4 - u3);
            // One sample: the minimum-norm offsets through it, r / (s00 +
            // s11); two or more: the 2 × 2 system by Cramer's rule; else,
            // or where the divisor is not usable, the line (a scale of 0).
            let count = self.count[k][l];
            let (single, den) = if count == 1.0 {
                (true, s00 + s11)
            } else {
                (false, s00 * s11 - s01 * s01)
            };
            let usable = if single {
                den > 0.0
            } else {
                count >= 2.0 && den.abs() > 0.0 && den.is_finite()
            };
            let scale = if usable { 1.0 / den } else { 0.0 };
            for (c, q) in self.q_lanes(k).into_iter().enumerate() {
                let (q1, q2, q3) = (q[0][l] * inv, q[1][l] * i2, q[2][l] * i3);
                let d = delta[c][l];
                let r0 = q1 - 2.0 * q2 + q3 - d * c0;
                let r1 = q3 - q2 - d * c1;
                let (n0, n1) = if single {
                    (r0, r1)
                } else {
                    (r0 * s11 + r1 * -s01, r1 * s00 + r0 * -s01)
                };
                out[0][c][l] = f32_round_one(n0 * scale);
                out[1][c][l] = f32_round_one(n1 * scale);
            }
        }
        out
    }

    /// Block `k`'s Σ τᵏ (o − x_a), k = 1…3, per coordinate.
    fn q_lanes(&self, k: usize) -> [[&Block; 3]; 3] {
        let [q1, q2, q3] = &self.q;
        [
            [&q1.x[k], &q2.x[k], &q3.x[k]],
            [&q1.y[k], &q2.y[k], &q3.y[k]],
            [&q1.z[k], &q2.z[k], &q3.z[k]],
        ]
    }
}

/// `sum` += `v(l)` in each lane `l` where `mask` is set.
#[inline]
fn add(sum: &mut Block, mask: &Mask, v: impl Fn(usize) -> f64) {
    for l in 0..LANES {
        sum[l] += masked(v(l), mask[l]);
    }
}
