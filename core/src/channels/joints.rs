//! Per-channel keys on a skeleton (issue 29, part 1, the skeletal mode):
//! each joint's local rotation its own key frames, the root's path its
//! own, one budget shared, as a glTF player plays a joint tree. Between
//! keys, slerp (and lerp for the path), or cubic by glTF's rule: Hermite
//! on the quaternion's components, normalised, its two offsets fitted by
//! least squares to the joint's rotations inside, as the pose key frames'
//! cubic recovery fits them ([`crate::cubic::TreeCurve`]), and a Hermite
//! path for the root.
//!
//! A joint's error is not its own: a rotation off by δ at a joint moves
//! every node below it by at most δ times its distance from the joint. So
//! a rotation channel's cost at a frame is the angle between the slerp and
//! the source's rotation times that lever (the summed distances, at that
//! frame, of the joint's descendants from it), and the root path's cost is
//! its distance times the node count: each an upper bound of what the
//! channel adds to the frame's summed node error, to first order, so the
//! split minimises a bound on the total. The error Mokey reports is the
//! file's, played back and measured as every recovery is.
//!
//! Bones of fixed length only (a BVH's offsets): a length that changes
//! would be a channel of its own.

use glam::{DQuat, DVec3, DVec4};

use super::{ChannelKeys, ChannelTables, segment_costs};
use crate::cubic::{Normal, Tangents, Turn, at, fit_turn, rotation_at, rotation_ends};
use crate::pose::{Poses, Rig, reconstruct};
use crate::quat;
use crate::recover::Recovery;

/// Why a skeleton cannot have per-channel keys.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum JointChannelsError {
    #[error(
        "a skeleton's per-channel keys need bones of fixed length; bone {0} changes length over the take"
    )]
    Lengths(String),
    #[error(
        "per-channel keys on a skeleton are its local rotations: this take is not in the skeletal mode"
    )]
    NotSkeletal,
    #[error(
        "a skeleton's per-channel keys are recovered by slerp or cubic (its rotations); linear recovers positions"
    )]
    Recovery,
}

/// Relative change of a bone's length over the take still taken as fixed.
const LENGTH_TOLERANCE: f64 = 1e-9;

/// The channels of a skeleton: channel `j < n` is joint `j`'s rotation,
/// channel `n` the root's path. Each channel's table as
/// [`ChannelTables`] keeps it, segments up to `bound` frames, under
/// `recovery` (slerp or cubic).
///
/// # Errors
/// Not a skeletal take, linear recovery, or a bone whose length changes.
pub fn joint_tables(
    poses: &Poses,
    bound: usize,
    recovery: Recovery,
) -> Result<ChannelTables, JointChannelsError> {
    let mut builder = JointTablesBuilder::new(poses, bound, recovery)?;
    while !builder.step(poses) {}
    Ok(builder.finish(poses))
}

/// [`joint_tables`] a channel at a time, so that a caller that must answer
/// between steps (the app's engine) can.
#[derive(Debug)]
pub struct JointTablesBuilder {
    bound: usize,
    cubic: bool,
    mm: f64,
    /// Per joint, the nodes below it.
    below: Vec<Vec<usize>>,
    tables: Vec<Vec<f64>>,
}

impl JointTablesBuilder {
    /// The builder for `poses` (nothing computed yet).
    ///
    /// # Errors
    /// Not a skeletal take, linear recovery, or a bone whose length changes.
    pub fn new(
        poses: &Poses,
        bound: usize,
        recovery: Recovery,
    ) -> Result<Self, JointChannelsError> {
        let rig = poses.rig();
        if !rig.local {
            return Err(JointChannelsError::NotSkeletal);
        }
        if recovery == Recovery::Linear {
            return Err(JointChannelsError::Recovery);
        }
        let frames = poses.frame_count();
        let n = poses.node_count();
        let skeleton = &rig.skeleton;
        let first = poses.lengths(0);
        for f in 1..frames {
            for (k, (&l, &l0)) in poses.lengths(f).iter().zip(first).enumerate() {
                if (l - l0).abs() > LENGTH_TOLERANCE * l0.abs().max(1.0) {
                    return Err(JointChannelsError::Lengths(skeleton.names()[k].clone()));
                }
            }
        }
        // Each joint's lever at each frame: its descendants' summed distance.
        let mut below: Vec<Vec<usize>> = vec![Vec::new(); n];
        for node in 0..n {
            let mut p = skeleton.parent(node);
            while let Some(a) = p {
                below[a].push(node);
                p = skeleton.parent(a);
            }
        }
        Ok(Self {
            bound: bound.clamp(1, frames.saturating_sub(1).max(1)),
            cubic: recovery == Recovery::Cubic,
            mm: poses.mm_per_unit(),
            below,
            tables: Vec::with_capacity(n + 1),
        })
    }

    /// Adds the next channel's table; whether every channel is in.
    pub fn step(&mut self, poses: &Poses) -> bool {
        let n = self.below.len();
        let (bound, mm, cubic) = (self.bound, self.mm, self.cubic);
        let j = self.tables.len();
        if j < n {
            let lever: Vec<f64> = (0..poses.frame_count())
                .map(|f| {
                    let x = poses.original(f);
                    self.below[j]
                        .iter()
                        .map(|&d| (x[d] - x[j]).length())
                        .sum::<f64>()
                })
                .collect();
            let q = joint_rotations(poses, j);
            self.tables
                .push(rotation_costs(&q, &lever, bound, mm, cubic));
        } else if j == n {
            // The path's distance from the source's, times the node count
            // (every node moves with it).
            let mut path = segment_costs(poses.root_path(), cubic, bound, mm);
            for c in &mut path {
                *c *= n as f64;
            }
            self.tables.push(path);
        }
        self.tables.len() > n
    }

    /// The segment bound (frames) and recovery (cubic or not) it builds
    /// for.
    #[must_use]
    pub fn built_for(&self) -> (usize, bool) {
        (self.bound, self.cubic)
    }

    /// The share of channels done.
    #[must_use]
    pub fn progress(&self) -> f64 {
        self.tables.len() as f64 / (self.below.len() + 1) as f64
    }

    /// The tables (every channel stepped in first).
    #[must_use]
    pub fn finish(mut self, poses: &Poses) -> ChannelTables {
        while !self.step(poses) {}
        let channels = self.tables.len();
        let all: Vec<usize> = (0..poses.frame_count()).collect();
        ChannelTables::from_tables(
            (self.bound, self.cubic),
            (0..channels).collect(),
            self.tables,
            vec![all; channels],
        )
    }
}

/// Joint `j`'s local rotation at every frame.
fn joint_rotations(poses: &Poses, j: usize) -> Vec<DQuat> {
    (0..poses.frame_count())
        .map(|f| poses.rotations(f)[j])
        .collect()
}

/// A skeleton's per-channel keys with everything its recovery needs: the
/// rig, the bones' lengths, each channel's values at its keys and, for
/// cubic, each segment's fitted offsets (on the stored values' signs, each
/// segment's end taken on its start's side). The per-joint key file holds
/// exactly this, so recovery from it equals recovery in memory.
#[derive(Clone, Debug, PartialEq)]
pub struct JointCurves {
    pub recovery: Recovery,
    pub frames: usize,
    pub rig: Rig,
    /// Each bone's length (fixed over the take).
    pub lengths: Vec<f64>,
    /// Channel `j < n` joint `j`'s rotation, channel `n` the root's path.
    pub keys: ChannelKeys,
    /// Per joint, its local rotation at each of its keys.
    pub rotations: Vec<Vec<DQuat>>,
    /// The root's position at each of its keys.
    pub roots: Vec<DVec3>,
    /// Cubic: per joint, its segments' turns; empty for slerp.
    pub turns: Vec<Vec<Turn>>,
    /// Cubic: the root path's segments' tangents; empty for slerp.
    pub path: Vec<Tangents>,
}

impl JointCurves {
    /// The curves through `keys` (channels as [`joint_tables`] numbers
    /// them) on `poses` under `recovery`: the source's values at the keys
    /// and, for cubic, every segment's offsets fitted to the source's
    /// frames inside.
    #[must_use]
    pub fn fit(poses: &Poses, keys: ChannelKeys, recovery: Recovery) -> Self {
        let n = poses.node_count();
        let x = poses.root_path();
        let rotations: Vec<Vec<DQuat>> = (0..n)
            .map(|j| {
                keys.keys[j]
                    .iter()
                    .map(|&f| poses.rotations(f)[j])
                    .collect()
            })
            .collect();
        let roots = keys.keys[n].iter().map(|&f| x[f]).collect();
        let (mut turns, mut path) = (Vec::new(), Vec::new());
        if recovery == Recovery::Cubic {
            turns = (0..n)
                .map(|j| {
                    let q = joint_rotations(poses, j);
                    keys.keys[j]
                        .windows(2)
                        .map(|w| fit_turn(&q, w[0], w[1]))
                        .collect()
                })
                .collect();
            path = keys.keys[n]
                .windows(2)
                .map(|w| {
                    let (a, b) = (w[0], w[1]);
                    let mut normal = Normal::<DVec3>::default();
                    let inv = 1.0 / (b - a) as f64;
                    for (t, &o) in x.iter().enumerate().take(b).skip(a + 1) {
                        let u = (t - a) as f64 * inv;
                        normal.add(u, x[a].lerp(x[b], u), o);
                    }
                    normal.solve()
                })
                .collect();
        }
        Self {
            recovery,
            frames: poses.frame_count(),
            rig: poses.rig().clone(),
            lengths: poses.lengths(0).to_vec(),
            keys,
            rotations,
            roots,
            turns,
            path,
        }
    }

    /// Keys over every channel.
    #[must_use]
    pub fn total_keys(&self) -> usize {
        self.keys.total_keys()
    }

    /// The recovered take: every node's position at every frame (frame
    /// after frame).
    #[must_use]
    pub fn positions(&self) -> Vec<DVec3> {
        let frames = self.frames;
        let n = self.rig.node_count();
        let cubic = self.recovery == Recovery::Cubic;
        // Per joint, its rotation at every frame, segment by segment.
        let mut turned = vec![DQuat::IDENTITY; frames * n];
        for j in 0..n {
            let (keys, q) = (&self.keys.keys[j], &self.rotations[j]);
            for (s, w) in keys.windows(2).enumerate() {
                let (a, b) = (w[0], w[1]);
                let (qa, qb) = rotation_ends(q[s], q[s + 1]);
                let inv = 1.0 / (b - a) as f64;
                turned[a * n + j] = q[s];
                turned[b * n + j] = q[s + 1];
                for t in a + 1..b {
                    let u = (t - a) as f64 * inv;
                    turned[t * n + j] = if cubic {
                        rotation_at(qa, qb, &self.turns[j][s], u)
                    } else {
                        quat::slerp(q[s], q[s + 1], u)
                    };
                }
            }
            if let ([f], [r]) = (keys.as_slice(), q.as_slice()) {
                turned[f * n + j] = *r;
            }
        }
        let mut root = vec![DVec3::ZERO; frames];
        let keys = &self.keys.keys[n];
        for (s, w) in keys.windows(2).enumerate() {
            let (a, b) = (w[0], w[1]);
            let (xa, xb) = (self.roots[s], self.roots[s + 1]);
            let d = self.path.get(s).copied().unwrap_or([DVec3::ZERO; 2]);
            let inv = 1.0 / (b - a) as f64;
            for (t, r) in root.iter_mut().enumerate().take(b + 1).skip(a) {
                let u = (t - a) as f64 * inv;
                *r = at(xa, xb, &d, u);
            }
            root[a] = xa;
            root[b] = xb;
        }
        if let ([f], [r]) = (keys.as_slice(), self.roots.as_slice()) {
            root[*f] = *r;
        }
        let mut out = vec![DVec3::ZERO; frames * n];
        for (f, chunk) in out.chunks_exact_mut(n.max(1)).enumerate().take(frames) {
            reconstruct(
                &self.rig,
                root[f],
                &turned[f * n..(f + 1) * n],
                &self.lengths,
                chunk,
            );
        }
        out
    }
}

/// The angle (radians) between two rotations.
#[inline]
fn angle(a: DQuat, b: DQuat) -> f64 {
    let d = a.dot(b).abs().min(1.0);
    2.0 * d.acos()
}

/// A rotation channel's segment costs: the angle of the recovery (slerp,
/// or the fitted Hermite turn) from each frame strictly inside, times the
/// frame's lever, summed (mm).
fn rotation_costs(q: &[DQuat], lever: &[f64], bound: usize, mm: f64, cubic: bool) -> Vec<f64> {
    let frames = q.len();
    let mut costs = vec![f64::INFINITY; frames * bound];
    for a in 0..frames {
        for b in a + 1..=(a + bound).min(frames.saturating_sub(1)) {
            let inv = 1.0 / (b - a) as f64;
            let (qa, qb) = rotation_ends(q[a], q[b]);
            let turn = if cubic {
                fit_turn(q, a, b)
            } else {
                [DVec4::ZERO; 2]
            };
            let total: f64 = (a + 1..b)
                .map(|t| {
                    let u = (t - a) as f64 * inv;
                    let s = if cubic {
                        rotation_at(qa, qb, &turn, u)
                    } else {
                        quat::slerp(q[a], q[b], u)
                    };
                    angle(s, q[t]) * lever[t]
                })
                .sum();
            costs[a * bound + (b - a - 1)] = total * mm;
        }
    }
    costs
}
