//! Key-frame extraction (thesis §7.1, SPEC §7): the thesis' four online
//! clusterings, the θ search for a target count, and the baselines —
//! uniform sampling, curve simplification and the optimum.
//!
//! Frame 0 and the last frame are always key frames. Every algorithm
//! labels each frame a key frame (it opened a cluster), a reference frame
//! (it belongs to an earlier cluster, stored as cluster id + root position)
//! or an interpolated frame.

use glam::{DQuat, DVec3};

use crate::geometry::{self, Guards};
use crate::measure::frame_error_mm;
use crate::pose::{Pose, Poses, canonical};
use crate::quat;
use crate::recover::{Anchor, Recovery, Segment};

/// The extraction algorithms.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Algorithm {
    /// Conventional online dynamic clustering (thesis fig. 15).
    Cluster1,
    /// Temporal: join only the latest cluster (fig. 16).
    Cluster2,
    /// Temporal with memory: earlier clusters give reference frames (fig. 17).
    Cluster3,
    /// With the root's curvature and torsion (fig. 18).
    Cluster4,
    /// Evenly spaced key frames.
    Uniform,
    /// Largest-error insertion (Lim & Thalmann 2001).
    Simplify,
    /// The selection of a given count with the least total error.
    Optimal,
    /// The product's default: the optimum on a coarser grid of frames,
    /// then every key frame moved by an exact banded optimum, coarse to
    /// fine ([`SegmentCosts::near_optimal`]); on the experiment motions at
    /// 2–10 % within 1.0 % of the optimum's error with linear recovery and
    /// 1.8 % with slerp, from a table a fraction of the optimum's cost.
    NearOptimal,
    /// Single pass on the recovery error: a segment grows while every
    /// frame in it recovers within a tolerance ([`crate::window::window`]).
    Window,
}

impl Algorithm {
    pub const ALL: [Self; 9] = [
        Self::Cluster1,
        Self::Cluster2,
        Self::Cluster3,
        Self::Cluster4,
        Self::Uniform,
        Self::Simplify,
        Self::Optimal,
        Self::NearOptimal,
        Self::Window,
    ];

    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Cluster1 => "cluster1",
            Self::Cluster2 => "cluster2",
            Self::Cluster3 => "cluster3",
            Self::Cluster4 => "cluster4",
            Self::Uniform => "uniform",
            Self::Simplify => "simplify",
            Self::Optimal => "optimal",
            Self::NearOptimal => "near-optimal",
            Self::Window => "window",
        }
    }

    #[must_use]
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|a| a.as_str() == name)
    }

    /// Whether it is one of the thesis' clusterings (driven by θ).
    #[must_use]
    pub fn is_clustering(self) -> bool {
        matches!(
            self,
            Self::Cluster1 | Self::Cluster2 | Self::Cluster3 | Self::Cluster4
        )
    }
}

/// What a frame became.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FrameKind {
    /// Stored in full; opened cluster `cluster` (clusterings) or was chosen.
    Key { cluster: Option<usize> },
    /// Stored as its cluster's id and its own root position.
    Reference { cluster: usize },
    /// Recovered by interpolation.
    Interpolated,
}

/// A cluster centre: per node, the normalised mean rotation and the mean
/// length of its members.
#[derive(Clone, Debug, PartialEq)]
pub struct Centre {
    pub rotations: Vec<DQuat>,
    pub lengths: Vec<f64>,
}

/// The result of an extraction.
#[derive(Clone, Debug, PartialEq)]
pub struct Selection {
    pub kinds: Vec<FrameKind>,
    pub centres: Vec<Centre>,
}

impl Selection {
    #[must_use]
    pub fn keyframes(&self) -> Vec<usize> {
        (0..self.kinds.len())
            .filter(|&f| matches!(self.kinds[f], FrameKind::Key { .. }))
            .collect()
    }

    #[must_use]
    pub fn keyframe_count(&self) -> usize {
        self.kinds
            .iter()
            .filter(|k| matches!(k, FrameKind::Key { .. }))
            .count()
    }

    #[must_use]
    pub fn reference_count(&self) -> usize {
        self.kinds
            .iter()
            .filter(|k| matches!(k, FrameKind::Reference { .. }))
            .count()
    }

    /// A selection of plain key frames (the baselines).
    #[must_use]
    pub fn from_keyframes(frames: usize, keys: &[usize]) -> Self {
        let mut kinds = vec![FrameKind::Interpolated; frames];
        for &k in keys {
            kinds[k] = FrameKind::Key { cluster: None };
        }
        Self {
            kinds,
            centres: Vec::new(),
        }
    }

    /// The anchors recovery passes through: key frames with their own pose,
    /// reference frames with their centre's pose at their own root.
    #[must_use]
    pub fn anchors(&self, poses: &Poses) -> Vec<Anchor> {
        let mut out = Vec::new();
        for (f, kind) in self.kinds.iter().enumerate() {
            match kind {
                FrameKind::Key { .. } => out.push(Anchor {
                    frame: f,
                    pose: poses.pose(f),
                }),
                FrameKind::Reference { cluster } => {
                    let c = &self.centres[*cluster];
                    out.push(Anchor {
                        frame: f,
                        pose: Pose {
                            root: poses.root_path()[f],
                            rotations: c.rotations.clone(),
                            lengths: c.lengths.clone(),
                        },
                    });
                }
                FrameKind::Interpolated => {}
            }
        }
        out
    }
}

/// How the centre follows its members (SPEC §5).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CentreUpdate {
    /// The normalised mean of the members' (sign-aligned) rotations.
    Mean,
    /// The pseudo-code literally: μ ← normalise(μ + η·x).
    LearningRate(f64),
}

/// The knobs of the clusterings.
#[derive(Clone, Debug, PartialEq)]
pub struct Params {
    /// θ, degrees (a weighted mean angle).
    pub threshold_deg: f64,
    /// A, weight of the root's curvature (1/m) in Cluster 4.
    pub curvature_weight: f64,
    /// B, weight of |torsion| (1/m) in Cluster 4.
    pub torsion_weight: f64,
    pub centre: CentreUpdate,
    /// Weight per tree level (index 0 = depth 1); missing levels weigh 1.
    pub level_weights: Vec<f64>,
    /// Zero-lag low-pass cutoff (Hz) of the root path before differencing;
    /// `None` differences the raw path.
    pub smoothing_hz: Option<f64>,
    pub guards: Guards,
}

impl Default for Params {
    fn default() -> Self {
        Self {
            threshold_deg: 10.0,
            curvature_weight: 5.0,
            torsion_weight: 3.0,
            centre: CentreUpdate::Mean,
            level_weights: Vec::new(),
            smoothing_hz: Some(2.0),
            guards: Guards::default(),
        }
    }
}

/// The root path's curvature and torsion (1/m), per frame, after the
/// optional low-pass.
///
/// Where the low-pass filters, the first and last frames' values are 0: the
/// filter's odd reflection makes each end of the path an inflection
/// (r″ → 0), where κ drops and τ = (r′ × r″)·r‴ / |r′ × r″|² swells
/// (−7 552 1/m on walk_free_01's last frame, beside ±40 inside). Both ends
/// are key frames in every algorithm, so no selection reads them; the
/// app's κ and τ plot does.
#[must_use]
pub fn root_geometry(poses: &Poses, params: &Params) -> (Vec<f64>, Vec<f64>) {
    let scale = poses.metres_per_unit();
    let path: Vec<DVec3> = poses.root_path().iter().map(|p| *p * scale).collect();
    let filtered = params
        .smoothing_hz
        .is_some_and(|hz| geometry::lowpass_filters(path.len(), poses.rate_hz(), hz));
    let path = match params.smoothing_hz {
        Some(hz) if filtered => geometry::lowpass_zero_lag(&path, poses.rate_hz(), hz),
        _ => path,
    };
    let (mut kappa, mut tau) =
        geometry::curvature_torsion(&path, 1.0 / poses.rate_hz(), params.guards);
    if filtered {
        for end in [0, path.len().saturating_sub(1)] {
            if let (Some(k), Some(t)) = (kappa.get_mut(end), tau.get_mut(end)) {
                (*k, *t) = (0.0, 0.0);
            }
        }
    }
    (kappa, tau)
}

/// Per-node weights α, from the level weights. Marker mode: node i's
/// rotation is the bone from its parent, at level depth(i) (the root has
/// none: 0). Skeletal mode: joint i's rotation turns the bones of level
/// depth(i) + 1 below it (the root's turns the whole body), and a joint
/// with no children turns nothing (0).
fn node_weights(poses: &Poses, params: &Params) -> Vec<f64> {
    let s = poses.skeleton();
    let local = poses.rig().local;
    let mut has_children = vec![false; s.len()];
    for i in 0..s.len() {
        if let Some(p) = s.parent(i) {
            has_children[p] = true;
        }
    }
    let level = |l: usize| params.level_weights.get(l).copied().unwrap_or(1.0).max(0.0);
    (0..s.len())
        .map(|i| match (local, s.depth(i)) {
            (true, d) if has_children[i] => level(d),
            (true, _) | (false, 0) => 0.0,
            (false, d) => level(d - 1),
        })
        .collect()
}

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
#[doc(hidden)]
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

/// `count` key frames evenly spaced, first and last included.
#[must_use]
pub fn uniform(frames: usize, count: usize) -> Selection {
    Selection::from_keyframes(frames, &uniform_frames(frames, count))
}

fn uniform_frames(frames: usize, count: usize) -> Vec<usize> {
    if frames == 0 {
        return Vec::new();
    }
    let count = count.clamp(2.min(frames), frames);
    if count == 1 {
        return vec![0];
    }
    let mut keys: Vec<usize> = (0..count)
        .map(|k| ((k as f64) * (frames - 1) as f64 / (count - 1) as f64).round() as usize)
        .collect();
    keys.dedup();
    keys
}

/// Per-frame errors (mm) of the frames strictly between key frames `a` and
/// `b` when only those two are anchors; `None` entries where the file has no
/// marker. Calls `each(frame, error)`.
fn segment_errors(
    poses: &Poses,
    a: usize,
    b: usize,
    mode: Recovery,
    scratch: &mut Vec<DVec3>,
    mut each: impl FnMut(usize, f64),
) {
    if b <= a + 1 {
        return;
    }
    let anchors = [
        Anchor {
            frame: a,
            pose: poses.pose(a),
        },
        Anchor {
            frame: b,
            pose: poses.pose(b),
        },
    ];
    let mut seg = Segment::new(poses.rig(), &anchors[0], &anchors[1], mode);
    scratch.resize(poses.node_count(), DVec3::ZERO);
    for t in a + 1..b {
        seg.frame_into(t, scratch);
        if let Some(e) = frame_error_mm(poses, t, scratch) {
            each(t, e);
        }
    }
}

/// Curve simplification (Lim & Thalmann 2001): from the first and last
/// frames, insert the frame of largest recovery error until `count` key
/// frames, or until no frame's error exceeds `tolerance_mm`.
#[must_use]
pub fn simplify(
    poses: &Poses,
    mode: Recovery,
    count: Option<usize>,
    tolerance_mm: Option<f64>,
) -> Selection {
    let frames = poses.frame_count();
    if frames <= 2 {
        return Selection::from_keyframes(frames, &(0..frames).collect::<Vec<_>>());
    }
    let target = count.unwrap_or(frames).clamp(2, frames);
    let mut keys = vec![0, frames - 1];
    let mut scratch = Vec::new();
    // Each segment's worst frame: (error, frame, a, b), in a max-heap.
    let worst = |a: usize, b: usize, scratch: &mut Vec<DVec3>| {
        let mut best: Option<(f64, usize)> = None;
        segment_errors(poses, a, b, mode, scratch, |t, e| {
            if best.is_none_or(|(be, _)| e > be) {
                best = Some((e, t));
            }
        });
        // A segment with no frame to add (or none with markers): pick its
        // middle frame at zero error, so counts are still met.
        best.or_else(|| (b > a + 1).then_some((0.0, (a + b) / 2)))
    };
    let mut heap = std::collections::BinaryHeap::new();
    if let Some((e, t)) = worst(0, frames - 1, &mut scratch) {
        heap.push(Entry {
            error: e,
            frame: t,
            a: 0,
            b: frames - 1,
        });
    }
    while keys.len() < target {
        let Some(top) = heap.pop() else { break };
        if tolerance_mm.is_some_and(|tol| top.error <= tol) {
            break;
        }
        keys.push(top.frame);
        for (a, b) in [(top.a, top.frame), (top.frame, top.b)] {
            if let Some((e, t)) = worst(a, b, &mut scratch) {
                heap.push(Entry {
                    error: e,
                    frame: t,
                    a,
                    b,
                });
            }
        }
    }
    keys.sort_unstable();
    Selection::from_keyframes(frames, &keys)
}

#[derive(Debug, PartialEq)]
struct Entry {
    error: f64,
    frame: usize,
    a: usize,
    b: usize,
}

impl Eq for Entry {}

impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Entry {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        // Largest error first; earlier frame first among equals.
        self.error
            .total_cmp(&other.error)
            .then_with(|| other.frame.cmp(&self.frame))
    }
}

/// Exact segment costs: the total recovery error (mm) of the frames
/// strictly between two key frames, for either recovery. Linear recovery
/// is summed straight from every frame's reconstructed positions and the
/// file's samples, with no per-segment set-up; slerp recovers through the
/// tree ([`Segment`]).
#[derive(Clone, Debug)]
struct Evaluator {
    mode: Recovery,
    /// Linear: every frame's anchor positions, reconstructed once.
    anchor: Vec<DVec3>,
    /// Linear: the file's samples, packed per frame with their marker.
    present: Vec<(u32, DVec3)>,
    starts: Vec<usize>,
}

impl Evaluator {
    fn new(poses: &Poses, mode: Recovery) -> Self {
        let frames = poses.frame_count();
        let (mut anchor, mut present, mut starts) = (Vec::new(), Vec::new(), Vec::new());
        if mode == Recovery::Linear {
            anchor = poses.reconstruct_all();
            starts.reserve(frames + 1);
            for f in 0..frames {
                starts.push(present.len());
                for (m, o) in poses.original(f).iter().enumerate() {
                    if crate::motion::is_present(*o) {
                        present.push((m as u32, *o));
                    }
                }
            }
            starts.push(present.len());
        }
        Self {
            mode,
            anchor,
            present,
            starts,
        }
    }

    /// The total error of the frames strictly between `a` and `b`.
    fn cost(&self, poses: &Poses, a: usize, b: usize, scratch: &mut Vec<DVec3>) -> f64 {
        if b <= a + 1 {
            return 0.0;
        }
        match self.mode {
            Recovery::Linear => self.linear_cost(poses, a, b, scratch),
            Recovery::Slerp => {
                let mut total = 0.0;
                segment_errors(poses, a, b, self.mode, scratch, |_, e| total += e);
                total
            }
        }
    }

    fn linear_cost(&self, poses: &Poses, a: usize, b: usize, delta: &mut Vec<DVec3>) -> f64 {
        let n = poses.node_count();
        let mm = poses.mm_per_unit();
        let xa = &self.anchor[a * n..(a + 1) * n];
        let xb = &self.anchor[b * n..(b + 1) * n];
        delta.clear();
        delta.extend(xb.iter().zip(xa).map(|(b, a)| *b - *a));
        let mut total = 0.0;
        let inv = 1.0 / (b - a) as f64;
        for t in a + 1..b {
            let samples = &self.present[self.starts[t]..self.starts[t + 1]];
            if samples.is_empty() {
                continue;
            }
            let u = (t - a) as f64 * inv;
            let mut sum = 0.0;
            for &(m, o) in samples {
                let m = m as usize;
                sum += (o - (xa[m] + u * delta[m])).length();
            }
            total += sum / samples.len() as f64 * mm;
        }
        total
    }
}

/// The cost of every segment up to a length bound, between frames of a
/// grid: every `stride`-th frame and the last. `cost(a, b)` is the total
/// recovery error (mm) of the frames strictly between key frames a and b
/// (every frame, not only the grid's). It does not depend on the count, so
/// one table serves every count (and the app's slider). With stride 1 the
/// grid is every frame and [`Self::optimal`] is the optimum.
#[derive(Clone, Debug)]
pub struct SegmentCosts {
    frames: usize,
    bound: usize,
    stride: usize,
    /// Grid steps per row: segments span at most `steps` grid points.
    steps: usize,
    /// Row i holds the segments from grid point i to i + 1..=i + steps at
    /// index j − 1; +∞ past the end.
    costs: Vec<f64>,
    eval: Evaluator,
}

/// Grid points for `frames` frames at `stride`: 0, stride, 2·stride, …
/// and the last frame.
fn grid_len(frames: usize, stride: usize) -> usize {
    if frames <= 1 {
        frames
    } else {
        (frames - 1).div_ceil(stride) + 1
    }
}

impl SegmentCosts {
    /// Computes the table over every frame; `bound` is clamped to
    /// `frames − 1`.
    #[must_use]
    pub fn new(poses: &Poses, mode: Recovery, bound: usize) -> Self {
        Self::with_stride(poses, mode, bound, 1)
    }

    /// Computes the table over every `stride`-th frame.
    #[must_use]
    pub fn with_stride(poses: &Poses, mode: Recovery, bound: usize, stride: usize) -> Self {
        let mut builder = CostsBuilder::with_stride(poses, mode, bound, stride);
        builder.advance(poses, usize::MAX);
        builder
            .finish()
            .unwrap_or_else(|| unreachable!("every row was computed"))
    }

    /// The longest segment (frames) the table holds.
    #[must_use]
    pub fn bound(&self) -> usize {
        self.bound
    }

    /// The grid's spacing (1: every frame).
    #[must_use]
    pub fn stride(&self) -> usize {
        self.stride
    }

    /// The table's cost of the segment between frames `a` and `b`, when
    /// both are on its grid and the segment within its bound.
    #[must_use]
    pub fn segment_cost(&self, a: usize, b: usize) -> Option<f64> {
        let last = self.frames.checked_sub(1)?;
        let index = |f: usize| {
            if f == last {
                Some(grid_len(self.frames, self.stride) - 1)
            } else {
                f.is_multiple_of(self.stride).then_some(f / self.stride)
            }
        };
        let (i, j) = (index(a)?, index(b)?);
        (j > i && j - i <= self.steps && b - a <= self.bound).then(|| self.cost(i, j))
    }

    fn grid(&self, i: usize) -> usize {
        (i * self.stride).min(self.frames.saturating_sub(1))
    }

    #[inline]
    fn cost(&self, i: usize, j: usize) -> f64 {
        let k = j - i;
        if k == 0 || k > self.steps {
            f64::INFINITY
        } else {
            self.costs[i * self.steps + k - 1]
        }
    }

    /// The `count` key frames (first and last included) on the grid with
    /// the least total error, by dynamic programming; segments are at most
    /// [`default_bound`] for the count long (the table must hold them).
    /// With stride 1 this is the optimum. Returns the key frames and their
    /// total error (mm); fewer key frames than asked when the grid has
    /// fewer points.
    #[must_use]
    pub fn optimal(&self, count: usize) -> (Vec<usize>, f64) {
        // Segments as long as the count's own bound, whatever the table
        // holds: the answer does not depend on which table served it.
        self.optimal_within(count, default_bound(self.frames, count))
    }

    /// [`Self::optimal`] with segments up to `longest` frames (at most the
    /// table's bound).
    #[must_use]
    pub fn optimal_within(&self, count: usize, longest: usize) -> (Vec<usize>, f64) {
        let n = grid_len(self.frames, self.stride);
        if n <= 2 {
            return ((0..n).map(|i| self.grid(i)).collect(), 0.0);
        }
        let count = count.clamp(2, n);
        let limit = (longest / self.stride).clamp(1, self.steps);
        // best[j][b]: least error with j + 1 key frames, the last at b.
        let mut prev = vec![f64::INFINITY; n];
        prev[0] = 0.0;
        let mut choice: Vec<Vec<u32>> = Vec::with_capacity(count);
        for _ in 1..count {
            let mut next = vec![f64::INFINITY; n];
            let mut from = vec![u32::MAX; n];
            for b in 1..n {
                let lo = b.saturating_sub(limit);
                for (a, &base) in prev.iter().enumerate().take(b).skip(lo) {
                    let v = base + finite_cost(self.cost(a, b));
                    if v < next[b] {
                        next[b] = v;
                        from[b] = a as u32;
                    }
                }
            }
            choice.push(from);
            prev = next;
        }
        // Fewer keys than asked may be all the bound allows; walk back from
        // the last frame.
        let total = prev[n - 1];
        let mut keys = vec![n - 1];
        let mut at = n - 1;
        for from in choice.iter().rev() {
            let a = from[at];
            if a == u32::MAX {
                break;
            }
            at = a as usize;
            keys.push(at);
        }
        if at != 0 {
            keys.push(0); // Unreachable with finite costs; kept whole anyway.
        }
        keys.reverse();
        keys.dedup();
        (keys.into_iter().map(|i| self.grid(i)).collect(), total)
    }

    /// The default for `count` key frames: the grid's optimum, then every
    /// key frame free to step half a grid step either way or stay, all at
    /// once, by dynamic programming over those choices with exact costs
    /// (`banded`), until no key frame moves; then a quarter step, and so
    /// on down to one frame. With stride 1 it is
    /// [`Self::optimal`]. Returns the key frames and their total error
    /// (mm).
    #[must_use]
    pub fn near_optimal(&self, poses: &Poses, count: usize) -> (Vec<usize>, f64) {
        let (mut keys, total) = self.optimal(count);
        let count = count.clamp(2.min(self.frames), self.frames);
        if self.stride == 1 && keys.len() >= count {
            return (keys, total);
        }
        // A grid with fewer points than the count: split the longest
        // segments at their middle first.
        while keys.len() < count {
            let Some(i) = (1..keys.len())
                .filter(|&i| keys[i] > keys[i - 1] + 1)
                .max_by_key(|&i| (keys[i] - keys[i - 1], std::cmp::Reverse(i)))
            else {
                break;
            };
            keys.insert(i, usize::midpoint(keys[i - 1], keys[i]));
        }
        // Coarse to fine: at each level every key frame may step `step`
        // frames either way or stay, all at once; the step halves down to
        // one frame, and each level repeats until nothing moves.
        let mut memo = Memo {
            eval: &self.eval,
            poses,
            known: std::collections::HashMap::new(),
            scratch: Vec::new(),
        };
        let mut total = f64::INFINITY;
        let mut step = self.stride;
        loop {
            step = step.div_ceil(2).max(1);
            for _ in 0..NEAR_PASSES {
                let (moved, t) = banded(&mut memo, &keys, step);
                total = t;
                if moved == keys {
                    break;
                }
                keys = moved;
            }
            if step == 1 {
                break;
            }
        }
        (keys, total)
    }
}

/// Exact segment costs, each computed once per [`SegmentCosts::near_optimal`]
/// call (the banded passes ask for the same segments again).
struct Memo<'a> {
    eval: &'a Evaluator,
    poses: &'a Poses,
    known: std::collections::HashMap<(usize, usize), f64>,
    scratch: Vec<DVec3>,
}

impl Memo<'_> {
    fn cost(&mut self, a: usize, b: usize) -> f64 {
        if let Some(&c) = self.known.get(&(a, b)) {
            return c;
        }
        let c = finite_cost(self.eval.cost(self.poses, a, b, &mut self.scratch));
        self.known.insert((a, b), c);
        c
    }
}

/// A segment's cost for the programmes: an overflowing or undefined one
/// (coordinates near f64's limits) becomes a huge finite penalty, so that
/// a path always exists and sums of them stay finite.
fn finite_cost(c: f64) -> f64 {
    if c.is_finite() { c } else { f64::MAX / 1e12 }
}

/// The most banded passes [`SegmentCosts::near_optimal`] makes at one
/// step.
const NEAR_PASSES: usize = 6;

/// One pass of the banded optimum: each key frame but the first and the
/// last may move `step` frames either way or stay (keeping the order); the
/// set with the least total error over those choices, by dynamic
/// programming with exact segment costs. The current set is one of the
/// candidates, so the error never rises. Returns the keys and their total
/// error (mm).
fn banded(memo: &mut Memo<'_>, keys: &[usize], step: usize) -> (Vec<usize>, f64) {
    let frames = memo.poses.frame_count();
    let k = keys.len();
    if k <= 2 || frames <= 2 {
        let total = keys.windows(2).map(|w| memo.cost(w[0], w[1])).sum();
        return (keys.to_vec(), total);
    }
    // Each layer's candidates: the key frame, and a step either way.
    let layers: Vec<Vec<usize>> = (0..k)
        .map(|i| {
            let at = keys[i];
            if i == 0 || i == k - 1 {
                vec![at]
            } else {
                let mut w = Vec::with_capacity(3);
                if at > step {
                    w.push(at - step);
                }
                w.push(at);
                if at + step < frames - 1 {
                    w.push(at + step);
                }
                w
            }
        })
        .collect();
    // dp[p]: least error to reach candidate p of layer i; from[i][p]: the
    // candidate of layer i − 1 it came from.
    let mut prev: Vec<(usize, f64)> = vec![(keys[0], 0.0)];
    let mut from: Vec<Vec<u32>> = Vec::with_capacity(k);
    for layer in &layers[1..] {
        let mut next = Vec::new();
        let mut back = Vec::new();
        for &p in layer {
            let mut best = (f64::INFINITY, u32::MAX);
            for (qi, &(q, base)) in prev.iter().enumerate() {
                if q >= p || !base.is_finite() {
                    continue;
                }
                let v = base + memo.cost(q, p);
                if v < best.0 {
                    best = (v, qi as u32);
                }
            }
            next.push((p, best.0));
            back.push(best.1);
        }
        from.push(back);
        prev = next;
    }
    let (mut at, total) = (0, prev[0].1);
    let mut out = vec![prev[0].0];
    for i in (1..k).rev() {
        let q = from[i - 1][at];
        if q == u32::MAX {
            // Cannot happen: the current set is always feasible.
            return (keys.to_vec(), f64::INFINITY);
        }
        at = q as usize;
        out.push(layers[i - 1][at]);
    }
    out.reverse();
    (out, total)
}

/// The segment-cost table computed a few rows at a time, so that a UI
/// can show progress and stay responsive (the browser has no threads):
/// row i holds the costs of every segment starting at grid point i.
#[derive(Clone, Debug)]
pub struct CostsBuilder {
    frames: usize,
    bound: usize,
    stride: usize,
    steps: usize,
    next: usize,
    costs: Vec<f64>,
    eval: Evaluator,
}

impl CostsBuilder {
    /// Ready to compute the table over every frame for `poses` (the same
    /// poses must be passed to [`Self::advance`]); `bound` is clamped to
    /// `frames − 1`.
    #[must_use]
    pub fn new(poses: &Poses, mode: Recovery, bound: usize) -> Self {
        Self::with_stride(poses, mode, bound, 1)
    }

    /// Ready to compute the table over every `stride`-th frame (and the
    /// last).
    #[must_use]
    pub fn with_stride(poses: &Poses, mode: Recovery, bound: usize, stride: usize) -> Self {
        let frames = poses.frame_count();
        let stride = stride.max(1);
        let bound = bound.clamp(1, frames.saturating_sub(1).max(1));
        let steps = (bound / stride).max(1);
        let rows = grid_len(frames, stride);
        Self {
            frames,
            bound,
            stride,
            steps,
            next: 0,
            costs: vec![f64::INFINITY; rows * steps],
            eval: Evaluator::new(poses, mode),
        }
    }

    fn rows(&self) -> usize {
        grid_len(self.frames, self.stride)
    }

    /// The share of the work done, 0–1 (by segment-frames, not rows: the
    /// last rows are short).
    #[must_use]
    pub fn progress(&self) -> f64 {
        // Row i evaluates about m²/2 grid steps of frames, m = min(steps,
        // rows − 1 − i): `full` rows of steps²/2, then a tail of m³/6.
        let b = self.steps as f64;
        let rows = self.rows();
        let full = rows.saturating_sub(1 + self.steps) as f64;
        let work_before = |row: usize| -> f64 {
            let row = row as f64;
            if row <= full {
                row * b * b / 2.0
            } else {
                let m = (rows as f64 - 1.0 - row).max(0.0);
                full * b * b / 2.0 + (b.powi(3) - m.powi(3)) / 6.0
            }
        };
        let total = work_before(rows).max(1.0);
        (work_before(self.next) / total).clamp(0.0, 1.0)
    }

    #[must_use]
    pub fn is_done(&self) -> bool {
        self.next >= self.rows()
    }

    /// The longest segment the table will hold.
    #[must_use]
    pub fn bound(&self) -> usize {
        self.bound
    }

    /// The grid's spacing.
    #[must_use]
    pub fn stride(&self) -> usize {
        self.stride
    }

    /// Computes up to `rows` more rows; returns whether the table is done.
    pub fn advance(&mut self, poses: &Poses, rows: usize) -> bool {
        let total_rows = self.rows();
        let end = self.next.saturating_add(rows).min(total_rows);
        let mut scratch = Vec::new();
        let last = self.frames.saturating_sub(1);
        for i in self.next..end {
            let a = (i * self.stride).min(last);
            for j in 1..=self.steps {
                if i + j >= total_rows {
                    break;
                }
                let b = ((i + j) * self.stride).min(last);
                self.costs[i * self.steps + j - 1] = self.eval.cost(poses, a, b, &mut scratch);
            }
        }
        self.next = end;
        self.is_done()
    }

    /// The table, once every row is computed (`None` before: check
    /// [`Self::is_done`]).
    #[must_use]
    pub fn finish(self) -> Option<SegmentCosts> {
        if !self.is_done() {
            return None;
        }
        Some(SegmentCosts {
            frames: self.frames,
            bound: self.bound,
            stride: self.stride,
            steps: self.steps,
            costs: self.costs,
            eval: self.eval,
        })
    }
}

/// The default segment bound for the optimum at `count` key frames: four
/// times the mean spacing, at least 64 frames (see docs/decisions.md; the
/// tests compare it with no bound on every fixture).
#[must_use]
pub fn default_bound(frames: usize, count: usize) -> usize {
    let spacing = frames.div_ceil(count.max(2) - 1);
    (4 * spacing).max(64).min(frames.saturating_sub(1).max(1))
}

/// The lowest rate whose count the near-optimum's table serves without a
/// rebuild: every count at or above it shares one table.
pub const NEAR_FLOOR_RATE: f64 = 0.02;

/// Segment-frame-node evaluations the near-optimum's table may cost, per
/// recovery (linear about 3 ns each natively here, slerp about 16 ns):
/// about a second either way.
const NEAR_BUDGET_LINEAR: f64 = 2.5e8;
const NEAR_BUDGET_SLERP: f64 = 5.0e7;

/// The table the near-optimum uses at `count` key frames on `frames`
/// frames of `nodes` nodes, as (bound, stride): the optimum's bound for
/// the count, or for [`NEAR_FLOOR_RATE`] when that is longer (so one
/// table serves every rate above it), and the finest grid whose table
/// fits the budget.
#[must_use]
pub fn near_table(frames: usize, nodes: usize, mode: Recovery, count: usize) -> (usize, usize) {
    let floor = ((NEAR_FLOOR_RATE * frames as f64).round() as usize).max(2);
    let bound = default_bound(frames, count.min(floor));
    let budget = match mode {
        Recovery::Linear => NEAR_BUDGET_LINEAR,
        Recovery::Slerp => NEAR_BUDGET_SLERP,
    };
    let cost = |stride: usize| {
        let steps = (bound / stride).max(1) as f64;
        // Rows × Σ_j (j · stride) frames × nodes.
        grid_len(frames, stride) as f64 * steps * (steps + 1.0) / 2.0 * stride as f64 * nodes as f64
    };
    let mut stride = 1;
    while stride < bound && cost(stride) > budget {
        stride += 1;
    }
    (bound, stride)
}

/// The optimum for `count` key frames under `mode`.
#[must_use]
pub fn optimal(poses: &Poses, mode: Recovery, count: usize) -> Selection {
    let frames = poses.frame_count();
    let table = SegmentCosts::new(poses, mode, default_bound(frames, count));
    let (keys, _) = table.optimal(count);
    Selection::from_keyframes(frames, &keys)
}

/// The near-optimum for `count` key frames under `mode` (the product's
/// default; [`SegmentCosts::near_optimal`]).
#[must_use]
pub fn near_optimal(poses: &Poses, mode: Recovery, count: usize) -> Selection {
    let frames = poses.frame_count();
    let (bound, stride) = near_table(frames, poses.node_count(), mode, count);
    let table = SegmentCosts::with_stride(poses, mode, bound, stride);
    let (keys, _) = table.near_optimal(poses, count);
    Selection::from_keyframes(frames, &keys)
}
