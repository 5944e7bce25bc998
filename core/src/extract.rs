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
    /// Single pass on the recovery error: a segment grows while every
    /// frame in it recovers within a tolerance ([`crate::refine::window`]).
    Window,
}

impl Algorithm {
    pub const ALL: [Self; 8] = [
        Self::Cluster1,
        Self::Cluster2,
        Self::Cluster3,
        Self::Cluster4,
        Self::Uniform,
        Self::Simplify,
        Self::Optimal,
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
#[must_use]
pub fn root_geometry(poses: &Poses, params: &Params) -> (Vec<f64>, Vec<f64>) {
    let scale = poses.metres_per_unit();
    let path: Vec<DVec3> = poses.root_path().iter().map(|p| *p * scale).collect();
    let path = match params.smoothing_hz {
        Some(hz) => geometry::lowpass_zero_lag(&path, poses.rate_hz(), hz),
        None => path,
    };
    geometry::curvature_torsion(&path, 1.0 / poses.rate_hz(), params.guards)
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

/// Runs one of the thesis' clusterings at a fixed θ.
///
/// # Panics
/// If `algorithm` is not a clustering.
#[must_use]
pub fn cluster(poses: &Poses, algorithm: Algorithm, params: &Params) -> Selection {
    let geometry = (algorithm == Algorithm::Cluster4).then(|| root_geometry(poses, params));
    cluster_with(poses, algorithm, params, geometry.as_ref(), usize::MAX)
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
    // Triangle-inequality pruning (d is a weighted mean of metrics, so a
    // metric when every bone counts): the pose that opened the latest
    // cluster is a fixed pivot P, and d(x, c) ≥ |d(x, P) − d(P, c)|, with
    // d(P, c) kept for every centre c.
    let full_total: f64 = alpha.iter().sum();
    let full =
        |a: &[DQuat], b: &[DQuat]| frame_distance(a, b, &alpha, None, full_total, f64::INFINITY);
    // Any fixed pose serves as the pivot; one near the current pose prunes
    // best. It moves to a newly opened cluster every √K openings, so keeping
    // d(P, c) costs O(K^1.5) distances in all, not O(K²).
    let mut pivot: Vec<DQuat> = Vec::new();
    let mut to_pivot: Vec<f64> = Vec::new();
    let mut since_pivot = usize::MAX;
    let mut open = |clusters: &mut Vec<ClusterState>,
                    pivot: &mut Vec<DQuat>,
                    to_pivot: &mut Vec<f64>,
                    f: usize| {
        let r = poses.rotations(f).to_vec();
        clusters.push(ClusterState {
            sums: r.clone(),
            rotations: r.clone(),
            length_sums: poses.lengths(f).to_vec(),
            members: 1,
        });
        let k = clusters.len();
        if since_pivot >= 8usize.max(k.isqrt()) {
            *pivot = r;
            to_pivot.clear();
            to_pivot.extend(clusters.iter().map(|c| full(pivot, &c.rotations)));
            since_pivot = 0;
        } else {
            if k >= 2 {
                to_pivot[k - 2] = full(pivot, &clusters[k - 2].rotations);
            }
            to_pivot.push(full(pivot, &clusters[k - 1].rotations));
            since_pivot += 1;
        }
        k - 1
    };
    for f in 0..frames {
        if f == 0 || f + 1 == frames {
            let c = open(&mut clusters, &mut pivot, &mut to_pivot, f);
            kinds.push(FrameKind::Key { cluster: Some(c) });
            continue;
        }
        let rotations = poses.rotations(f);
        let valid = poses.valid(f);
        // Weights over the bones this frame really has.
        let total: f64 = (0..n).filter(|&i| valid[i]).map(|i| alpha[i]).sum();
        let distance = |c: &ClusterState, bound: f64| {
            frame_distance(rotations, &c.rotations, &alpha, Some(valid), total, bound)
        };
        let latest = clusters.len() - 1;
        // Beyond θ its exact value does not matter (+∞ then).
        let d_latest = distance(&clusters[latest], theta + 2.0 * TIE_DEG);
        // The nearest centre; ties go to the latest. Only a centre nearer
        // than θ can change what the frame becomes (with none, every
        // clustering opens a cluster), so the search looks below
        // min(d_latest, θ): partial sums stop, and the triangle inequality
        // skips a centre, as soon as that bar is passed.
        let (mut j, mut dj) = (latest, d_latest);
        let mut bar = d_latest.min(theta + TIE_DEG);
        let all_valid = (total - full_total).abs() <= 1e-12 * full_total.max(1.0);
        let to_p = if all_valid {
            full(rotations, &pivot)
        } else {
            0.0
        };
        // Cluster 2 only asks whether some earlier centre is nearer than the
        // latest, and only when the latest is within θ: the first one found
        // settles it.
        let first_nearer_only = algorithm == Algorithm::Cluster2;
        let skip_search = first_nearer_only && d_latest >= theta;
        for (k, c) in clusters
            .iter()
            .enumerate()
            .take(if skip_search { 0 } else { latest })
        {
            if all_valid && (to_p - to_pivot[k]).abs() >= bar - TIE_DEG {
                continue;
            }
            let d = distance(c, bar - TIE_DEG);
            // Nearer by more than rounding: identical poses averaged into a
            // centre differ in the last bits, and must still tie.
            if d < bar - TIE_DEG {
                j = k;
                dj = d;
                bar = d;
                if first_nearer_only {
                    break;
                }
            }
        }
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
                // the latest).
                if c != latest {
                    to_pivot[c] = full(&pivot, &clusters[c].rotations);
                }
                kinds.push(kind);
            }
            None => {
                // With the last frame still to come.
                if clusters.len() + 2 > cap {
                    let pace = (clusters.len() + 2) as f64 / (f + 1) as f64;
                    return Err(((pace * frames as f64) as usize).max(cap + 1));
                }
                let c = open(&mut clusters, &mut pivot, &mut to_pivot, f);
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

/// d(F1, F2) = Σ α_i · dist(q_i¹, q_i²) / Σ α_i over the bones that count
/// (`valid`, or all), in degrees (SPEC §5); `total` is that Σ α_i. Partial
/// sums only grow, so once past `bound` it stops and returns +∞.
#[inline]
fn frame_distance(
    a: &[DQuat],
    b: &[DQuat],
    alpha: &[f64],
    valid: Option<&[bool]>,
    total: f64,
    bound: f64,
) -> f64 {
    if total <= 0.0 {
        return 0.0;
    }
    let limit = bound * total;
    let mut d = 0.0;
    for i in 0..a.len() {
        if alpha[i] > 0.0 && valid.is_none_or(|v| v[i]) {
            d += alpha[i] * quat::distance_deg(a[i], b[i]);
            if d >= limit {
                return f64::INFINITY;
            }
        }
    }
    d / total
}

fn update(c: &mut ClusterState, rotations: &[DQuat], lengths: &[f64], mode: CentreUpdate) {
    c.members += 1;
    for i in 0..rotations.len() {
        // Sign-align the member with the current centre first: q and −q are
        // one rotation, and the mean must not cancel them.
        let x = if rotations[i].dot(c.rotations[i]) < 0.0 {
            -rotations[i]
        } else {
            rotations[i]
        };
        match mode {
            CentreUpdate::Mean => {
                c.sums[i] += x;
                c.rotations[i] = canonical(quat::normalize_or(c.sums[i], c.rotations[i]));
            }
            CentreUpdate::LearningRate(eta) => {
                c.rotations[i] =
                    canonical(quat::normalize_or(c.rotations[i] + x * eta, c.rotations[i]));
            }
        }
        c.length_sums[i] += lengths[i];
    }
}

/// θ for a target number of key frames (thesis future work 1; its
/// adaptive schemes failed). Returns θ and the selection whose count is
/// nearest the target.
///
/// The count falls as θ grows for Cluster 1, 3 and 4 (Cluster 2 can open
/// more clusters at a larger θ), and ln(count) is close to linear in ln θ,
/// so the search brackets the target in ln θ and steps by safeguarded
/// interpolation (Illinois), a handful of clusterings in all. A run whose
/// count passes the best so far is cut short: it is no candidate, and all
/// the search needs from it is that θ was too small. Where the count is
/// not monotone and no θ hit the target within one frame, a geometric grid
/// over 0.01°–180° looks for other crossings.
#[must_use]
pub fn cluster_to_count(
    poses: &Poses,
    algorithm: Algorithm,
    params: &Params,
    target: usize,
) -> (f64, Selection) {
    cluster_to_count_from(poses, algorithm, params, target, None)
}

/// [`cluster_to_count`] starting from a θ near the answer (the last one
/// found, when a slider moves): the bracket grows from `hint` by factors
/// of 1.5, which saves the first steps from 180°.
#[must_use]
pub fn cluster_to_count_from(
    poses: &Poses,
    algorithm: Algorithm,
    params: &Params,
    target: usize,
    hint: Option<f64>,
) -> (f64, Selection) {
    crate::search::CountSearch::threshold(poses, algorithm, params, target, hint).finish(poses)
}

/// The opening window ([`crate::refine::window`]) at the tolerance whose
/// count is nearest `target`, found as θ is for the clusterings. Returns
/// the tolerance (mm) and the selection.
#[must_use]
pub fn window_to_count(poses: &Poses, mode: Recovery, target: usize) -> (f64, Selection) {
    crate::search::CountSearch::tolerance(poses, mode, target).finish(poses)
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

/// The cost of every segment up to a length bound: `cost(a, a + k)` for
/// k in 1..=bound is the total recovery error (mm) of the frames strictly
/// between key frames a and a + k. It does not depend on the count, so one
/// table serves every count (and the app's slider).
#[derive(Clone, Debug)]
pub struct SegmentCosts {
    frames: usize,
    bound: usize,
    /// Row a holds k = 1..=bound at index k − 1; +∞ past the end.
    costs: Vec<f64>,
}

impl SegmentCosts {
    /// Computes the table; `bound` is clamped to `frames − 1`.
    #[must_use]
    pub fn new(poses: &Poses, mode: Recovery, bound: usize) -> Self {
        let mut builder = CostsBuilder::new(poses, mode, bound);
        builder.advance(poses, usize::MAX);
        builder
            .finish()
            .unwrap_or_else(|| unreachable!("every row was computed"))
    }

    #[must_use]
    pub fn bound(&self) -> usize {
        self.bound
    }

    #[inline]
    fn cost(&self, a: usize, b: usize) -> f64 {
        let k = b - a;
        if k == 0 || k > self.bound {
            f64::INFINITY
        } else {
            self.costs[a * self.bound + k - 1]
        }
    }

    /// The `count` key frames (first and last included) with the least total
    /// error, by dynamic programming; segments are at most `bound` long.
    /// Returns the key frames and their total error (mm).
    #[must_use]
    pub fn optimal(&self, count: usize) -> (Vec<usize>, f64) {
        let n = self.frames;
        if n <= 2 {
            return ((0..n).collect(), 0.0);
        }
        let count = count.clamp(2, n);
        // best[j][b]: least error with j + 1 key frames, the last at b.
        let mut prev = vec![f64::INFINITY; n];
        prev[0] = 0.0;
        let mut choice: Vec<Vec<u32>> = Vec::with_capacity(count);
        for _ in 1..count {
            let mut next = vec![f64::INFINITY; n];
            let mut from = vec![u32::MAX; n];
            for b in 1..n {
                let lo = b.saturating_sub(self.bound);
                for (a, &base) in prev.iter().enumerate().take(b).skip(lo) {
                    if !base.is_finite() {
                        continue;
                    }
                    let v = base + self.cost(a, b);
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
        keys.reverse();
        keys.dedup();
        (keys, total)
    }
}

/// The segment-cost table computed a few rows at a time, so that a UI
/// can show progress and stay responsive (the browser has no threads):
/// row a holds the costs of every segment starting at frame a.
#[derive(Clone, Debug)]
pub struct CostsBuilder {
    mode: Recovery,
    frames: usize,
    bound: usize,
    next: usize,
    costs: Vec<f64>,
    /// Linear: every frame's anchor positions, reconstructed once.
    anchor: Vec<DVec3>,
    /// Linear: the file's samples, packed per frame with their marker.
    present: Vec<(u32, DVec3)>,
    starts: Vec<usize>,
}

impl CostsBuilder {
    /// Ready to compute the table for `poses` (the same poses must be
    /// passed to [`Self::advance`]); `bound` is clamped to `frames − 1`.
    #[must_use]
    pub fn new(poses: &Poses, mode: Recovery, bound: usize) -> Self {
        let frames = poses.frame_count();
        let n = poses.node_count();
        let bound = bound.clamp(1, frames.saturating_sub(1).max(1));
        let (mut anchor, mut present, mut starts) = (Vec::new(), Vec::new(), Vec::new());
        if mode == Recovery::Linear {
            // The error of frame t between key frames a and b is summed
            // straight from these, with no per-segment set-up.
            anchor = vec![DVec3::ZERO; frames * n];
            for f in 0..frames {
                poses.reconstruct_into(&poses.pose(f), &mut anchor[f * n..(f + 1) * n]);
            }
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
            frames,
            bound,
            next: 0,
            costs: vec![f64::INFINITY; frames * bound],
            anchor,
            present,
            starts,
        }
    }

    /// The share of the work done, 0–1 (by segment-frames, not rows: the
    /// last rows are short).
    #[must_use]
    pub fn progress(&self) -> f64 {
        // Row a evaluates about m²/2 frames, m = min(bound, frames − 1 − a):
        // `full` rows of bound²/2, then a tail of m³/6.
        let b = self.bound as f64;
        let full = self.frames.saturating_sub(1 + self.bound) as f64;
        let work_before = |row: usize| -> f64 {
            let row = row as f64;
            if row <= full {
                row * b * b / 2.0
            } else {
                let m = (self.frames as f64 - 1.0 - row).max(0.0);
                full * b * b / 2.0 + (b.powi(3) - m.powi(3)) / 6.0
            }
        };
        let total = work_before(self.frames).max(1.0);
        (work_before(self.next) / total).clamp(0.0, 1.0)
    }

    #[must_use]
    pub fn is_done(&self) -> bool {
        self.next >= self.frames
    }

    /// The longest segment the table will hold.
    #[must_use]
    pub fn bound(&self) -> usize {
        self.bound
    }

    /// Computes up to `rows` more rows; returns whether the table is done.
    pub fn advance(&mut self, poses: &Poses, rows: usize) -> bool {
        let end = self.next.saturating_add(rows).min(self.frames);
        let mut scratch = Vec::new();
        let mut delta = vec![DVec3::ZERO; poses.node_count()];
        for a in self.next..end {
            match self.mode {
                Recovery::Linear => self.linear_row(poses, a, &mut delta),
                Recovery::Slerp => {
                    for k in 1..=self.bound {
                        let b = a + k;
                        if b >= self.frames {
                            break;
                        }
                        let mut total = 0.0;
                        segment_errors(poses, a, b, self.mode, &mut scratch, |_, e| {
                            total += e;
                        });
                        self.costs[a * self.bound + k - 1] = total;
                    }
                }
            }
        }
        self.next = end;
        self.is_done()
    }

    fn linear_row(&mut self, poses: &Poses, a: usize, delta: &mut [DVec3]) {
        let n = poses.node_count();
        let mm = poses.mm_per_unit();
        let xa = &self.anchor[a * n..(a + 1) * n];
        for k in 1..=self.bound {
            let b = a + k;
            if b >= self.frames {
                break;
            }
            let xb = &self.anchor[b * n..(b + 1) * n];
            for m in 0..n {
                delta[m] = xb[m] - xa[m];
            }
            let mut total = 0.0;
            let inv = 1.0 / k as f64;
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
            self.costs[a * self.bound + k - 1] = total;
        }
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
            costs: self.costs,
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

/// The optimum for `count` key frames under `mode`.
#[must_use]
pub fn optimal(poses: &Poses, mode: Recovery, count: usize) -> Selection {
    let frames = poses.frame_count();
    let table = SegmentCosts::new(poses, mode, default_bound(frames, count));
    let (keys, _) = table.optimal(count);
    Selection::from_keyframes(frames, &keys)
}
