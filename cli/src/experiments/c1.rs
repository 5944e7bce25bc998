//! The other tangent model the issue asks to measure: C¹ curves, one
//! tangent per key shared by the two segments that meet there, fitted
//! jointly by least squares (a tridiagonal system per marker). Measured
//! here, not shipped: it couples neighbouring segments, so the optimum's
//! programme over segment costs is no longer exact, and its payload is
//! estimated (the key values plus half the per-segment model's tangents).
//! Marker rigs only.

use glam::DVec3;
use mokey_core::extract::Selection;
use mokey_core::measure::measure;
use mokey_core::motion::is_present;
use mokey_core::pose::Poses;

/// The C¹ recovery's mean error (mm) through the key frames of
/// `selection`.
pub(super) fn c1_error_mm(poses: &Poses, selection: &Selection) -> f64 {
    let keys = selection.keyframes();
    let n = poses.node_count();
    let frames = poses.frame_count();
    let mut out = vec![DVec3::NAN; frames * n];
    let mut x = vec![DVec3::ZERO; n];
    // The key values: each key frame's own pose, reconstructed.
    let values: Vec<Vec<DVec3>> = keys
        .iter()
        .map(|&f| {
            poses.reconstruct_into(&poses.pose(f), &mut x);
            x.clone()
        })
        .collect();
    for node in 0..n {
        let m = fit_node(poses, &keys, &values, node);
        for (j, w) in keys.windows(2).enumerate() {
            let (a, b) = (w[0], w[1]);
            let d = (b - a) as f64;
            for t in a..=b {
                let u = (t - a) as f64 / d;
                let (u2, u3) = (u * u, u * u * u);
                let (h00, h10) = (2.0 * u3 - 3.0 * u2 + 1.0, u3 - 2.0 * u2 + u);
                let (h01, h11) = (-2.0 * u3 + 3.0 * u2, u3 - u2);
                out[t * n + node] = values[j][node] * h00
                    + m[j] * (h10 * d)
                    + values[j + 1][node] * h01
                    + m[j + 1] * (h11 * d);
            }
        }
    }
    measure(poses, &out, keys.len(), 0).mean_error_mm
}

/// One node's tangents (units per frame), one per key: the normal
/// equations over every segment's samples, a tridiagonal system, with a
/// ridge of 10⁻⁹ of the diagonal's mean toward the central difference (so
/// a key with no sample beside it is defined).
fn fit_node(poses: &Poses, keys: &[usize], values: &[Vec<DVec3>], node: usize) -> Vec<DVec3> {
    let k = keys.len();
    let (mut lower, mut diag, mut upper) = (vec![0.0; k], vec![0.0; k], vec![0.0; k]);
    let mut rhs = vec![DVec3::ZERO; k];
    for (j, w) in keys.windows(2).enumerate() {
        let (a, b) = (w[0], w[1]);
        let d = (b - a) as f64;
        let (pa, pb) = (values[j][node], values[j + 1][node]);
        for t in a + 1..b {
            let o = poses.original(t)[node];
            if !is_present(o) {
                continue;
            }
            let u = (t - a) as f64 / d;
            let (u2, u3) = (u * u, u * u * u);
            let (h00, h01) = (2.0 * u3 - 3.0 * u2 + 1.0, -2.0 * u3 + 3.0 * u2);
            let (g0, g1) = ((u3 - 2.0 * u2 + u) * d, (u3 - u2) * d);
            let r = o - pa * h00 - pb * h01;
            diag[j] += g0 * g0;
            diag[j + 1] += g1 * g1;
            upper[j] += g0 * g1;
            lower[j + 1] += g0 * g1;
            rhs[j] += r * g0;
            rhs[j + 1] += r * g1;
        }
    }
    let mean = diag.iter().sum::<f64>() / k as f64;
    let ridge = 1e-9 * mean.max(1e-12);
    for j in 0..k {
        let (p, q) = (j.saturating_sub(1), (j + 1).min(k - 1));
        let span = (keys[q] - keys[p]).max(1) as f64;
        let central = (values[q][node] - values[p][node]) / span;
        diag[j] += ridge;
        rhs[j] += central * ridge;
    }
    // Thomas' algorithm.
    for j in 1..k {
        let w = lower[j] / diag[j - 1];
        diag[j] -= w * upper[j - 1];
        let prev = rhs[j - 1];
        rhs[j] -= prev * w;
    }
    let mut m = vec![DVec3::ZERO; k];
    m[k - 1] = rhs[k - 1] / diag[k - 1];
    for j in (0..k - 1).rev() {
        m[j] = (rhs[j] - m[j + 1] * upper[j]) / diag[j];
    }
    m
}
