//! The thesis' C-means for an offline target count (§7.1.2): the
//! sequential (Hartigan-style) variant its steps a–g give, on the pose
//! vectors. A frame's vector is its bones' swing quaternions (sign-aligned
//! to w ≥ 0, each scaled by the square root of its bone's weight α, so that
//! squared distances weigh bones as the clusterings do); the root's
//! position plays no part, as in the clusterings' distance.
//!
//! - a. The initial partition: the frames cut into C runs of equal length
//!   in time (deterministic; a pose sequence's neighbours are alike, so
//!   it starts near a good partition).
//! - b–e. Each frame y in turn, in cluster Γᵢ of Nᵢ > 1 members: ρᵢ =
//!   Nᵢ/(Nᵢ − 1)·‖y − mᵢ‖² and ρⱼ = Nⱼ/(Nⱼ + 1)·‖y − mⱼ‖² for j ≠ i (the
//!   thesis prints mᵢ in ρⱼ, a slip: moving y to Γⱼ changes Jₑ by
//!   ρⱼ − ρᵢ); y moves to the Γₖ of least ρₖ when ρₖ < ρᵢ.
//! - f. The two means are updated.
//! - g. It stops when N frames in a row move nowhere (or after
//!   [`MAX_PASSES`] passes).
//!
//! Each cluster's key frame is its member nearest its mean; the first and
//! the last frames are key frames too, so C = the count − 2 (at least 1).

use crate::pose::{Poses, canonical};

use super::params::{Params, node_weights};
use super::selection::Selection;

/// The most passes over the frames.
pub const MAX_PASSES: usize = 100;

/// The frames' pose vectors, frame-major, `dim` values each.
fn vectors(poses: &Poses, params: &Params) -> (Vec<f64>, usize) {
    let alpha = node_weights(poses, params);
    let dim = 4 * poses.node_count();
    let mut out = Vec::with_capacity(poses.frame_count() * dim);
    for f in 0..poses.frame_count() {
        for (q, a) in poses.rotations(f).iter().zip(&alpha) {
            let q = canonical(*q);
            let s = a.max(0.0).sqrt();
            out.extend([q.x * s, q.y * s, q.z * s, q.w * s]);
        }
    }
    (out, dim)
}

fn squared(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

/// The cluster of each frame after the sequential C-means with `c`
/// clusters, and the passes it took.
#[must_use]
pub fn cmeans_partition(poses: &Poses, params: &Params, c: usize) -> (Vec<usize>, usize) {
    let (y, dim) = vectors(poses, params);
    partition(&y, dim, poses.frame_count(), c)
}

/// [`cmeans_partition`] on the frames' vectors `y`, `dim` values each.
fn partition(y: &[f64], dim: usize, frames: usize, c: usize) -> (Vec<usize>, usize) {
    let c = c.clamp(1, frames.max(1));
    let mut of: Vec<usize> = (0..frames).map(|f| f * c / frames.max(1)).collect();
    let mut count = vec![0usize; c];
    let mut sums = vec![0.0; c * dim];
    for (f, &k) in of.iter().enumerate() {
        count[k] += 1;
        for (s, v) in sums[k * dim..(k + 1) * dim]
            .iter_mut()
            .zip(&y[f * dim..(f + 1) * dim])
        {
            *s += v;
        }
    }
    let mut means: Vec<f64> = (0..c * dim)
        .map(|i| sums[i] / count[i / dim].max(1) as f64)
        .collect();
    let (mut still, mut passes, mut f) = (0, 0, 0);
    while still < frames && passes < MAX_PASSES && frames > 0 {
        let i = of[f];
        let yf = &y[f * dim..(f + 1) * dim];
        let mut moved = false;
        if count[i] > 1 {
            let n = |k: usize| count[k] as f64;
            let rho_i = n(i) / (n(i) - 1.0) * squared(yf, &means[i * dim..(i + 1) * dim]);
            let best = (0..c)
                .filter(|&j| j != i)
                .map(|j| {
                    (
                        n(j) / (n(j) + 1.0) * squared(yf, &means[j * dim..(j + 1) * dim]),
                        j,
                    )
                })
                .min_by(|a, b| a.0.total_cmp(&b.0));
            if let Some((rho_k, k)) = best
                && rho_k < rho_i
            {
                // m_i loses y, m_k gains it.
                let (ni, nk) = (n(i), n(k));
                for d in 0..dim {
                    means[i * dim + d] = (means[i * dim + d] * ni - yf[d]) / (ni - 1.0);
                    means[k * dim + d] = (means[k * dim + d] * nk + yf[d]) / (nk + 1.0);
                }
                count[i] -= 1;
                count[k] += 1;
                of[f] = k;
                moved = true;
            }
        }
        still = if moved { 0 } else { still + 1 };
        f += 1;
        if f == frames {
            f = 0;
            passes += 1;
        }
    }
    (of, passes)
}

/// C-means at `count` key frames: each cluster's member nearest its mean,
/// with the first and the last frames.
#[must_use]
pub fn cmeans(poses: &Poses, params: &Params, count: usize) -> Selection {
    let frames = poses.frame_count();
    if frames <= 2 {
        let keys: Vec<usize> = (0..frames).collect();
        return Selection::from_keyframes(frames, &keys);
    }
    let (y, dim) = vectors(poses, params);
    let (of, _) = partition(&y, dim, frames, count.saturating_sub(2).max(1));
    let c = of.iter().max().map_or(0, |m| m + 1);
    let mut means = vec![0.0; c * dim];
    let mut members = vec![0usize; c];
    for (f, &k) in of.iter().enumerate() {
        members[k] += 1;
        for (m, v) in means[k * dim..(k + 1) * dim]
            .iter_mut()
            .zip(&y[f * dim..(f + 1) * dim])
        {
            *m += v;
        }
    }
    for (k, chunk) in means.chunks_exact_mut(dim.max(1)).enumerate() {
        for m in chunk {
            *m /= members[k].max(1) as f64;
        }
    }
    let mut nearest = vec![(f64::INFINITY, usize::MAX); c];
    for (f, &k) in of.iter().enumerate() {
        let d = squared(&y[f * dim..(f + 1) * dim], &means[k * dim..(k + 1) * dim]);
        if d < nearest[k].0 {
            nearest[k] = (d, f);
        }
    }
    let mut keys: Vec<usize> = nearest
        .into_iter()
        .filter(|(_, f)| *f != usize::MAX)
        .map(|(_, f)| f)
        .chain([0, frames - 1])
        .collect();
    keys.sort_unstable();
    keys.dedup();
    Selection::from_keyframes(frames, &keys)
}
