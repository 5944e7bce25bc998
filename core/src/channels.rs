//! Per-channel key times (issue 29, part 1): each marker its own key
//! frames under the chosen recovery, one total budget of keys shared by
//! all the channels, for where markers move at different times.
//!
//! - **A channel's costs** are the optimum's segment-cost table of that
//!   marker alone ([`SegmentCosts`] on a one-marker motion): the error
//!   (mm, summed over the frames strictly inside) of recovering it between
//!   two of its keys. A channel's error does not depend on the others'
//!   keys, so the take's total error is the channels' sum.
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
//! Every channel has a key at the first and the last frame. A marker the
//! take never has is no channel.

use crate::extract::SegmentCosts;
use crate::motion::Motion;
use crate::pose::Poses;
use crate::recover::Recovery;
use crate::skeleton::Skeleton;

/// Bisection steps on λ: down to 2⁻⁶⁰ of where every channel is at its
/// fewest keys.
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
    frames: usize,
    bound: usize,
    markers: Vec<usize>,
    tables: Vec<SegmentCosts>,
}

impl ChannelTables {
    /// One table per marker the take has, segments up to `bound` frames.
    #[must_use]
    pub fn new(motion: &Motion, mode: Recovery, bound: usize) -> Self {
        let frames = motion.frame_count();
        let n = motion.marker_count();
        let bound = bound.clamp(1, frames.saturating_sub(1).max(1));
        let mut markers = Vec::new();
        let mut tables = Vec::new();
        for m in 0..n {
            if motion.missing_per_marker()[m] == frames {
                continue;
            }
            let positions: Vec<_> = (0..frames).map(|f| motion.frame(f)[m]).collect();
            let one = Motion::new(
                vec![motion.marker_names[m].clone()],
                motion.frame_rate_hz,
                motion.units.clone(),
                motion.frame_numbers.clone(),
                motion.times_secs.clone(),
                positions,
            );
            let (skeleton, _) = Skeleton::infer(&one);
            let poses = Poses::from_markers(&one, &skeleton);
            markers.push(m);
            tables.push(SegmentCosts::new(&poses, mode, bound));
        }
        Self {
            frames,
            bound,
            markers,
            tables,
        }
    }

    /// The channels (markers the take has).
    #[must_use]
    pub fn channel_count(&self) -> usize {
        self.tables.len()
    }

    /// The fewest keys a channel can have: both ends, and no segment past
    /// the bound.
    #[must_use]
    pub fn min_keys(&self) -> usize {
        if self.frames <= 1 {
            self.frames
        } else {
            (self.frames - 1).div_ceil(self.bound) + 1
        }
    }

    fn cost(&self, c: usize, a: usize, b: usize) -> f64 {
        self.tables[c].segment_cost(a, b).unwrap_or(f64::INFINITY)
    }

    /// Channel `c`'s keys that minimise its error + λ·keys; ties go to
    /// fewer keys.
    fn penalised(&self, c: usize, lambda: f64) -> (Vec<usize>, f64) {
        let n = self.frames;
        if n <= 1 {
            return ((0..n).collect(), 0.0);
        }
        // best[b]: (error + λ·keys, keys, error, previous key).
        let mut best = vec![(f64::INFINITY, 0_usize, 0.0, 0_usize); n];
        best[0] = (lambda, 1, 0.0, 0);
        for b in 1..n {
            for a in b.saturating_sub(self.bound)..b {
                let (score, keys, error, _) = best[a];
                let cost = self.cost(c, a, b);
                let candidate = (score + cost + lambda, keys + 1, error + cost, a);
                if candidate.0 < best[b].0 || (candidate.0 == best[b].0 && candidate.1 < best[b].1)
                {
                    best[b] = candidate;
                }
            }
        }
        let mut keys = vec![n - 1];
        let mut at = n - 1;
        while at > 0 {
            at = best[at].3;
            keys.push(at);
        }
        keys.reverse();
        (keys, best[n - 1].2)
    }

    fn all_penalised(&self, lambda: f64) -> Vec<(Vec<usize>, f64)> {
        (0..self.channel_count())
            .map(|c| self.penalised(c, lambda))
            .collect()
    }

    /// The least total error with `budget` keys over all channels (at
    /// least [`Self::min_keys`] per channel, at most every frame), by the
    /// Lagrange split.
    #[must_use]
    pub fn split(&self, budget: usize) -> ChannelKeys {
        let channels = self.channel_count();
        let budget = budget.clamp(channels * self.min_keys(), channels * self.frames);
        let count = |s: &[(Vec<usize>, f64)]| s.iter().map(|(k, _)| k.len()).sum::<usize>();
        // λ = 0 keys every frame worth a key; λ doubled from 1 mm until
        // every channel keys as few as the bound lets.
        let floor = channels * self.min_keys();
        let mut top = 1.0;
        while count(&self.all_penalised(top)) > floor && top < 1e30 {
            top *= 2.0;
        }
        let (mut lo, mut hi) = (0.0, top);
        let mut rich = self.all_penalised(lo);
        let mut lean = self.all_penalised(hi);
        if count(&rich) <= budget {
            lean.clone_from(&rich);
        } else {
            for _ in 0..BISECTIONS {
                let mid = 0.5 * (lo + hi);
                let s = self.all_penalised(mid);
                let k = count(&s);
                if k == budget {
                    rich.clone_from(&s);
                    lean = s;
                    break;
                }
                if k > budget {
                    lo = mid;
                    rich = s;
                } else {
                    hi = mid;
                    lean = s;
                }
            }
        }
        // From the lean answer, the channels whose rich answer saves the
        // most error per key move to it while the budget holds.
        let mut chosen = lean;
        let mut total = count(&chosen);
        let mut moves: Vec<(f64, usize)> = (0..channels)
            .filter(|&c| rich[c].0.len() > chosen[c].0.len())
            .map(|c| {
                let keys = (rich[c].0.len() - chosen[c].0.len()) as f64;
                ((chosen[c].1 - rich[c].1) / keys, c)
            })
            .collect();
        moves.sort_by(|x, y| y.0.total_cmp(&x.0).then(x.1.cmp(&y.1)));
        for (_, c) in moves {
            let extra = rich[c].0.len() - chosen[c].0.len();
            if total + extra <= budget {
                chosen[c].clone_from(&rich[c]);
                total += extra;
            }
        }
        // The keys left, one at a time where one saves the most.
        while total < budget {
            let Some((c, at, key, saved)) = self.best_insertion(&chosen) else {
                break;
            };
            chosen[c].0.insert(at, key);
            chosen[c].1 -= saved;
            total += 1;
        }
        self.keys_of(chosen)
    }

    /// The one key whose insertion saves the most error: (channel, place
    /// in its keys, frame, error saved).
    fn best_insertion(&self, chosen: &[(Vec<usize>, f64)]) -> Option<(usize, usize, usize, f64)> {
        let mut best: Option<(usize, usize, usize, f64)> = None;
        for (c, (keys, _)) in chosen.iter().enumerate() {
            for (i, pair) in keys.windows(2).enumerate() {
                let (a, b) = (pair[0], pair[1]);
                let whole = self.cost(c, a, b);
                for m in a + 1..b {
                    let saved = whole - self.cost(c, a, m) - self.cost(c, m, b);
                    if best.is_none_or(|(.., s)| saved > s) {
                        best = Some((c, i + 1, m, saved));
                    }
                }
            }
        }
        best
    }

    /// The least total error with `budget` keys over all channels, exactly:
    /// every channel's optimum at every count, the counts chosen by dynamic
    /// programming. Costs a channel's optimum at each count up to the
    /// budget's share: for short takes.
    #[must_use]
    pub fn exact(&self, budget: usize) -> ChannelKeys {
        let channels = self.channel_count();
        let lowest = self.min_keys();
        let budget = budget.clamp(channels * lowest, channels * self.frames);
        // Each channel at most the budget less the others' least.
        let most = (budget - (channels.saturating_sub(1)) * lowest).min(self.frames);
        let curves: Vec<Vec<(Vec<usize>, f64)>> =
            (0..channels).map(|c| self.curve(c, lowest, most)).collect();
        // table[c][b]: least error of channels 0..=c with b keys, and the
        // count channel c took.
        let width = budget + 1;
        let mut table = vec![(f64::INFINITY, 0_usize); channels * width];
        for c in 0..channels {
            for b in 0..width {
                for (j, (_, e)) in curves[c].iter().enumerate() {
                    let k = lowest + j;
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
            chosen[c].clone_from(&curves[c][k - lowest]);
            b -= k;
        }
        self.keys_of(chosen)
    }

    /// Channel `c`'s optimum at every count from `lowest` to `most`, by
    /// one dynamic programme over (count, last key).
    fn curve(&self, c: usize, lowest: usize, most: usize) -> Vec<(Vec<usize>, f64)> {
        let n = self.frames;
        if n <= 1 {
            return vec![((0..n).collect(), 0.0); most + 1 - lowest];
        }
        // best[k·n + b]: least error of k keys from frame 0 to key b.
        let mut best = vec![f64::INFINITY; (most + 1) * n];
        let mut parent = vec![0_usize; (most + 1) * n];
        best[n] = 0.0;
        for k in 2..=most {
            for b in (k - 1)..n {
                for a in b.saturating_sub(self.bound).max(k - 2)..b {
                    let before = best[(k - 1) * n + a];
                    if before.is_finite() {
                        let e = before + self.cost(c, a, b);
                        if e < best[k * n + b] {
                            best[k * n + b] = e;
                            parent[k * n + b] = a;
                        }
                    }
                }
            }
        }
        (lowest..=most)
            .map(|k| {
                let mut keys = vec![n - 1];
                let mut at = n - 1;
                for j in (2..=k).rev() {
                    at = parent[j * n + at];
                    keys.push(at);
                }
                keys.reverse();
                (keys, best[k * n + n - 1])
            })
            .collect()
    }

    /// Channel-major keys shared by every channel (pose key frames): what
    /// per-channel keys are measured against.
    #[must_use]
    pub fn shared(&self, keys: &[usize]) -> ChannelKeys {
        let chosen = (0..self.channel_count())
            .map(|c| {
                let error = keys.windows(2).map(|p| self.cost(c, p[0], p[1])).sum();
                (keys.to_vec(), error)
            })
            .collect();
        self.keys_of(chosen)
    }

    fn keys_of(&self, chosen: Vec<(Vec<usize>, f64)>) -> ChannelKeys {
        let (keys, errors) = chosen.into_iter().unzip();
        ChannelKeys {
            markers: self.markers.clone(),
            keys,
            errors,
        }
    }
}
