//! The optimum for a given count (dynamic programming over the
//! segment-cost table) and the near-optimum (the product's default).

use crate::pose::Poses;
use crate::recover::Recovery;

mod builder;
mod evaluator;
mod lanes;
mod moments;
pub use builder::CostsBuilder;
use evaluator::{Evaluator, Scratch};

use super::selection::Selection;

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
        self.optimal_holding(count, longest, &[])
    }

    /// [`Self::optimal_within`] with every frame of `holds` (sorted) a key
    /// frame: no segment spans one, and the count grows to hold them all.
    /// On a grid (stride above 1) the holds are not on it and are left
    /// out: [`Self::near_optimal_holding`] puts them in.
    #[must_use]
    pub fn optimal_holding(
        &self,
        count: usize,
        longest: usize,
        holds: &[usize],
    ) -> (Vec<usize>, f64) {
        let n = grid_len(self.frames, self.stride);
        if n <= 2 {
            return ((0..n).map(|i| self.grid(i)).collect(), 0.0);
        }
        let holds: &[usize] = if self.stride == 1 { holds } else { &[] };
        let count = count.max(holds.len() + 2).clamp(2, n);
        let limit = (longest / self.stride).clamp(1, self.steps);
        // Per grid point, the latest held frame before it: no segment
        // into it starts earlier.
        let mut floor = vec![0; n];
        let mut h = 0;
        for (b, f) in floor.iter_mut().enumerate() {
            while h < holds.len() && holds[h] < b {
                h += 1;
            }
            *f = if h > 0 { holds[h - 1] } else { 0 };
        }
        // best[j][b]: least error with j + 1 key frames, the last at b.
        let mut prev = vec![f64::INFINITY; n];
        prev[0] = 0.0;
        let mut choice: Vec<Vec<u32>> = Vec::with_capacity(count);
        for _ in 1..count {
            let mut next = vec![f64::INFINITY; n];
            let mut from = vec![u32::MAX; n];
            for b in 1..n {
                let lo = b.saturating_sub(limit).max(floor[b]);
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
        if !total.is_finite() && !holds.is_empty() {
            // Too few key frames for the holds and the bound together: the
            // optimum without them, each held frame in the place of the
            // nearest key frame.
            let (keys, _) = self.optimal_holding(count, longest, &[]);
            let keys = Selection::from_keyframes(self.frames, &keys)
                .holding(holds)
                .keyframes();
            let total = keys
                .windows(2)
                .map(|w| {
                    self.segment_cost(w[0], w[1])
                        .map_or(f64::INFINITY, finite_cost)
                })
                .sum();
            return (keys, total);
        }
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
        self.near_optimal_holding(poses, count, &[])
    }

    /// [`Self::near_optimal`] with every frame of `holds` (sorted) a key
    /// frame: with stride 1 the optimum holding them; on a grid, the
    /// grid's optimum, each held frame in the place of the nearest key
    /// frame ([`Selection::holding`]), then the banded passes moving only
    /// the others.
    #[must_use]
    pub fn near_optimal_holding(
        &self,
        poses: &Poses,
        count: usize,
        holds: &[usize],
    ) -> (Vec<usize>, f64) {
        let longest = default_bound(self.frames, count);
        let (mut keys, total) = self.optimal_holding(count, longest, holds);
        let count = count
            .max(holds.len() + 2)
            .clamp(2.min(self.frames), self.frames);
        if self.stride == 1 && keys.len() >= count {
            return (keys, total);
        }
        if !holds.is_empty() {
            keys = Selection::from_keyframes(self.frames, &keys)
                .holding(holds)
                .keyframes();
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
            scratch: Scratch::default(),
        };
        let mut total = f64::INFINITY;
        let mut step = self.stride;
        loop {
            step = step.div_ceil(2).max(1);
            for _ in 0..NEAR_PASSES {
                let (moved, t) = banded(&mut memo, &keys, step, holds);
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
    scratch: Scratch,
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
fn banded(memo: &mut Memo<'_>, keys: &[usize], step: usize, holds: &[usize]) -> (Vec<usize>, f64) {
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
            if i == 0 || i == k - 1 || holds.binary_search(&at).is_ok() {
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
        // The costs first, each start's segments in order of their end (a
        // cubic cost carries its fit's sums on from one to the next); +∞
        // where no segment can be.
        let costs: Vec<Vec<f64>> = prev
            .iter()
            .map(|&(q, base)| {
                layer
                    .iter()
                    .map(|&p| {
                        if q >= p || !base.is_finite() {
                            f64::INFINITY
                        } else {
                            memo.cost(q, p)
                        }
                    })
                    .collect()
            })
            .collect();
        let mut next = Vec::new();
        let mut back = Vec::new();
        for (pi, &p) in layer.iter().enumerate() {
            let mut best = (f64::INFINITY, u32::MAX);
            for (qi, &(_, base)) in prev.iter().enumerate() {
                let v = base + costs[qi][pi];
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
/// Cubic: set in session 24, when a segment took two passes (the fit, then
/// the error; at 2e8 the finer grids made both the table and the rate
/// changes slower on the experiment motions, `docs/benchmarks.md`). Its
/// rows now fit from moments, one error pass per segment.
const NEAR_BUDGET_CUBIC: f64 = 1.0e8;

/// The table the near-optimum uses at `count` key frames on `frames`
/// frames of `nodes` nodes, as (bound, stride): the optimum's bound for
/// the count, or for [`NEAR_FLOOR_RATE`] when that is longer (so one
/// table serves every rate above it), and the finest grid whose table
/// fits the budget.
#[must_use]
///
/// `tree`: the rig is skeletal, where cubic recovery runs through the tree
/// (its costs are slerp's: every frame reconstructed).
pub fn near_table(
    frames: usize,
    nodes: usize,
    mode: Recovery,
    tree: bool,
    count: usize,
) -> (usize, usize) {
    let floor = ((NEAR_FLOOR_RATE * frames as f64).round() as usize).max(2);
    let bound = default_bound(frames, count.min(floor));
    let budget = match mode {
        Recovery::Linear => NEAR_BUDGET_LINEAR,
        Recovery::Cubic if !tree => NEAR_BUDGET_CUBIC,
        Recovery::Cubic | Recovery::Slerp => NEAR_BUDGET_SLERP,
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
    let (bound, stride) = near_table(frames, poses.node_count(), mode, poses.rig().local, count);
    let table = SegmentCosts::with_stride(poses, mode, bound, stride);
    let (keys, _) = table.near_optimal(poses, count);
    Selection::from_keyframes(frames, &keys)
}
