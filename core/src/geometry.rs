//! Root-trajectory geometry (thesis ch. 4–5, SPEC §6): derivatives by finite
//! differences, curvature and torsion with the singular guards, and the
//! zero-lag Butterworth low-pass biomechanics uses before differencing.

use glam::DVec3;

/// First, second and third derivatives of a sampled curve with step `h`:
/// O(h⁴) central differences where the stencil fits, the O(h²) forward
/// (first half) or backward (second half) formulas of thesis §5.2 at the
/// ends. A derivative whose shortest stencil does not fit (fewer than 3, 4
/// or 5 samples) is zero.
#[must_use]
pub fn derivatives(r: &[DVec3], h: f64) -> [Vec<DVec3>; 3] {
    let n = r.len();
    let mut d1 = vec![DVec3::ZERO; n];
    let mut d2 = vec![DVec3::ZERO; n];
    let mut d3 = vec![DVec3::ZERO; n];
    let f = |i: usize| r[i];
    // A one-sided stencil reaching `k` samples away: forward in the first
    // half, backward in the second, whichever fits if only one does.
    let side = |i: usize, k: usize| -> Option<bool> {
        let forward = i + k < n;
        let backward = i >= k;
        match (forward, backward) {
            (true, true) => Some(i < n / 2),
            (true, false) => Some(true),
            (false, true) => Some(false),
            (false, false) => None,
        }
    };
    let h2 = h * h;
    let h3 = h2 * h;
    for i in 0..n {
        d1[i] = if i >= 2 && i + 2 < n {
            (-f(i + 2) + 8.0 * f(i + 1) - 8.0 * f(i - 1) + f(i - 2)) / (12.0 * h)
        } else {
            match side(i, 2) {
                Some(true) => (-3.0 * f(i) + 4.0 * f(i + 1) - f(i + 2)) / (2.0 * h),
                Some(false) => (3.0 * f(i) - 4.0 * f(i - 1) + f(i - 2)) / (2.0 * h),
                None => DVec3::ZERO,
            }
        };
        d2[i] = if i >= 2 && i + 2 < n {
            (-f(i + 2) + 16.0 * f(i + 1) - 30.0 * f(i) + 16.0 * f(i - 1) - f(i - 2)) / (12.0 * h2)
        } else {
            match side(i, 3) {
                Some(true) => (2.0 * f(i) - 5.0 * f(i + 1) + 4.0 * f(i + 2) - f(i + 3)) / h2,
                Some(false) => (2.0 * f(i) - 5.0 * f(i - 1) + 4.0 * f(i - 2) - f(i - 3)) / h2,
                None => DVec3::ZERO,
            }
        };
        d3[i] = if i >= 3 && i + 3 < n {
            (-f(i + 3) + 8.0 * f(i + 2) - 13.0 * f(i + 1) + 13.0 * f(i - 1) - 8.0 * f(i - 2)
                + f(i - 3))
                / (8.0 * h3)
        } else {
            match side(i, 4) {
                Some(true) => {
                    (-5.0 * f(i) + 18.0 * f(i + 1) - 24.0 * f(i + 2) + 14.0 * f(i + 3)
                        - 3.0 * f(i + 4))
                        / (2.0 * h3)
                }
                Some(false) => {
                    (5.0 * f(i) - 18.0 * f(i - 1) + 24.0 * f(i - 2) - 14.0 * f(i - 3)
                        + 3.0 * f(i - 4))
                        / (2.0 * h3)
                }
                None => DVec3::ZERO,
            }
        };
    }
    [d1, d2, d3]
}

/// Below these the curve is taken as still or straight (thesis §5.3):
/// speed in m/s, and |r′ × r″| in m²/s³.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Guards {
    /// 5 cm/s by default: above a standing subject's sway (1–7 mm/s on
    /// bmc/static_run's pelvis), below the slowest gait among the fixtures
    /// (walk_free_01, 0.10 m/s at least). Below it κ = |a⊥| / |v|² is sway
    /// and marker noise over a vanishing speed (up to 2.6·10⁴ 1/m on the
    /// static trial, a 0.04 mm radius), which in Cluster 4 turned most of a
    /// still take into reference frames. Measured in `docs/decisions.md`.
    pub min_speed_m_per_s: f64,
    /// |r′ × r″| below which the curve is straight and τ is 0 (m²/s³).
    pub min_cross_m2_per_s3: f64,
}

impl Default for Guards {
    fn default() -> Self {
        Self {
            min_speed_m_per_s: 0.05,
            min_cross_m2_per_s3: 1e-9,
        }
    }
}

/// Curvature κ = |r′ × r″| / |r′|³ and torsion τ = (r′ × r″)·r‴ / |r′ × r″|²
/// of a curve in metres sampled every `h` seconds, in 1/m; both 0 where the
/// curve is still (|r′| small) and τ 0 where it is straight (|r′ × r″|
/// small). Never NaN for finite input.
#[must_use]
pub fn curvature_torsion(r: &[DVec3], h: f64, guards: Guards) -> (Vec<f64>, Vec<f64>) {
    let [d1, d2, d3] = derivatives(r, h);
    let mut kappa = vec![0.0; r.len()];
    let mut tau = vec![0.0; r.len()];
    for i in 0..r.len() {
        let speed = d1[i].length();
        // NaN speeds fail this too.
        if speed.is_nan() || speed < guards.min_speed_m_per_s {
            continue;
        }
        let c = d1[i].cross(d2[i]);
        let c_len = c.length();
        kappa[i] = c_len / (speed * speed * speed);
        if c_len >= guards.min_cross_m2_per_s3 {
            tau[i] = c.dot(d3[i]) / (c_len * c_len);
        }
        if !kappa[i].is_finite() {
            kappa[i] = 0.0;
        }
        if !tau[i].is_finite() {
            tau[i] = 0.0;
        }
    }
    (kappa, tau)
}

/// Whether [`lowpass_zero_lag`] filters `n` samples at these rates (a
/// cutoff below Nyquist, 4 samples at least) rather than returning them as
/// they are.
#[must_use]
pub fn lowpass_filters(n: usize, rate_hz: f64, cutoff_hz: f64) -> bool {
    n >= 4 && cutoff_hz > 0.0 && cutoff_hz < 0.5 * rate_hz
}

/// A zero-lag low-pass: a second-order Butterworth run forward and backward
/// (fourth order in effect, as biomechanics does), its cutoff corrected for
/// the double pass so the −3 dB point is at `cutoff_hz` (Winter's 0.802).
/// The ends are padded by odd reflection so the filter starts settled.
/// Returns the input unchanged when the cutoff is not below Nyquist or
/// there are fewer than 4 samples.
#[must_use]
pub fn lowpass_zero_lag(x: &[DVec3], rate_hz: f64, cutoff_hz: f64) -> Vec<DVec3> {
    let n = x.len();
    if !lowpass_filters(n, rate_hz, cutoff_hz) {
        return x.to_vec();
    }
    // Double-pass correction: C = (2^(1/2) − 1)^(−1/4) for two passes.
    let corrected = cutoff_hz / 0.802;
    let wc = (std::f64::consts::PI * corrected.min(0.49 * rate_hz) / rate_hz).tan();
    let k1 = std::f64::consts::SQRT_2 * wc;
    let k2 = wc * wc;
    let a0 = k2 / (1.0 + k1 + k2);
    let a1 = 2.0 * a0;
    let a2 = a0;
    let b1 = 2.0 * a0 * (1.0 / k2 - 1.0);
    let b2 = 1.0 - (a0 + a1 + a2 + b1);
    let pad = 3 * 2.min(n - 1).max(1) * 4;
    let pad = pad.min(n - 1);
    // Odd reflection about each end: 2·x0 − x[k].
    let mut ext = Vec::with_capacity(n + 2 * pad);
    for k in (1..=pad).rev() {
        ext.push(2.0 * x[0] - x[k]);
    }
    ext.extend_from_slice(x);
    for k in 1..=pad {
        ext.push(2.0 * x[n - 1] - x[n - 1 - k]);
    }
    let pass = |v: &mut Vec<DVec3>| {
        let (mut x1, mut x2) = (v[0], v[0]);
        let (mut y1, mut y2) = (v[0], v[0]);
        for s in v.iter_mut() {
            let x0 = *s;
            let y0 = a0 * x0 + a1 * x1 + a2 * x2 + b1 * y1 + b2 * y2;
            x2 = x1;
            x1 = x0;
            y2 = y1;
            y1 = y0;
            *s = y0;
        }
    };
    pass(&mut ext);
    ext.reverse();
    pass(&mut ext);
    ext.reverse();
    ext[pad..pad + n].to_vec()
}
