//! Per-channel key times (issue 29, part 1): each marker its own key
//! frames under the chosen recovery, one total budget of keys shared by
//! all the channels, for where markers move at different times.
//!
//! - **A channel's costs** are its segment costs: the error (mm, summed
//!   over its samples strictly inside) of recovering that marker between
//!   two of its keys, by the chord or by the cubic segment fitted to those
//!   samples. A channel's error does not depend on the others' keys, so
//!   the take's total error is the channels' sum.
//! - **The split** ([`ChannelTables::split`]): the least total error at a
//!   total key count, by a Lagrange multiplier λ: each channel's keys
//!   minimise its error + λ·keys (a shortest path), λ bisected until the
//!   total count brackets the budget; the channels whose count jumps at λ
//!   then take their richer answer while the budget holds, the ones with
//!   the most error saved per key first, and the keys still left go one at
//!   a time where one more key saves the most.
//! - **The exact allocation** ([`ChannelTables::exact`]): each channel's
//!   optimum at every count, then the counts chosen by dynamic programming
//!   over the channels: the true least total error at the budget, for
//!   short takes (it costs a channel's optimum at every count).
//!
//! A channel's keys are frames where the source has its sample (nothing
//! invented, issue 7): its first and last sample are keys, and no segment
//! is longer than the bound unless the source has no sample inside it (a
//! gap, which costs nothing: there is nothing there to measure). A marker
//! the take never has is no channel.

use glam::DVec3;

mod curves;
mod joints;
mod shared;
mod split;
mod tolerance;

pub use curves::{ChannelCurve, ChannelCurves};
pub use joints::{JointChannelsError, JointCurves, JointTablesBuilder, joint_tables};
pub use shared::{KeyBytes, SharedKeys};
pub use tolerance::within;

use crate::cubic::{Normal, at};
use crate::motion::{Motion, is_present};
use crate::recover::Recovery;

/// Bisection steps on λ at most: down to 2⁻⁶⁰ of where every channel is
/// at its fewest keys.
const BISECTIONS: usize = 60;

/// Key frames per channel.
#[derive(Clone, Debug, PartialEq)]
pub struct ChannelKeys {
    /// The channel's marker, per channel.
    pub markers: Vec<usize>,
    /// Per channel, its key frames in order (first and last included).
    pub keys: Vec<Vec<usize>>,
    /// Per channel, its error (mm, summed over its frames).
    pub errors: Vec<f64>,
}

impl ChannelKeys {
    /// Keys over every channel.
    #[must_use]
    pub fn total_keys(&self) -> usize {
        self.keys.iter().map(Vec::len).sum()
    }

    /// Error summed over every channel and frame (mm).
    #[must_use]
    pub fn total_error(&self) -> f64 {
        self.errors.iter().sum()
    }
}

/// The segment-cost table of each channel.
#[derive(Debug)]
pub struct ChannelTables {
    bound: usize,
    cubic: bool,
    markers: Vec<usize>,
    /// Per channel, `costs[a · bound + (b − a − 1)]`: the error of the
    /// segment from frame a to frame b (a < b ≤ a + bound), +∞ where
    /// either end lacks the sample.
    tables: Vec<Vec<f64>>,
    /// Per channel, the frames where the source has its sample, in order.
    present: Vec<Vec<usize>>,
}

/// One channel's answer: its keys and its error.
type Answer = (Vec<usize>, f64);

/// The longest segment between two keys of a channel (frames) unless the
/// source has no sample inside it: a channel's table costs frames × bound
/// per marker, so the bound is capped, and a marker then keeps a key at
/// least this often.
pub const MAX_BOUND: usize = 128;

/// The segment bound for `count` keys per channel over `frames`: the
/// optimum's ([`crate::extract::default_bound`]), at most [`MAX_BOUND`].
#[must_use]
pub fn segment_bound(frames: usize, count: usize) -> usize {
    crate::extract::default_bound(frames, count).min(MAX_BOUND)
}

/// [`ChannelTables`] built a marker at a time, so that a caller that must
/// answer between steps (the app's engine) can.
#[derive(Debug)]
pub struct TablesBuilder {
    tables: ChannelTables,
    mm: f64,
    next: usize,
}

impl TablesBuilder {
    /// Adds the next marker's table; whether every marker is in.
    pub fn step(&mut self, motion: &Motion) -> bool {
        let frames = motion.frame_count();
        if let Some(m) = (self.next < motion.marker_count()).then_some(self.next) {
            self.next += 1;
            let positions: Vec<DVec3> = (0..frames).map(|f| motion.frame(f)[m]).collect();
            let present: Vec<usize> = (0..frames).filter(|&f| is_present(positions[f])).collect();
            if !present.is_empty() {
                let t = &mut self.tables;
                t.markers.push(m);
                t.tables
                    .push(segment_costs(&positions, t.cubic, t.bound, self.mm));
                t.present.push(present);
            }
        }
        self.next >= motion.marker_count()
    }

    /// The segment bound (frames) and recovery (cubic or not) it builds
    /// for.
    #[must_use]
    pub fn built_for(&self) -> (usize, bool) {
        self.tables.built_for()
    }

    /// The share of markers done.
    #[must_use]
    pub fn progress(&self, motion: &Motion) -> f64 {
        self.next as f64 / motion.marker_count().max(1) as f64
    }

    /// The tables.
    #[must_use]
    pub fn finish(self) -> ChannelTables {
        self.tables
    }
}

impl ChannelTables {
    /// One table per marker the take has, segments up to `bound` frames.
    #[must_use]
    pub fn new(motion: &Motion, mode: Recovery, bound: usize) -> Self {
        let mut builder = Self::builder(motion, mode, bound);
        while !builder.step(motion) {}
        builder.finish()
    }

    /// [`Self::new`] a marker at a time.
    #[must_use]
    pub fn builder(motion: &Motion, mode: Recovery, bound: usize) -> TablesBuilder {
        let frames = motion.frame_count();
        let bound = bound.clamp(1, frames.saturating_sub(1).max(1));
        TablesBuilder {
            tables: Self {
                bound,
                cubic: mode == Recovery::Cubic,
                markers: Vec::new(),
                tables: Vec::new(),
                present: Vec::new(),
            },
            // Errors in mm, as every measure.
            mm: motion.units.metres_per_unit().unwrap_or(1e-3) * 1e3,
            next: 0,
        }
    }

    /// Tables computed elsewhere (a skeleton's channels): per channel its
    /// id, its segment costs (`costs[a · bound + (b − a − 1)]`) and its
    /// present frames.
    pub(crate) fn from_tables(
        (bound, cubic): (usize, bool),
        markers: Vec<usize>,
        tables: Vec<Vec<f64>>,
        present: Vec<Vec<usize>>,
    ) -> Self {
        Self {
            bound,
            cubic,
            markers,
            tables,
            present,
        }
    }

    /// The segment bound the tables were built for (frames), and whether
    /// for cubic recovery.
    #[must_use]
    pub fn built_for(&self) -> (usize, bool) {
        (self.bound, self.cubic)
    }

    /// The channels (markers the take has).
    #[must_use]
    pub fn channel_count(&self) -> usize {
        self.tables.len()
    }

    /// The fewest keys over all channels (each channel's first and last
    /// sample, and no segment past the bound with a sample inside).
    #[must_use]
    pub fn min_total(&self) -> usize {
        self.all_penalised(1e300, &vec![1; self.channel_count()])
            .iter()
            .map(|(k, _)| k.len())
            .sum()
    }

    /// The most keys over all channels: every sample a key.
    #[must_use]
    pub fn max_total(&self) -> usize {
        self.present.iter().map(Vec::len).sum()
    }

    /// Channel `c`'s error between its keys at (present) frames `a` < `b`.
    fn cost(&self, c: usize, a: usize, b: usize) -> f64 {
        if b - a <= self.bound {
            return self.tables[c][a * self.bound + (b - a - 1)];
        }
        // Past the bound: free where the source has nothing inside.
        let p = &self.present[c];
        let inside = p.partition_point(|&f| f < b) - p.partition_point(|&f| f <= a);
        if inside == 0 { 0.0 } else { f64::INFINITY }
    }

    /// The places (indices into channel `c`'s samples) a segment ending at
    /// sample `j` can start from: those within the bound, and the sample
    /// just before `j` when a gap puts it past the bound.
    fn starts(&self, c: usize, j: usize) -> std::ops::Range<usize> {
        let p = &self.present[c];
        let first = p.partition_point(|&f| f + self.bound < p[j]);
        first.min(j.saturating_sub(1))..j
    }

    /// Channel `c`'s keys that minimise its error + λ·keys; ties go to
    /// fewer keys.
    fn penalised(&self, c: usize, lambda: f64) -> Answer {
        let p = &self.present[c];
        let n = p.len();
        // best[j]: (error + λ·keys, keys, error, previous key) to sample j.
        let mut best = vec![(f64::INFINITY, 0_usize, 0.0, 0_usize); n];
        best[0] = (lambda, 1, 0.0, 0);
        for j in 1..n {
            for i in self.starts(c, j) {
                let (score, keys, error, _) = best[i];
                let cost = self.cost(c, p[i], p[j]);
                let candidate = (score + cost + lambda, keys + 1, error + cost, i);
                if candidate.0 < best[j].0 || (candidate.0 == best[j].0 && candidate.1 < best[j].1)
                {
                    best[j] = candidate;
                }
            }
        }
        let mut keys = vec![p[n - 1]];
        let mut at = n - 1;
        while at > 0 {
            at = best[at].3;
            keys.push(p[at]);
        }
        keys.reverse();
        (keys, best[n - 1].2)
    }

    /// The least total error with `budget` keys over all channels, exactly:
    /// every channel's optimum at every count, the counts chosen by dynamic
    /// programming. Costs a channel's optimum at each count up to the
    /// budget's share: for short takes.
    #[must_use]
    pub fn exact(&self, budget: usize) -> ChannelKeys {
        let channels = self.channel_count();
        let lowest: Vec<usize> = self
            .all_penalised(1e300, &vec![1; channels])
            .iter()
            .map(|(k, _)| k.len())
            .collect();
        let floor: usize = lowest.iter().sum();
        let budget = budget.clamp(floor, self.max_total());
        let curves: Vec<Vec<Answer>> = (0..channels)
            .map(|c| {
                let most = (budget - (floor - lowest[c])).min(self.present[c].len());
                self.curve(c, lowest[c], most)
            })
            .collect();
        // table[c][b]: least error of channels 0..=c with b keys, and the
        // count channel c took.
        let width = budget + 1;
        let mut table = vec![(f64::INFINITY, 0_usize); channels * width];
        for c in 0..channels {
            for b in 0..width {
                for (j, (_, e)) in curves[c].iter().enumerate() {
                    let k = lowest[c] + j;
                    if k > b {
                        break;
                    }
                    let before = if c == 0 {
                        if k == b { 0.0 } else { f64::INFINITY }
                    } else {
                        table[(c - 1) * width + b - k].0
                    };
                    if before + e < table[c * width + b].0 {
                        table[c * width + b] = (before + e, k);
                    }
                }
            }
        }
        let mut chosen = vec![(Vec::new(), 0.0); channels];
        let mut b = budget;
        for c in (0..channels).rev() {
            let k = table[c * width + b].1;
            chosen[c].clone_from(&curves[c][k - lowest[c]]);
            b -= k;
        }
        self.keys_of(chosen)
    }

    /// Channel `c`'s optimum at every count from `lowest` to `most`, by
    /// one dynamic programme over (count, last key).
    fn curve(&self, c: usize, lowest: usize, most: usize) -> Vec<Answer> {
        let p = &self.present[c];
        let n = p.len();
        // best[k·n + j]: least error of k keys from the first sample to
        // key j.
        let mut best = vec![f64::INFINITY; (most + 1) * n];
        let mut parent = vec![0_usize; (most + 1) * n];
        best[n] = 0.0;
        for k in 2..=most {
            for j in (k - 1)..n {
                for i in self.starts(c, j) {
                    let before = best[(k - 1) * n + i];
                    if before.is_finite() {
                        let e = before + self.cost(c, p[i], p[j]);
                        if e < best[k * n + j] {
                            best[k * n + j] = e;
                            parent[k * n + j] = i;
                        }
                    }
                }
            }
        }
        (lowest..=most)
            .map(|k| {
                let mut keys = vec![p[n - 1]];
                let mut at = n - 1;
                for j in (2..=k).rev() {
                    at = parent[j * n + at];
                    keys.push(p[at]);
                }
                keys.reverse();
                (keys, best[k * n + n - 1])
            })
            .collect()
    }

    /// Every channel keyed at the same frames (pose key frames), each at
    /// those of them where the source has its sample, with its first and
    /// last sample: what per-channel keys are measured against.
    #[must_use]
    pub fn shared(&self, keys: &[usize]) -> ChannelKeys {
        let chosen = (0..self.channel_count())
            .map(|c| {
                let p = &self.present[c];
                let mut own: Vec<usize> = keys
                    .iter()
                    .copied()
                    .filter(|f| p.binary_search(f).is_ok())
                    .collect();
                own.push(p[0]);
                own.push(p[p.len() - 1]);
                own.sort_unstable();
                own.dedup();
                let error = own.windows(2).map(|w| self.cost(c, w[0], w[1])).sum();
                (own, error)
            })
            .collect();
        self.keys_of(chosen)
    }

    fn keys_of(&self, chosen: Vec<Answer>) -> ChannelKeys {
        let (keys, errors) = chosen.into_iter().unzip();
        ChannelKeys {
            markers: self.markers.clone(),
            keys,
            errors,
        }
    }
}

/// One marker's segment costs (see [`ChannelTables`]'s `tables`): between
/// two of its samples, the distance (mm) from each sample strictly inside
/// to the recovery — the chord, or for cubic the Hermite segment whose two
/// tangents are fitted by least squares to those samples (as Mokey's cubic
/// recovery fits them) — summed.
fn segment_costs(positions: &[DVec3], cubic: bool, bound: usize, mm: f64) -> Vec<f64> {
    let frames = positions.len();
    let mut costs = vec![f64::INFINITY; frames * bound];
    for a in 0..frames {
        let xa = positions[a];
        if !is_present(xa) {
            continue;
        }
        for b in a + 1..=(a + bound).min(frames.saturating_sub(1)) {
            let xb = positions[b];
            if !is_present(xb) {
                continue;
            }
            let inv = 1.0 / (b - a) as f64;
            let inside = (a + 1..b).filter(|&t| is_present(positions[t]));
            let tangents = if cubic {
                let mut normal = Normal::<DVec3>::default();
                for t in inside.clone() {
                    let u = (t - a) as f64 * inv;
                    normal.add(u, xa.lerp(xb, u), positions[t]);
                }
                normal.solve()
            } else {
                [DVec3::ZERO; 2]
            };
            let total: f64 = inside
                .map(|t| {
                    let u = (t - a) as f64 * inv;
                    (positions[t] - at(xa, xb, &tangents, u)).length()
                })
                .sum();
            costs[a * bound + (b - a - 1)] = total * mm;
        }
    }
    costs
}
