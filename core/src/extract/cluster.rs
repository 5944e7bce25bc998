//! The thesis' four online clusterings (fig. 15–18), with the bounds
//! that let a frame skip the centres it cannot join (to the bit what the
//! exhaustive scan gives: `cluster_exhaustive`).

use glam::DQuat;

use crate::pose::{Poses, canonical};
use crate::quat;

use super::params::{CentreUpdate, Params, node_weights, root_geometry};
use super::selection::{Algorithm, Centre, FrameKind, Selection};

/// Distances closer than this (degrees) count as equal, and ties go to the
/// latest cluster.
const TIE_DEG: f64 = 1e-9;

struct ClusterState {
    /// Unnormalised sums (Mean) or the current centre (LearningRate).
    sums: Vec<DQuat>,
    rotations: Vec<DQuat>,
    length_sums: Vec<f64>,
    members: usize,
}

/// The nearest centre found so far for a frame, and the bar another must
/// pass to replace it.
struct Nearest {
    centre: usize,
    distance: f64,
    bar: f64,
}

impl Nearest {
    /// Where a distance's partial sum can stop: past the bar (with
    /// pruning; the exhaustive search sums every bone).
    fn limit(&self, prune: bool) -> f64 {
        if prune {
            self.bar - TIE_DEG
        } else {
            f64::INFINITY
        }
    }

    /// Takes centre `k` at distance `d` if it is nearer by more than
    /// rounding (identical poses averaged into a centre differ in the last
    /// bits, and must still tie); whether it did.
    fn offer(&mut self, k: usize, d: f64) -> bool {
        let nearer = d < self.bar - TIE_DEG;
        if nearer {
            self.centre = k;
            self.distance = d;
            self.bar = d;
        }
        nearer
    }
}

/// Each centre's sum Σ α_i s(P_i, c_i) of chords to the pivot, and the
/// same sums in value order, so that the centres whose sum lies within
/// bar·Σα of a frame's (the only ones the sum bound leaves) are found by
/// two binary searches instead of a test per centre: at small θ, with
/// hundreds of centres, that test was the θ search's hot loop. Sums are
/// written through [`PivotSums::set`] or [`PivotSums::all_mut`]; the order
/// catches up when it is next searched.
#[derive(Default)]
struct PivotSums {
    sums: Vec<f64>,
    /// (sum, centre) for each centre placed, by value, then centre.
    order: Vec<(f64, usize)>,
    /// The value each centre was placed in `order` with.
    placed: Vec<Option<f64>>,
    /// Centres set since they were placed.
    moved: Vec<usize>,
    /// Every sum rewritten: `order` is built afresh.
    all_moved: bool,
}

impl PivotSums {
    fn resize(&mut self, k: usize) {
        self.sums.resize(k, 0.0);
        self.placed.resize(k, None);
        self.moved.extend(k.saturating_sub(1)..k);
    }

    fn get(&self, k: usize) -> f64 {
        self.sums[k]
    }

    fn set(&mut self, k: usize, sum: f64) {
        self.sums[k] = sum;
        self.moved.push(k);
    }

    fn all_mut(&mut self) -> std::slice::IterMut<'_, f64> {
        self.all_moved = true;
        self.sums.iter_mut()
    }

    fn key(e: &(f64, usize), sum: f64, k: usize) -> std::cmp::Ordering {
        e.0.total_cmp(&sum).then(e.1.cmp(&k))
    }

    /// `order` brought up to date: a few moved centres each taken out and
    /// put back, else sorted afresh.
    fn sync(&mut self) {
        if self.all_moved || self.moved.len() > 32 {
            self.order.clear();
            self.order.extend(self.sums.iter().copied().zip(0..));
            self.order.sort_unstable_by(|a, b| Self::key(a, b.0, b.1));
            for (p, s) in self.placed.iter_mut().zip(&self.sums) {
                *p = Some(*s);
            }
        } else {
            for &k in &self.moved {
                if let Some(old) = self.placed[k] {
                    let at = self.order.partition_point(|e| Self::key(e, old, k).is_lt());
                    debug_assert_eq!(self.order[at].1, k);
                    self.order.remove(at);
                }
                let sum = self.sums[k];
                let at = self.order.partition_point(|e| Self::key(e, sum, k).is_lt());
                self.order.insert(at, (sum, k));
                self.placed[k] = Some(sum);
            }
        }
        self.moved.clear();
        self.all_moved = false;
    }

    /// Into `out` (in no order), every centre whose sum s may have
    /// |a − s| < limit, and a few more: the window is widened far past
    /// rounding, and the caller tests each again. False, with nothing
    /// found, where a value is not finite (the caller then takes all).
    fn within(&mut self, a: f64, limit: f64, out: &mut Vec<usize>) -> bool {
        self.sync();
        let finite = |e: Option<&(f64, usize)>| e.is_none_or(|e| e.0.is_finite());
        let ok = a.is_finite()
            && limit.is_finite()
            && finite(self.order.first())
            && finite(self.order.last());
        if !ok {
            return false;
        }
        let widen = 1e-12 * (a.abs() + limit);
        let (low, high) = (a - limit - widen, a + limit + widen);
        let from = self.order.partition_point(|e| e.0 <= low);
        let to = self.order.partition_point(|e| e.0 < high);
        out.extend(self.order[from..to.max(from)].iter().map(|e| e.1));
        true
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
    let n = poses.node_count();
    let alpha = node_weights(poses, params);
    let theta = params.threshold_deg;
    let mut kinds = Vec::with_capacity(frames);
    let mut clusters: Vec<ClusterState> = Vec::new();
    // Triangle-inequality pruning, bone by bone. Each bone's chord
    // s(a, b) = (4·180/π)·min(|a − b|, |a + b|)/2 (`quat::chord_deg`) is a
    // metric (on rotations, q and −q being one) and never exceeds the
    // bone's angle, so for a fixed pivot pose P and any centre c,
    // dist(x_i, c_i) ≥ s(x_i, c_i) ≥ |s(x_i, P_i) − s(P_i, c_i)|, and
    // d(x, c) ≥ Σ α_i |s(x_i, P_i) − s(P_i, c_i)| / Σ α_i over the bones x
    // has: n subtractions instead of n angles, and far tighter than the
    // inequality on d itself, which only bounds it by |Σ …|. The chord
    // costs a square root where the angle also takes a series or an
    // arcsine, and below 29° it is within 1 % of the angle, so it prunes
    // nearly as well (2·asin(y)/y ≤ π/2 past that).
    // `to_pivot` holds s(P_i, c_i), n per centre.
    let per_bone = |a: &[DQuat], b: &[DQuat], out: &mut [f64]| {
        for (i, o) in out.iter_mut().enumerate() {
            *o = if alpha[i] > 0.0 {
                quat::chord_deg(a[i], b[i])
            } else {
                0.0
            };
        }
    };
    // Any fixed pose serves as the pivot; one near the current pose prunes
    // best. It moves to a newly opened cluster every 8√K openings (64 at
    // least), so keeping dist(P, c) costs O(K^1.5) distances in all, not
    // O(K²). Moving it every √K, as first, pruned a little better but spent
    // more on the refreshes: the θ search at 5 % on 10 000-frame takes took
    // 4–12 % longer (`docs/benchmarks.md`).
    let mut pivot: Vec<DQuat> = Vec::new();
    let mut to_pivot: Vec<f64> = Vec::new();
    let mut since_pivot = usize::MAX;
    // Σ α_i dist(P_i, c_i) per centre over the bones the frame has (in
    // `weights` below): the inequality on d itself, one subtraction, tried
    // first (`PivotSums` finds the centres it leaves).
    // A centre's row of `to_pivot` and its sum, computed afresh.
    let refresh = |pivot: &[DQuat], centre: &[DQuat], row: &mut [f64], weights: &[f64]| {
        per_bone(pivot, centre, row);
        dot(row, weights)
    };
    let mut pivot_sums = PivotSums::default();
    // An earlier centre that frames keep joining (as reference frames, in
    // a repeated motion) moves with each, and its row of `to_pivot` would
    // be refreshed each time (n angles). Instead the refresh waits: while
    // the next frame joins it again (it is most often that frame's nearest)
    // the centre is compared first, before any other, and left out of the
    // scan; once a frame does not, the row is refreshed before the next
    // search. One centre at most. A run of frames joining one centre
    // refreshes its row once, not once a frame:
    // Cluster 4 at 3° on 10 478 frames of a repeated walk took 17–19 %
    // less time (`docs/benchmarks.md`).
    let mut deferred: Option<usize> = None;
    let mut just_joined: Option<usize> = None;
    let mut open = |clusters: &mut Vec<ClusterState>,
                    pivot: &mut Vec<DQuat>,
                    to_pivot: &mut Vec<f64>,
                    pivot_sums: &mut PivotSums,
                    weights: &[f64],
                    f: usize| {
        let r = poses.rotations(f).to_vec();
        clusters.push(ClusterState {
            sums: r.clone(),
            rotations: r.clone(),
            length_sums: poses.lengths(f).to_vec(),
            members: 1,
        });
        let k = clusters.len();
        to_pivot.resize(k * n, 0.0);
        pivot_sums.resize(k);
        let rows = if since_pivot >= 64usize.max(8 * k.isqrt()) {
            *pivot = r;
            since_pivot = 0;
            0..k
        } else {
            // The previous latest moved while it was the latest (the
            // search never prunes the latest): refreshed now.
            since_pivot += 1;
            k.saturating_sub(2)..k
        };
        for c in rows {
            let row = &mut to_pivot[c * n..(c + 1) * n];
            pivot_sums.set(c, refresh(pivot, &clusters[c].rotations, row, weights));
        }
        k - 1
    };
    // Per frame: the weights of the bones it has (α_i where it has bone i,
    // 0 elsewhere; all of α for the first frame), and its chords to the
    // pivot.
    let mut weights = alpha.clone();
    let mut total: f64 = weights.iter().sum();
    let mut to_p = vec![0.0; n];
    let mut changed: Vec<(usize, f64)> = Vec::new();
    let mut since_summed = 0usize;
    let mut candidates: Vec<usize> = Vec::new();
    for f in 0..frames {
        if f == 0 || f + 1 == frames {
            let c = open(
                &mut clusters,
                &mut pivot,
                &mut to_pivot,
                &mut pivot_sums,
                &weights,
                f,
            );
            kinds.push(FrameKind::Key { cluster: Some(c) });
            continue;
        }
        let rotations = poses.rotations(f);
        let valid = poses.valid(f);
        // The frame's weights, and the centres' sums over them, change
        // only where the bones present change.
        if f == 1 || valid != poses.valid(f - 1) {
            changed.clear();
            for (i, ((w, a), v)) in weights.iter_mut().zip(&alpha).zip(valid).enumerate() {
                let new = if *v { *a } else { 0.0 };
                if new != *w {
                    changed.push((i, new - *w));
                    *w = new;
                }
            }
            if !changed.is_empty() {
                total = weights.iter().sum();
                // Most often a bone or two come or go: each centre's sum
                // moves by their terms alone (K·2 products, not K·n),
                // summed afresh every 256 times so rounding cannot pile
                // up (it stays far below the bounds' margin, TIE_DEG).
                let rows = to_pivot.chunks_exact(n.max(1));
                if 4 * changed.len() <= n && since_summed < 256 {
                    since_summed += 1;
                    for (sum, row) in pivot_sums.all_mut().zip(rows) {
                        for &(i, change) in &changed {
                            *sum += change * row[i];
                        }
                    }
                } else {
                    since_summed = 0;
                    for (sum, row) in pivot_sums.all_mut().zip(rows) {
                        *sum = dot(row, &weights);
                    }
                }
            }
        }
        let distance = |c: &ClusterState, bound: f64| {
            frame_distance(rotations, &c.rotations, &weights, total, bound)
        };
        let latest = clusters.len() - 1;
        // Cluster 2 only asks whether some earlier centre is nearer than the
        // latest, and only when the latest is within θ: the first one found
        // settles it.
        let first_nearer_only = algorithm == Algorithm::Cluster2;
        // The earlier centre the last frame joined is most often this
        // frame's nearest too: compared first, its distance lowers the bar
        // that prunes the others. With pruning, and but for Cluster 2 (whose
        // search hangs on the latest's distance), it is summed even before
        // the latest, whose sum may then stop once it is past it: where the
        // latest is farther than it by 2·TIE_DEG, the first is taken either
        // way and the latest's exact distance is never used.
        let first = just_joined.filter(|&k| k < latest);
        let early = first
            .filter(|_| prune && !first_nearer_only)
            .map(|k| distance(&clusters[k], theta));
        // Beyond θ (or past the first centre) its exact value does not
        // matter (+∞ then).
        let latest_limit = early.map_or(theta, |d| d.min(theta)) + 2.0 * TIE_DEG;
        let d_latest = distance(&clusters[latest], latest_limit);
        // The nearest centre; ties go to the latest. Only a centre nearer
        // than θ can change what the frame becomes (with none, every
        // clustering opens a cluster), so the search looks below
        // min(d_latest, θ): partial sums stop, and the triangle inequality
        // skips a centre, as soon as that bar is passed.
        let mut near = Nearest {
            centre: latest,
            distance: d_latest,
            bar: d_latest.min(theta + TIE_DEG),
        };
        let skip_search = (first_nearer_only && d_latest >= theta) || latest == 0;
        let first = first.filter(|_| !skip_search);
        if let Some(k) = first {
            // Summed to θ rather than to the bar, it is the same where it
            // is below the bar, and not taken either way where it is not.
            let d = early.unwrap_or_else(|| distance(&clusters[k], near.limit(prune)));
            near.offer(k, d);
        }
        let mut to_p_sum = 0.0;
        if !skip_search {
            for i in 0..n {
                to_p[i] = if weights[i] > 0.0 {
                    quat::chord_deg(rotations[i], pivot[i])
                } else {
                    0.0
                };
            }
            to_p_sum = dot(&to_p, &weights);
            // A centre frames stopped joining: its row afresh.
            if let Some(k) = deferred.filter(|&k| just_joined != Some(k)) {
                let row = &mut to_pivot[k * n..(k + 1) * n];
                pivot_sums.set(k, refresh(&pivot, &clusters[k].rotations, row, &weights));
                deferred = None;
            }
        }
        // The centres to compare, in order: those whose sum bound leaves
        // them below the bar so far (found by value, `PivotSums`), else
        // all; the first centre is done.
        let searched = if skip_search { 0 } else { latest };
        let bounded = prune && total > 0.0;
        candidates.clear();
        if !(bounded && pivot_sums.within(to_p_sum, near.bar * total, &mut candidates)) {
            candidates.clear();
            candidates.extend(0..searched);
        }
        candidates.retain(|&k| k < searched && first != Some(k));
        candidates.sort_unstable();
        for &k in &candidates {
            // A centre whose bound reaches the bar cannot be accepted (that
            // needs d < bar − TIE_DEG); the margin covers rounding.
            if bounded {
                if (to_p_sum - pivot_sums.get(k)).abs() >= near.bar * total {
                    continue;
                }
                let row = &to_pivot[k * n..(k + 1) * n];
                if bound_reaches(&weights, &to_p, row, near.bar * total) {
                    continue;
                }
            }
            if near.offer(k, distance(&clusters[k], near.limit(prune))) && first_nearer_only {
                break;
            }
        }
        let (j, dj) = (near.centre, near.distance);
        let join = match algorithm {
            Algorithm::Cluster1 => (dj < theta).then_some((j, FrameKind::Interpolated)),
            Algorithm::Cluster2 => {
                (j == latest && dj < theta).then_some((j, FrameKind::Interpolated))
            }
            Algorithm::Cluster3 => (dj < theta).then_some({
                (
                    j,
                    if j == latest {
                        FrameKind::Interpolated
                    } else {
                        FrameKind::Reference { cluster: j }
                    },
                )
            }),
            Algorithm::Cluster4 => {
                let (kappa, tau) = geometry.map_or((0.0, 0.0), |(k, t)| (k[f], t[f].abs()));
                let shaped = dj + params.curvature_weight * kappa + params.torsion_weight * tau;
                if j == latest && shaped < theta {
                    Some((j, FrameKind::Interpolated))
                } else if dj < theta {
                    Some((j, FrameKind::Reference { cluster: j }))
                } else {
                    None
                }
            }
            _ => unreachable!("checked above"),
        };
        match join {
            Some((c, kind)) => {
                update(&mut clusters[c], rotations, poses.lengths(f), params.centre);
                // The latest centre's distance to the pivot is refreshed
                // when it stops being the latest (the search never prunes
                // the latest); another's once frames stop joining it.
                if c == latest {
                    just_joined = None;
                } else {
                    just_joined = Some(c);
                    // Without pruning nothing is deferred, ever.
                    let fresh = if prune {
                        deferred.replace(c).filter(|&k| k != c)
                    } else {
                        Some(c)
                    };
                    if let Some(k) = fresh {
                        let row = &mut to_pivot[k * n..(k + 1) * n];
                        pivot_sums.set(k, refresh(&pivot, &clusters[k].rotations, row, &weights));
                    }
                }
                kinds.push(kind);
            }
            None => {
                just_joined = None;
                // With the last frame still to come.
                if clusters.len() + 2 > cap {
                    let pace = (clusters.len() + 2) as f64 / (f + 1) as f64;
                    return Err(((pace * frames as f64) as usize).max(cap + 1));
                }
                let c = open(
                    &mut clusters,
                    &mut pivot,
                    &mut to_pivot,
                    &mut pivot_sums,
                    &weights,
                    f,
                );
                kinds.push(FrameKind::Key { cluster: Some(c) });
            }
        }
    }
    let centres = clusters
        .into_iter()
        .map(|c| Centre {
            lengths: c.length_sums.iter().map(|l| l / c.members as f64).collect(),
            rotations: c.rotations,
        })
        .collect();
    Ok(Selection { kinds, centres })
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

/// Σ a_i b_i, in four interleaved sums (one running sum would wait on each
/// addition in turn).
#[inline]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut sums = [0.0f64; 4];
    let (a4, a_rest) = a.as_chunks::<4>();
    let (b4, b_rest) = b.as_chunks::<4>();
    for (a, b) in a4.iter().zip(b4) {
        for l in 0..4 {
            sums[l] += a[l] * b[l];
        }
    }
    let mut total = (sums[0] + sums[1]) + (sums[2] + sums[3]);
    for (a, b) in a_rest.iter().zip(b_rest) {
        total += a * b;
    }
    total
}

/// Whether Σ w_i |a_i − b_i| reaches `limit`: summed eight terms at a
/// time in four independent sums (a single running sum waits on each
/// addition in turn), stopping once the partial sum is there.
#[inline]
fn bound_reaches(w: &[f64], a: &[f64], b: &[f64], limit: f64) -> bool {
    let mut sums = [0.0f64; 4];
    let (w8, w_rest) = w.as_chunks::<8>();
    let (a8, a_rest) = a.as_chunks::<8>();
    let (b8, b_rest) = b.as_chunks::<8>();
    for ((w, a), b) in w8.iter().zip(a8).zip(b8) {
        for l in 0..8 {
            sums[l % 4] += w[l] * (a[l] - b[l]).abs();
        }
        if (sums[0] + sums[1]) + (sums[2] + sums[3]) >= limit {
            return true;
        }
    }
    let mut rest = (sums[0] + sums[1]) + (sums[2] + sums[3]);
    for ((w, a), b) in w_rest.iter().zip(a_rest).zip(b_rest) {
        rest += w * (a - b).abs();
    }
    rest >= limit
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
