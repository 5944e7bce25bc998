//! The split of one budget over the channels (see the module's head): a
//! Lagrange multiplier bisected to the budget, then the channels that jump
//! and single keys to land on it. A channel's key may weigh more than one
//! unit of the budget (its bytes, when channels share key times:
//! [`super::shared`]); the key budget is the split with every weight 1.

use super::{Answer, BISECTIONS, ChannelKeys, ChannelTables};

/// A split's answer per channel and the multiplier λ (error per unit of
/// weight) it landed at.
pub(super) struct Split {
    pub chosen: Vec<Answer>,
    pub lambda: f64,
}

impl ChannelTables {
    /// The least total error with `budget` keys over all channels (clamped
    /// to [`Self::min_total`]..=[`Self::max_total`]), by the Lagrange
    /// split.
    #[must_use]
    pub fn split(&self, budget: usize) -> ChannelKeys {
        let ones = vec![1; self.channel_count()];
        self.keys_of(self.split_by(budget, &ones).chosen)
    }

    /// Each channel's keys minimising its error + λ·weight·keys.
    pub(super) fn all_penalised(&self, lambda: f64, weights: &[usize]) -> Vec<Answer> {
        (0..self.channel_count())
            .map(|c| self.penalised(c, lambda * weights[c] as f64))
            .collect()
    }

    /// The least total error with keys weighing at most `budget` (channel
    /// c's key weighs `weights[c]`), clamped to what the channels can
    /// take; where the multiplier landed.
    pub(super) fn split_by(&self, budget: usize, weights: &[usize]) -> Split {
        let count =
            |s: &[Answer]| -> usize { s.iter().zip(weights).map(|((k, _), w)| k.len() * w).sum() };
        let fewest = self.all_penalised(1e300, weights);
        let most: usize = self
            .present
            .iter()
            .zip(weights)
            .map(|(p, w)| p.len() * w)
            .sum();
        let budget = budget.clamp(count(&fewest), most);
        let step: usize = weights.iter().sum();
        // λ = 0 keys every sample worth a key; past a channel's whole
        // error at its fewest keys, no key it adds can pay for itself.
        let top = fewest.iter().map(|(_, e)| *e).fold(0.0, f64::max) + 1.0;
        let (mut lo, mut hi) = (0.0, top);
        let mut rich = self.all_penalised(lo, weights);
        let mut lean = self.all_penalised(hi, weights);
        if count(&rich) <= budget {
            lean.clone_from(&rich);
            hi = lo;
        } else {
            let mut counts = (count(&rich), count(&lean));
            for _ in 0..BISECTIONS {
                // Close enough: the channels that jump and single keys
                // make up the rest.
                if counts.0 - counts.1 <= step {
                    break;
                }
                let mid = 0.5 * (lo + hi);
                let s = self.all_penalised(mid, weights);
                let k = count(&s);
                if k == budget {
                    rich.clone_from(&s);
                    lean = s;
                    (lo, hi) = (mid, mid);
                    break;
                }
                if k > budget {
                    lo = mid;
                    rich = s;
                    counts.0 = k;
                } else {
                    hi = mid;
                    lean = s;
                    counts.1 = k;
                }
            }
        }
        // From the lean answer, the channels whose rich answer saves the
        // most error per unit of weight move to it while the budget holds.
        let mut chosen = lean;
        let mut total = count(&chosen);
        let mut moves: Vec<(f64, usize)> = (0..self.channel_count())
            .filter(|&c| rich[c].0.len() > chosen[c].0.len())
            .map(|c| {
                let extra = ((rich[c].0.len() - chosen[c].0.len()) * weights[c]) as f64;
                ((chosen[c].1 - rich[c].1) / extra, c)
            })
            .collect();
        moves.sort_by(|x, y| y.0.total_cmp(&x.0).then(x.1.cmp(&y.1)));
        for (_, c) in moves {
            let extra = (rich[c].0.len() - chosen[c].0.len()) * weights[c];
            if total + extra <= budget {
                chosen[c].clone_from(&rich[c]);
                total += extra;
            }
        }
        // The room left, a key at a time where one saves the most.
        while let Some((c, at, key, saved)) = self.best_insertion(&chosen, weights, budget - total)
        {
            chosen[c].0.insert(at, key);
            chosen[c].1 -= saved;
            total += weights[c];
        }
        Split {
            chosen,
            lambda: 0.5 * (lo + hi),
        }
    }

    /// The one key, weighing at most `room`, whose insertion saves the
    /// most error per unit of weight: (channel, place in its keys, frame,
    /// error saved).
    fn best_insertion(
        &self,
        chosen: &[Answer],
        weights: &[usize],
        room: usize,
    ) -> Option<(usize, usize, usize, f64)> {
        let mut best: Option<(usize, usize, usize, f64, f64)> = None;
        for (c, (keys, _)) in chosen.iter().enumerate() {
            if weights[c] > room {
                continue;
            }
            let w = weights[c] as f64;
            let p = &self.present[c];
            for (i, pair) in keys.windows(2).enumerate() {
                let (a, b) = (pair[0], pair[1]);
                let whole = self.cost(c, a, b);
                let inside = &p[p.partition_point(|&f| f <= a)..p.partition_point(|&f| f < b)];
                for &m in inside {
                    let saved = whole - self.cost(c, a, m) - self.cost(c, m, b);
                    let rate = saved / w;
                    if saved.is_finite() && best.is_none_or(|(.., r)| rate > r) {
                        best = Some((c, i + 1, m, saved, rate));
                    }
                }
            }
        }
        best.map(|(c, at, m, saved, _)| (c, at, m, saved))
    }
}
