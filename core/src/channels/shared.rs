//! Keys shared across channels that move together, where it pays (issue
//! 29): at the same file size as the per-channel split, channels whose
//! keys would fall at nearly the same frames share one set of key times,
//! and the bytes that saves (a key's time once instead of once per
//! channel, and one set's description instead of several) buy more keys.
//!
//! - **What a key costs** ([`KeyBytes`]): a channel's value at a key, a
//!   key time per set of key times, and each set's own overhead (in glTF,
//!   one input accessor per distinct set; the export writes one per set).
//! - **Which channels share** (greedy, at the split's multiplier): the
//!   per-channel split gives λ, the error a key is worth; per byte, μ. A
//!   group's score is its least error + μ·bytes (its keys' values and
//!   times, its set) over its summed segment costs (a shortest path, as
//!   for one channel). Two groups merge when the merged score is lower
//!   than theirs apart, the largest saving first, among each channel's
//!   nearest channels by key frames (the split's) whose source samples are
//!   at the same frames (a shared key must be a sample of every member).
//! - **The budget**: the groups' keys are then split again, each group's
//!   key weighing its bytes, to the bytes the per-channel split's keys
//!   cost. If that recovers worse than the per-channel split, nothing is
//!   shared: the answer is the split's.

use std::collections::HashMap;

use super::{ChannelCurves, ChannelKeys, ChannelTables, JointCurves};
use crate::measure::measure;
use crate::motion::Motion;
use crate::pose::Poses;
use crate::recover::Recovery;

/// Each channel's candidates to share keys with: its nearest channels by
/// key frames.
const NEIGHBOURS: usize = 4;

/// What keys cost in the file (bytes).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct KeyBytes {
    /// Per channel, its value at one key (tangents included).
    pub values: Vec<usize>,
    /// One key's time, stored once per set of key times.
    pub time: usize,
    /// A set of key times' own overhead.
    pub set: usize,
}

impl KeyBytes {
    /// glTF's, uncompressed: f32 components (`components` per value; a
    /// `CUBICSPLINE` key holds three values), f32 times, and an input
    /// accessor's description (about 110 bytes of JSON) per set.
    #[must_use]
    pub fn gltf(components: &[usize], cubic: bool) -> Self {
        let per = if cubic { 3 } else { 1 };
        Self {
            values: components.iter().map(|c| 4 * c * per).collect(),
            time: 4,
            set: 110,
        }
    }

    /// The bytes of `keys` under this model: channels with the same key
    /// frames share one set.
    #[must_use]
    pub fn of(&self, keys: &ChannelKeys) -> usize {
        let mut sets: Vec<&Vec<usize>> = keys.keys.iter().collect();
        sets.sort();
        sets.dedup();
        let values: usize = keys
            .keys
            .iter()
            .zip(&self.values)
            .map(|(k, v)| k.len() * v)
            .sum();
        values
            + sets
                .iter()
                .map(|s| s.len() * self.time + self.set)
                .sum::<usize>()
    }
}

/// Per-channel keys where some channels share their key frames.
#[derive(Clone, Debug, PartialEq)]
pub struct SharedKeys {
    /// Every channel's keys (the members of a group have the same).
    pub keys: ChannelKeys,
    /// The channels (indices into `keys.markers`) keyed together, each
    /// group in order of its first channel; a channel alone is a group of
    /// one.
    pub groups: Vec<Vec<usize>>,
    /// The bytes of the per-channel split's keys under the model, which
    /// the shared keys' may not pass.
    pub budget_bytes: usize,
    /// The per-channel split they are measured against: its error (the
    /// tables', summed) is above the shared keys' unless nothing is
    /// shared. (On a skeleton the tables' error is each joint's own, not
    /// the figure's: compare the recovered figures too.)
    pub split: ChannelKeys,
}

impl SharedKeys {
    /// The split as the answer: each channel its own set of key times.
    fn unshared(split: ChannelKeys, budget_bytes: usize) -> Self {
        Self {
            keys: split.clone(),
            groups: (0..split.markers.len()).map(|c| vec![c]).collect(),
            budget_bytes,
            split,
        }
    }
}

/// A group being formed: its channels, summed segment costs and score.
struct Group {
    members: Vec<usize>,
    table: Vec<f64>,
    values: usize,
    score: f64,
}

impl ChannelTables {
    /// What the product asks for: [`Self::shared_split`] with glTF's bytes
    /// for the take's channels (a marker's position 3 f32s; on a skeleton,
    /// `poses`' rig local, channel j < joints a joint's rotation, 4, and
    /// the last the root's path, 3), judged on the take recovered: the
    /// shared keys stay only if what they recover (as the key file and
    /// the glTF do) is nearer the source than the split's, since the
    /// tables' error is the figure's only to first order on a skeleton,
    /// and a marker's before the f32 rounding of what is stored. Otherwise
    /// the answer is the split's, each channel its own set.
    #[must_use]
    pub fn shared_for(
        &self,
        budget: usize,
        (motion, poses): (&Motion, &Poses),
        recovery: Recovery,
    ) -> SharedKeys {
        let joints = poses.rig().local;
        let n = poses.node_count();
        let components: Vec<usize> = self
            .markers
            .iter()
            .map(|&c| if joints && c < n { 4 } else { 3 })
            .collect();
        let bytes = KeyBytes::gltf(&components, recovery == Recovery::Cubic);
        let shared = self.shared_split(budget, &bytes);
        if shared.groups.len() == shared.keys.markers.len() {
            return shared;
        }
        let error = |keys: &ChannelKeys| {
            let positions = if joints {
                JointCurves::fit(poses, keys.clone(), recovery).positions()
            } else {
                ChannelCurves::fit(motion, keys, recovery).positions()
            };
            measure(poses, &positions, 0, 0)
                .mean_error()
                .unwrap_or(f64::INFINITY)
        };
        if error(&shared.keys) < error(&shared.split) {
            return shared;
        }
        SharedKeys::unshared(shared.split, shared.budget_bytes)
    }

    /// The per-channel split at `budget` keys, then channels that move
    /// together keyed together where that recovers better at the same
    /// bytes (see the module's head).
    ///
    /// # Panics
    /// If `bytes` does not give a value size per channel.
    #[must_use]
    pub fn shared_split(&self, budget: usize, bytes: &KeyBytes) -> SharedKeys {
        let channels = self.channel_count();
        assert_eq!(bytes.values.len(), channels, "a value size per channel");
        let alone = self.split_by(budget, &vec![1; channels]);
        let split = self.keys_of(alone.chosen);
        let budget_bytes = bytes.of(&split);
        let split_error = split.total_error();
        if channels < 2 {
            return SharedKeys::unshared(split, budget_bytes);
        }
        let per_byte = alone.lambda * channels as f64
            / bytes.values.iter().map(|v| v + bytes.time).sum::<usize>() as f64;
        let groups = self.groups(&split, bytes, per_byte);
        if groups.len() == channels {
            return SharedKeys::unshared(split, budget_bytes);
        }
        // The groups' own tables, each key weighing its bytes, split to
        // the bytes left once each set is paid for.
        let mut tables = Vec::with_capacity(groups.len());
        let mut present = Vec::with_capacity(groups.len());
        let mut weights = Vec::with_capacity(groups.len());
        for g in &groups {
            tables.push(self.summed(g));
            present.push(self.present[g[0]].clone());
            weights.push(g.iter().map(|&c| bytes.values[c]).sum::<usize>() + bytes.time);
        }
        let room = budget_bytes.saturating_sub(groups.len() * bytes.set);
        let ids = (0..groups.len()).collect();
        let grouped = Self::from_tables((self.bound, self.cubic), ids, tables, present);
        let chosen = grouped.split_by(room, &weights).chosen;
        let mut answer = vec![(Vec::new(), 0.0); channels];
        for (g, (keys, _)) in groups.iter().zip(chosen) {
            for &c in g {
                let error = keys.windows(2).map(|w| self.cost(c, w[0], w[1])).sum();
                answer[c] = (keys.clone(), error);
            }
        }
        let keys = self.keys_of(answer);
        if keys.total_error() >= split_error || bytes.of(&keys) > budget_bytes {
            return SharedKeys::unshared(split, budget_bytes);
        }
        SharedKeys {
            keys,
            groups,
            budget_bytes,
            split,
        }
    }

    /// The channels' segment costs summed.
    fn summed(&self, members: &[usize]) -> Vec<f64> {
        let mut table = self.tables[members[0]].clone();
        for &c in &members[1..] {
            for (t, v) in table.iter_mut().zip(&self.tables[c]) {
                *t += v;
            }
        }
        table
    }

    /// A group's score at `per_byte` (error + μ·bytes at its best keys).
    fn score(
        &self,
        table: Vec<f64>,
        at: usize,
        values: usize,
        bytes: &KeyBytes,
        per_byte: f64,
    ) -> (f64, Vec<f64>) {
        let one = Self::from_tables(
            (self.bound, self.cubic),
            vec![0],
            vec![table],
            vec![self.present[at].clone()],
        );
        let per_key = per_byte * (values + bytes.time) as f64;
        let (keys, error) = one.penalised(0, per_key);
        let score = error + per_key * keys.len() as f64 + per_byte * bytes.set as f64;
        (score, one.tables.into_iter().next().unwrap_or_default())
    }

    /// The greedy merge (see the module's head): the groups, each in
    /// order, in order of their first channel.
    fn groups(&self, split: &ChannelKeys, bytes: &KeyBytes, per_byte: f64) -> Vec<Vec<usize>> {
        let channels = self.channel_count();
        let mut live: HashMap<usize, Group> = HashMap::new();
        for c in 0..channels {
            let (score, table) =
                self.score(self.tables[c].clone(), c, bytes.values[c], bytes, per_byte);
            live.insert(
                c,
                Group {
                    members: vec![c],
                    table,
                    values: bytes.values[c],
                    score,
                },
            );
        }
        let pairs = self.neighbours(split);
        let mut group_of: Vec<usize> = (0..channels).collect();
        let mut gains: HashMap<(usize, usize), f64> = HashMap::new();
        let mut next = channels;
        loop {
            let mut best: Option<((usize, usize), f64)> = None;
            let mut candidates: Vec<(usize, usize)> = pairs
                .iter()
                .map(|&(a, b)| {
                    let (x, y) = (group_of[a], group_of[b]);
                    (x.min(y), x.max(y))
                })
                .filter(|(x, y)| x != y)
                .collect();
            candidates.sort_unstable();
            candidates.dedup();
            for pair in candidates {
                let gain = *gains.entry(pair).or_insert_with(|| {
                    let (a, b) = (&live[&pair.0], &live[&pair.1]);
                    let table = a.table.iter().zip(&b.table).map(|(x, y)| x + y).collect();
                    let values = a.values + b.values;
                    let (merged, _) = self.score(table, a.members[0], values, bytes, per_byte);
                    a.score + b.score - merged
                });
                if gain > 0.0 && best.is_none_or(|(_, g)| gain > g) {
                    best = Some((pair, gain));
                }
            }
            let Some(((x, y), _)) = best else { break };
            let (a, b) = (live.remove(&x), live.remove(&y));
            let (Some(a), Some(b)) = (a, b) else { break };
            let table: Vec<f64> = a.table.iter().zip(&b.table).map(|(p, q)| p + q).collect();
            let values = a.values + b.values;
            let mut members = [a.members, b.members].concat();
            members.sort_unstable();
            let (score, table) = self.score(table, members[0], values, bytes, per_byte);
            for &c in &members {
                group_of[c] = next;
            }
            live.insert(
                next,
                Group {
                    members,
                    table,
                    values,
                    score,
                },
            );
            next += 1;
        }
        let mut groups: Vec<Vec<usize>> = live.into_values().map(|g| g.members).collect();
        groups.sort_unstable();
        groups
    }

    /// Pairs of channels that may share keys: each channel and its nearest
    /// channels by the split's key frames (the share of their keys not in
    /// common), among those with samples at the same frames.
    fn neighbours(&self, split: &ChannelKeys) -> Vec<(usize, usize)> {
        let channels = self.channel_count();
        let apart = |a: &[usize], b: &[usize]| {
            let common = a.iter().filter(|f| b.binary_search(f).is_ok()).count();
            1.0 - common as f64 / (a.len() + b.len() - common) as f64
        };
        let mut pairs = Vec::new();
        for c in 0..channels {
            let mut near: Vec<(f64, usize)> = (0..channels)
                .filter(|&d| d != c && self.present[d] == self.present[c])
                .map(|d| (apart(&split.keys[c], &split.keys[d]), d))
                .collect();
            near.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
            pairs.extend(
                near.iter()
                    .take(NEIGHBOURS)
                    .map(|&(_, d)| (c.min(d), c.max(d))),
            );
        }
        pairs.sort_unstable();
        pairs.dedup();
        pairs
    }
}
