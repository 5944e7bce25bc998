//! The bounds that let a frame skip the centres it cannot join, so that
//! finding its nearest centre costs a few distances instead of one per
//! centre, and to the bit what the plain scan gives (the tests hold every
//! fixture to `cluster_exhaustive`).
//!
//! Triangle-inequality pruning, bone by bone. Each bone's chord
//! s(a, b) = (4·180/π)·min(|a − b|, |a + b|)/2 (`quat::chord_deg`) is a
//! metric (on rotations, q and −q being one) and never exceeds the bone's
//! angle, so for a fixed pivot pose P and any centre c,
//! dist(x_i, c_i) ≥ s(x_i, c_i) ≥ |s(x_i, P_i) − s(P_i, c_i)|, and
//! d(x, c) ≥ Σ α_i |s(x_i, P_i) − s(P_i, c_i)| / Σ α_i over the bones x
//! has: n subtractions instead of n angles, and far tighter than the
//! inequality on d itself, which only bounds it by |Σ …|. The chord costs
//! a square root where the angle also takes a series or an arcsine, and
//! below 29° it is within 1 % of the angle, so it prunes nearly as well
//! (2·asin(y)/y ≤ π/2 past that).

use glam::DQuat;

use super::{ClusterState, TIE_DEG, frame_distance};
use crate::pose::Poses;
use crate::quat;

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

/// The search for a frame's nearest centre, with what it keeps from frame
/// to frame to prune: the pivot, each centre's chords to it, the frame's
/// bone weights.
pub(super) struct CentreSearch<'a> {
    /// α_i per bone.
    alpha: &'a [f64],
    n: usize,
    prune: bool,
    /// The frame's weights: α_i where it has bone i, 0 elsewhere (all of α
    /// for the first frame), and their sum.
    weights: Vec<f64>,
    total: f64,
    /// Any fixed pose serves as the pivot; one near the current pose
    /// prunes best. It moves to a newly opened cluster every 8√K openings
    /// (64 at least), so keeping dist(P, c) costs O(K^1.5) distances in
    /// all, not O(K²). Moving it every √K, as first, pruned a little
    /// better but spent more on the refreshes: the θ search at 5 % on
    /// 10 000-frame takes took 4–12 % longer (`docs/benchmarks.md`).
    pivot: Vec<DQuat>,
    /// s(P_i, c_i), n per centre.
    to_pivot: Vec<f64>,
    since_pivot: usize,
    /// Σ α_i s(P_i, c_i) per centre over the bones the frame has: the
    /// inequality on d itself, one subtraction, tried first (`PivotSums`
    /// finds the centres it leaves).
    pivot_sums: PivotSums,
    /// An earlier centre that frames keep joining (as reference frames, in
    /// a repeated motion) moves with each, and its row of `to_pivot` would
    /// be refreshed each time (n angles). Instead the refresh waits: while
    /// the next frame joins it again (it is most often that frame's
    /// nearest) the centre is compared first, before any other, and left
    /// out of the scan; once a frame does not, the row is refreshed before
    /// the next search. One centre at most. A run of frames joining one
    /// centre refreshes its row once, not once a frame: Cluster 4 at 3° on
    /// 10 478 frames of a repeated walk took 17–19 % less time
    /// (`docs/benchmarks.md`).
    deferred: Option<usize>,
    just_joined: Option<usize>,
    /// The frame's chords to the pivot.
    to_p: Vec<f64>,
    /// The bones whose weight changed at this frame, and by how much.
    changed: Vec<(usize, f64)>,
    since_summed: usize,
    candidates: Vec<usize>,
}

impl<'a> CentreSearch<'a> {
    pub(super) fn new(alpha: &'a [f64], n: usize, prune: bool) -> Self {
        Self {
            alpha,
            n,
            prune,
            weights: alpha.to_vec(),
            total: alpha.iter().sum(),
            pivot: Vec::new(),
            to_pivot: Vec::new(),
            since_pivot: usize::MAX,
            pivot_sums: PivotSums::default(),
            deferred: None,
            just_joined: None,
            to_p: vec![0.0; n],
            changed: Vec::new(),
            since_summed: 0,
            candidates: Vec::new(),
        }
    }

    /// s(a_i, b_i) per bone that weighs (0 for the others).
    fn per_bone(alpha: &[f64], a: &[DQuat], b: &[DQuat], out: &mut [f64]) {
        for (i, o) in out.iter_mut().enumerate() {
            *o = if alpha[i] > 0.0 {
                quat::chord_deg(a[i], b[i])
            } else {
                0.0
            };
        }
    }

    /// Centre `c`'s row of `to_pivot` and its sum, computed afresh.
    fn refresh(&mut self, clusters: &[ClusterState], c: usize) {
        let n = self.n;
        let row = &mut self.to_pivot[c * n..(c + 1) * n];
        Self::per_bone(self.alpha, &self.pivot, &clusters[c].rotations, row);
        self.pivot_sums.set(c, dot(row, &self.weights));
    }

    /// The latest of `clusters` has just opened.
    pub(super) fn opened(&mut self, clusters: &[ClusterState]) {
        let k = clusters.len();
        self.to_pivot.resize(k * self.n, 0.0);
        self.pivot_sums.resize(k);
        let rows = if self.since_pivot >= 64usize.max(8 * k.isqrt()) {
            self.pivot.clone_from(&clusters[k - 1].rotations);
            self.since_pivot = 0;
            0..k
        } else {
            // The previous latest moved while it was the latest (the
            // search never prunes the latest): refreshed now.
            self.since_pivot += 1;
            k.saturating_sub(2)..k
        };
        for c in rows {
            self.refresh(clusters, c);
        }
    }

    /// Frame `f`'s weights, and the centres' sums over them, which change
    /// only where the bones present change.
    pub(super) fn weigh_frame(&mut self, poses: &Poses, f: usize) {
        let valid = poses.valid(f);
        if !(f == 1 || valid != poses.valid(f - 1)) {
            return;
        }
        self.changed.clear();
        for (i, ((w, a), v)) in self
            .weights
            .iter_mut()
            .zip(self.alpha)
            .zip(valid)
            .enumerate()
        {
            let new = if *v { *a } else { 0.0 };
            if new != *w {
                self.changed.push((i, new - *w));
                *w = new;
            }
        }
        if self.changed.is_empty() {
            return;
        }
        self.total = self.weights.iter().sum();
        // Most often a bone or two come or go: each centre's sum moves by
        // their terms alone (K·2 products, not K·n), summed afresh every
        // 256 times so rounding cannot pile up (it stays far below the
        // bounds' margin, TIE_DEG).
        let rows = self.to_pivot.chunks_exact(self.n.max(1));
        if 4 * self.changed.len() <= self.n && self.since_summed < 256 {
            self.since_summed += 1;
            for (sum, row) in self.pivot_sums.all_mut().zip(rows) {
                for &(i, change) in &self.changed {
                    *sum += change * row[i];
                }
            }
        } else {
            self.since_summed = 0;
            for (sum, row) in self.pivot_sums.all_mut().zip(rows) {
                *sum = dot(row, &self.weights);
            }
        }
    }

    /// The centre nearest the frame's `rotations` (the latest where none is
    /// nearer by more than [`TIE_DEG`]) and its distance, exact where it is
    /// below θ; with `first_nearer_only`, the first earlier centre found
    /// nearer than the latest.
    pub(super) fn nearest(
        &mut self,
        clusters: &[ClusterState],
        rotations: &[DQuat],
        theta: f64,
        first_nearer_only: bool,
    ) -> (usize, f64) {
        let (weights, total, prune, n) = (&self.weights, self.total, self.prune, self.n);
        let distance = |c: &ClusterState, bound: f64| {
            frame_distance(rotations, &c.rotations, weights, total, bound)
        };
        let latest = clusters.len() - 1;
        // The earlier centre the last frame joined is most often this
        // frame's nearest too: compared first, its distance lowers the bar
        // that prunes the others. With pruning, and but for Cluster 2
        // (whose search hangs on the latest's distance), it is summed even
        // before the latest, whose sum may then stop once it is past it:
        // where the latest is farther than it by 2·TIE_DEG, the first is
        // taken either way and the latest's exact distance is never used.
        let first = self.just_joined.filter(|&k| k < latest);
        let early = first
            .filter(|_| prune && !first_nearer_only)
            .map(|k| distance(&clusters[k], theta));
        // Beyond θ (or past the first centre) its exact value does not
        // matter (+∞ then).
        let latest_limit = early.map_or(theta, |d| d.min(theta)) + 2.0 * TIE_DEG;
        let d_latest = distance(&clusters[latest], latest_limit);
        // Only a centre nearer than θ can change what the frame becomes
        // (with none, every clustering opens a cluster), so the search looks
        // below min(d_latest, θ): partial sums stop, and the triangle
        // inequality skips a centre, as soon as that bar is passed.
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
                self.to_p[i] = if weights[i] > 0.0 {
                    quat::chord_deg(rotations[i], self.pivot[i])
                } else {
                    0.0
                };
            }
            to_p_sum = dot(&self.to_p, weights);
            // A centre frames stopped joining: its row afresh.
            if let Some(k) = self.deferred.filter(|&k| self.just_joined != Some(k)) {
                self.refresh(clusters, k);
                self.deferred = None;
            }
        }
        let (weights, total) = (&self.weights, self.total);
        let distance = |c: &ClusterState, bound: f64| {
            frame_distance(rotations, &c.rotations, weights, total, bound)
        };
        // The centres to compare, in order: those whose sum bound leaves
        // them below the bar so far (found by value, `PivotSums`), else
        // all; the first centre is done.
        let searched = if skip_search { 0 } else { latest };
        let bounded = prune && total > 0.0;
        let candidates = &mut self.candidates;
        candidates.clear();
        if !(bounded
            && self
                .pivot_sums
                .within(to_p_sum, near.bar * total, candidates))
        {
            candidates.clear();
            candidates.extend(0..searched);
        }
        candidates.retain(|&k| k < searched && first != Some(k));
        candidates.sort_unstable();
        for &k in candidates.iter() {
            // A centre whose bound reaches the bar cannot be accepted (that
            // needs d < bar − TIE_DEG); the margin covers rounding.
            if bounded {
                if (to_p_sum - self.pivot_sums.get(k)).abs() >= near.bar * total {
                    continue;
                }
                let row = &self.to_pivot[k * n..(k + 1) * n];
                if bound_reaches(weights, &self.to_p, row, near.bar * total) {
                    continue;
                }
            }
            if near.offer(k, distance(&clusters[k], near.limit(prune))) && first_nearer_only {
                break;
            }
        }
        (near.centre, near.distance)
    }

    /// The frame joined cluster `c` (whose centre has moved).
    pub(super) fn joined(&mut self, clusters: &[ClusterState], c: usize, latest: usize) {
        // The latest centre's distance to the pivot is refreshed when it
        // stops being the latest (the search never prunes the latest);
        // another's once frames stop joining it.
        if c == latest {
            self.just_joined = None;
            return;
        }
        self.just_joined = Some(c);
        // Without pruning nothing is deferred, ever.
        let fresh = if self.prune {
            self.deferred.replace(c).filter(|&k| k != c)
        } else {
            Some(c)
        };
        if let Some(k) = fresh {
            self.refresh(clusters, k);
        }
    }

    /// The frame joined no cluster (one opens for it).
    pub(super) fn joined_none(&mut self) {
        self.just_joined = None;
    }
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
