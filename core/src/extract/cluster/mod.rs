//! The thesis' four online clusterings (fig. 15–18), as its pseudo-code
//! reads: each frame in turn is compared with the centres, the nearest
//! within θ is joined (as an interpolated frame of the latest cluster, or
//! a reference frame of an earlier one), or a new cluster opens with the
//! frame as its key frame; the first and the last frame are key frames.
//! What each clustering does with the nearest centre is [`decide`].
//!
//! Finding the nearest centre fast is [`prune`]'s: bounds that let a frame
//! skip the centres it cannot join, to the bit what comparing with every
//! centre gives (`cluster_exhaustive`, the tests' oracle).

use glam::DQuat;

use super::params::{CentreUpdate, Params, node_weights, root_geometry};
use super::selection::{Algorithm, Centre, FrameKind, Selection};
use crate::pose::{Poses, canonical};
use crate::quat;

pub mod adaptive;
mod prune;
use prune::CentreSearch;

/// Distances closer than this (degrees) count as equal, and ties go to the
/// latest cluster.
const TIE_DEG: f64 = 1e-9;

/// A cluster while the clustering runs: its centre and what it is the
/// mean of.
struct ClusterState {
    /// Unnormalised sums (Mean) or the current centre (LearningRate).
    sums: Vec<DQuat>,
    rotations: Vec<DQuat>,
    length_sums: Vec<f64>,
    members: usize,
}

impl ClusterState {
    /// A cluster of one frame, its key frame.
    fn of_frame(poses: &Poses, f: usize) -> Self {
        let r = poses.rotations(f).to_vec();
        Self {
            sums: r.clone(),
            rotations: r,
            length_sums: poses.lengths(f).to_vec(),
            members: 1,
        }
    }
}

/// Runs one of the thesis' clusterings at a fixed θ.
///
/// # Panics
/// If `algorithm` is not a clustering.
#[must_use]
pub fn cluster(poses: &Poses, algorithm: Algorithm, params: &Params) -> Selection {
    cluster_uncapped(poses, algorithm, params, true)
}

/// [`cluster`] comparing every frame with every centre in full, with none
/// of the pruning: what the pruning must not change, for the tests.
#[cfg(any(test, feature = "testing"))]
#[must_use]
pub fn cluster_exhaustive(poses: &Poses, algorithm: Algorithm, params: &Params) -> Selection {
    cluster_uncapped(poses, algorithm, params, false)
}

fn cluster_uncapped(
    poses: &Poses,
    algorithm: Algorithm,
    params: &Params,
    prune: bool,
) -> Selection {
    let geometry = (algorithm == Algorithm::Cluster4).then(|| root_geometry(poses, params));
    cluster_with(
        poses,
        algorithm,
        params,
        geometry.as_ref(),
        usize::MAX,
        prune,
    )
    .unwrap_or_else(|_| unreachable!("no cap"))
}

/// The clustering, or, as soon as more than `cap` key frames open, an
/// estimate of the count it was heading for (the θ search needs only to
/// know that the count passed the cap, and roughly by how much).
pub(crate) fn cluster_with(
    poses: &Poses,
    algorithm: Algorithm,
    params: &Params,
    geometry: Option<&(Vec<f64>, Vec<f64>)>,
    cap: usize,
    prune: bool,
) -> Result<Selection, usize> {
    assert!(
        algorithm.is_clustering(),
        "{algorithm:?} is not a clustering"
    );
    let frames = poses.frame_count();
    let alpha = node_weights(poses, params);
    let theta = params.threshold_deg;
    let mut kinds = Vec::with_capacity(frames);
    let mut clusters: Vec<ClusterState> = Vec::new();
    let mut search = CentreSearch::new(&alpha, poses.node_count(), prune);
    for f in 0..frames {
        if f == 0 || f + 1 == frames {
            clusters.push(ClusterState::of_frame(poses, f));
            search.opened(&clusters);
            kinds.push(FrameKind::Key {
                cluster: Some(clusters.len() - 1),
            });
            continue;
        }
        search.weigh_frame(poses, f);
        let latest = clusters.len() - 1;
        // Cluster 2 only asks whether some earlier centre is nearer than
        // the latest, and only when the latest is within θ.
        let first_nearer_only = algorithm == Algorithm::Cluster2;
        let (nearest, distance) =
            search.nearest(&clusters, poses.rotations(f), theta, first_nearer_only);
        let shape = || geometry.map_or((0.0, 0.0), |(k, t)| (k[f], t[f].abs()));
        match decide(algorithm, params, nearest, distance, latest, shape) {
            Some((c, kind)) => {
                update(
                    &mut clusters[c],
                    poses.rotations(f),
                    poses.lengths(f),
                    params.centre,
                );
                search.joined(&clusters, c, latest);
                kinds.push(kind);
            }
            None => {
                search.joined_none();
                // With the last frame still to come.
                if clusters.len() + 2 > cap {
                    let pace = (clusters.len() + 2) as f64 / (f + 1) as f64;
                    return Err(((pace * frames as f64) as usize).max(cap + 1));
                }
                clusters.push(ClusterState::of_frame(poses, f));
                search.opened(&clusters);
                kinds.push(FrameKind::Key {
                    cluster: Some(clusters.len() - 1),
                });
            }
        }
    }
    Ok(selection(kinds, clusters))
}

/// The selection of a finished clustering: each cluster's centre is its
/// rotations and its members' mean lengths.
fn selection(kinds: Vec<FrameKind>, clusters: Vec<ClusterState>) -> Selection {
    let centres = clusters
        .into_iter()
        .map(|c| Centre {
            lengths: c.length_sums.iter().map(|l| l / c.members as f64).collect(),
            rotations: c.rotations,
        })
        .collect();
    Selection { kinds, centres }
}

/// What a frame becomes, given its nearest centre `j` at distance `dj`
/// (degrees; ties went to the latest) and the latest cluster: the cluster
/// it joins and how, or `None` to open a cluster (thesis fig. 15–18).
/// `shape` gives the root's curvature κ and |torsion τ| at the frame
/// (Cluster 4's term).
fn decide(
    algorithm: Algorithm,
    params: &Params,
    j: usize,
    dj: f64,
    latest: usize,
    shape: impl Fn() -> (f64, f64),
) -> Option<(usize, FrameKind)> {
    let theta = params.threshold_deg;
    match algorithm {
        // Cluster 1: join the nearest centre within θ, whichever it is;
        // time plays no part.
        Algorithm::Cluster1 => (dj < theta).then_some((j, FrameKind::Interpolated)),
        // Cluster 2: join only the latest cluster, and only when no earlier
        // centre is nearer.
        Algorithm::Cluster2 => (j == latest && dj < theta).then_some((j, FrameKind::Interpolated)),
        // Cluster 3: the latest is followed in time (interpolated); an
        // earlier centre is referred to (a reference frame).
        Algorithm::Cluster3 => (dj < theta).then_some((
            j,
            if j == latest {
                FrameKind::Interpolated
            } else {
                FrameKind::Reference { cluster: j }
            },
        )),
        // Cluster 4: as Cluster 3, but following the latest in time also
        // asks the root's path to be straight: A·κ + B·|τ| is added to the
        // distance for that.
        Algorithm::Cluster4 => {
            let (kappa, tau) = shape();
            let shaped = dj + params.curvature_weight * kappa + params.torsion_weight * tau;
            if j == latest && shaped < theta {
                Some((j, FrameKind::Interpolated))
            } else if dj < theta {
                Some((j, FrameKind::Reference { cluster: j }))
            } else {
                None
            }
        }
        _ => unreachable!("{algorithm:?} is not a clustering"),
    }
}

/// d(F1, F2) = Σ α_i · dist(q_i¹, q_i²) / Σ α_i over the bones that count,
/// in degrees (SPEC §5): `weights` holds α_i where the frame has bone i and
/// 0 elsewhere, and `total` is their sum. Partial sums only grow, so once
/// past `bound` it stops and returns +∞. One bone at a time: most far
/// centres are settled by their first bones, where a batch of angles
/// would take longer.
#[inline]
fn frame_distance(a: &[DQuat], b: &[DQuat], weights: &[f64], total: f64, bound: f64) -> f64 {
    if total <= 0.0 {
        return 0.0;
    }
    let limit = bound * total;
    let mut d = 0.0;
    for ((a, b), w) in a.iter().zip(b).zip(weights) {
        if *w > 0.0 {
            d += w * quat::distance_deg(*a, *b);
            if d >= limit {
                return f64::INFINITY;
            }
        }
    }
    d / total
}

fn update(c: &mut ClusterState, rotations: &[DQuat], lengths: &[f64], mode: CentreUpdate) {
    c.members += 1;
    // Sign-align the member with what it is added to first: q and −q are
    // one rotation, and the mean must not cancel them. In the mean that is
    // the running sum, not the centre: the centre is kept canonical
    // (w ≥ 0), so it is the sum's negation once the sum's w falls below 0
    // (rotations near half a turn).
    let aligned = |x: DQuat, to: DQuat| if x.dot(to) < 0.0 { -x } else { x };
    match mode {
        CentreUpdate::Mean => {
            for ((sum, centre), x) in c.sums.iter_mut().zip(&mut c.rotations).zip(rotations) {
                *sum += aligned(*x, *sum);
                *centre = canonical(quat::normalize_or(*sum, *centre));
            }
        }
        CentreUpdate::LearningRate(eta) => {
            for (centre, x) in c.rotations.iter_mut().zip(rotations) {
                let x = aligned(*x, *centre);
                *centre = canonical(quat::normalize_or(*centre + x * eta, *centre));
            }
        }
    }
    for (sum, l) in c.length_sums.iter_mut().zip(lengths) {
        *sum += l;
    }
}
