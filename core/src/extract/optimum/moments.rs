//! The cubic fit's sums over a row of segments from one anchor
//! ([`Moments`]): each sample added once, every segment's normal equations
//! read off them.

use glam::DVec3;

use crate::cubic::Normal;

/// One marker's sums over its samples after an anchor `a`, from which the
/// cubic fit's normal equations follow for any segment `a`–`b`: with
/// τ = t − a, the count, Σ τᵏ for k = 2…6, and Σ τᵏ (o − x_a) for
/// k = 1…3. The tangents' weights are polynomials in u = τ / (b − a)
/// (`u(1 − u)²` and `u²(u − 1)`), so each of the fit's sums is a
/// combination of these: a row of segments from one anchor sums each
/// sample once, not once per segment.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Moments {
    count: u32,
    /// Σ τᵏ for k = 2…6 (index k − 2).
    p: [f64; 5],
    /// Σ τᵏ (o − x_a) for k = 1…3 (index k − 1).
    q: [DVec3; 3],
}

impl Moments {
    /// τ¹ … τ⁶.
    pub(super) fn powers(tau: f64) -> [f64; 6] {
        let t2 = tau * tau;
        let t3 = t2 * tau;
        [tau, t2, t3, t2 * t2, t3 * t2, t3 * t3]
    }

    pub(super) fn add(&mut self, powers: &[f64; 6], r: DVec3) {
        self.count += 1;
        for (p, k) in self.p.iter_mut().zip(&powers[1..]) {
            *p += k;
        }
        for (q, k) in self.q.iter_mut().zip(powers) {
            *q += r * *k;
        }
    }

    /// The normal equations of the segment of chord `delta` = x_b − x_a
    /// and `inv` = 1 / (b − a): with uᵏ-sums Uₖ = Σ τᵏ·invᵏ,
    /// Σw₀² = U₂ − 4U₃ + 6U₄ − 4U₅ + U₆, Σw₀w₁ = −U₃ + 3U₄ − 3U₅ + U₆,
    /// Σw₁² = U₄ − 2U₅ + U₆, and against the residual from the chord
    /// r = (o − x_a) − u·Δ: Σw₀r = Q₁ − 2Q₂ + Q₃ − Δ(U₂ − 2U₃ + U₄),
    /// Σw₁r = Q₃ − Q₂ − Δ(U₄ − U₃), Qₖ = Σ τᵏ(o − x_a)·invᵏ.
    pub(super) fn normal(&self, delta: DVec3, inv: f64) -> Normal<DVec3> {
        let i2 = inv * inv;
        let i3 = i2 * inv;
        let [u2, u3, u4, u5, u6] = [
            self.p[0] * i2,
            self.p[1] * i3,
            self.p[2] * i2 * i2,
            self.p[3] * i3 * i2,
            self.p[4] * i3 * i3,
        ];
        let [q1, q2, q3] = [self.q[0] * inv, self.q[1] * i2, self.q[2] * i3];
        Normal::from_sums(
            u2 - 4.0 * u3 + 6.0 * u4 - 4.0 * u5 + u6,
            -u3 + 3.0 * u4 - 3.0 * u5 + u6,
            u4 - 2.0 * u5 + u6,
            q1 - 2.0 * q2 + q3 - delta * (u2 - 2.0 * u3 + u4),
            q3 - q2 - delta * (u4 - u3),
            self.count,
        )
    }
}
