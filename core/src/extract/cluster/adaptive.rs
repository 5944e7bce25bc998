//! The thesis' threshold adjustment toward a target key-frame count
//! (§7.1.2), on Cluster 1, exactly as its two algorithms are written: θ
//! starts "very small" ([`START_DEG`]), is adjusted before each frame is
//! decided from the frame's key-frame index x (its distance to the nearest
//! centre, the quantity Cluster 1 compares with θ), and grows or shrinks
//! by half its value (the thesis' experiments). The random draws come
//! from a seeded generator, so a run repeats.
//!
//! - Algorithm 1: x far above θ (x > [`FAR`]·θ): a key frame, and θ grows;
//!   x above θ: a key frame with probability p = (target − key frames so
//!   far) / (frames − frames so far); else no key frame, and θ shrinks.
//! - Algorithm 2: a key frame with probability p = 1 / (1 + e^−(x − θ))
//!   (x and θ in degrees); then with s the key frames so far, θ shrinks
//!   when s < target / frames × frames so far, and grows when s > target.
//!
//! A frame that is no key frame joins its nearest centre, as in Cluster 1.
//! The first and last frames are key frames. The thesis found both
//! "basically infeasible"; the experiments measure how close they land.

use rand_core::{Rng as _, SeedableRng as _};
use rand_xorshift::XorShiftRng;

use super::super::params::{Adapt, AdaptScheme, Params, node_weights};
use super::super::selection::{FrameKind, Selection};
use super::prune::CentreSearch;
use super::{ClusterState, selection, update};
use crate::pose::Poses;

/// Algorithm 1's "far above θ" (≫): this many times θ.
pub const FAR: f64 = 2.0;
/// The θ both start from (degrees): "a very small value".
pub const START_DEG: f64 = 0.1;
/// θ grows and shrinks by this share of itself.
const STEP: f64 = 0.5;

/// An adaptive run: the selection and θ after each frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Adapted {
    pub selection: Selection,
    pub thetas: Vec<f64>,
}

/// Cluster 1 with θ adjusted toward `target` key frames in one pass.
#[must_use]
pub fn cluster_adaptive(poses: &Poses, params: &Params, adapt: Adapt, target: usize) -> Adapted {
    let frames = poses.frame_count();
    let alpha = node_weights(poses, params);
    let mut rng = XorShiftRng::seed_from_u64(adapt.seed);
    let mut draw = move || (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
    let mut theta = START_DEG;
    let mut thetas = Vec::with_capacity(frames);
    let mut kinds = Vec::with_capacity(frames);
    let mut clusters: Vec<ClusterState> = Vec::new();
    let mut search = CentreSearch::new(&alpha, poses.node_count(), true);
    let target_f = target as f64;
    for f in 0..frames {
        let mut open = f == 0 || f + 1 == frames;
        let mut nearest = 0;
        if !open {
            search.weigh_frame(poses, f);
            let (j, x) = search.nearest(&clusters, poses.rotations(f), f64::INFINITY, false);
            nearest = j;
            let keys = clusters.len() as f64;
            open = match adapt.scheme {
                AdaptScheme::One => {
                    if x > FAR * theta {
                        theta += STEP * theta;
                        true
                    } else if x > theta {
                        let p = (target_f - keys) / (frames - f) as f64;
                        draw() < p
                    } else {
                        theta -= STEP * theta;
                        false
                    }
                }
                AdaptScheme::Two => {
                    let p = 1.0 / (1.0 + (-(x - theta)).exp());
                    let open = draw() < p;
                    let s = keys + f64::from(u8::from(open));
                    if s < target_f / frames as f64 * (f + 1) as f64 {
                        theta -= STEP * theta;
                    } else if s > target_f {
                        theta += STEP * theta;
                    }
                    open
                }
            };
        }
        if open {
            clusters.push(ClusterState::of_frame(poses, f));
            search.opened(&clusters);
            kinds.push(FrameKind::Key {
                cluster: Some(clusters.len() - 1),
            });
        } else {
            update(
                &mut clusters[nearest],
                poses.rotations(f),
                poses.lengths(f),
                params.centre,
            );
            let latest = clusters.len() - 1;
            search.joined(&clusters, nearest, latest);
            kinds.push(FrameKind::Interpolated);
        }
        thetas.push(theta);
    }
    Adapted {
        selection: selection(kinds, clusters),
        thetas,
    }
}
