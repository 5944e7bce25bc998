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
use crate::pose::{Poses, reconstruct};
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
    let rig = poses.rig();
    if !rig.local {
        return Err(JointChannelsError::NotSkeletal);
    }
    if recovery == Recovery::Linear {
        return Err(JointChannelsError::Recovery);
    }
    let cubic = recovery == Recovery::Cubic;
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
    let bound = bound.clamp(1, frames.saturating_sub(1).max(1));
    let mm = poses.mm_per_unit();
    // Each joint's lever at each frame: its descendants' summed distance.
    let mut below: Vec<Vec<usize>> = vec![Vec::new(); n];
    for node in 0..n {
        let mut p = skeleton.parent(node);
        while let Some(a) = p {
            below[a].push(node);
            p = skeleton.parent(a);
        }
    }
    let mut tables = Vec::with_capacity(n + 1);
    for j in 0..n {
        let lever: Vec<f64> = (0..frames)
            .map(|f| {
                let x = poses.original(f);
                below[j]
                    .iter()
                    .map(|&d| (x[d] - x[j]).length())
                    .sum::<f64>()
            })
            .collect();
        tables.push(rotation_costs(
            &rotations(poses, j),
            &lever,
            bound,
            mm,
            cubic,
        ));
    }
    // The path's distance from the source's, times the node count (every
    // node moves with it).
    let mut path = segment_costs(poses.root_path(), cubic, bound, mm);
    for c in &mut path {
        *c *= n as f64;
    }
    tables.push(path);
    let all: Vec<usize> = (0..frames).collect();
    Ok(ChannelTables::from_tables(
        (bound, cubic),
        (0..=n).collect(),
        tables,
        vec![all; n + 1],
    ))
}

/// Joint `j`'s local rotation at every frame.
fn rotations(poses: &Poses, j: usize) -> Vec<DQuat> {
    (0..poses.frame_count())
        .map(|f| poses.rotations(f)[j])
        .collect()
}

/// A skeleton's per-channel keys with what its recovery needs between
/// them: for cubic, each segment's fitted offsets (on the source's signs,
/// each segment's end on its start's side).
#[derive(Clone, Debug)]
pub struct JointCurves {
    pub recovery: Recovery,
    /// Channel `j < n` joint `j`'s rotation, channel `n` the root's path.
    pub keys: ChannelKeys,
    /// Cubic: per joint, its segments' turns; empty for slerp.
    pub turns: Vec<Vec<Turn>>,
    /// Cubic: the root path's segments' tangents; empty for slerp.
    pub path: Vec<Tangents>,
}

impl JointCurves {
    /// The curves through `keys` (channels as [`joint_tables`] numbers
    /// them) under `recovery`: for cubic, every segment's offsets fitted
    /// to the source's frames inside.
    #[must_use]
    pub fn fit(poses: &Poses, keys: ChannelKeys, recovery: Recovery) -> Self {
        let n = poses.node_count();
        let (mut turns, mut path) = (Vec::new(), Vec::new());
        if recovery == Recovery::Cubic {
            turns = (0..n)
                .map(|j| {
                    let q = rotations(poses, j);
                    keys.keys[j]
                        .windows(2)
                        .map(|w| fit_turn(&q, w[0], w[1]))
                        .collect()
                })
                .collect();
            let x = poses.root_path();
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
            keys,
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
    /// after frame), the bones at the first frame's lengths.
    #[must_use]
    pub fn positions(&self, poses: &Poses) -> Vec<DVec3> {
        let frames = poses.frame_count();
        let n = poses.node_count();
        let cubic = self.recovery == Recovery::Cubic;
        // Per joint, its rotation at every frame, segment by segment.
        let mut turned = vec![DQuat::IDENTITY; frames * n];
        for j in 0..n {
            let q = rotations(poses, j);
            for (s, w) in self.keys.keys[j].windows(2).enumerate() {
                let (a, b) = (w[0], w[1]);
                let (qa, qb) = rotation_ends(q[a], q[b]);
                let inv = 1.0 / (b - a) as f64;
                for t in a..=b {
                    let u = (t - a) as f64 * inv;
                    turned[t * n + j] = if t == a || t == b {
                        q[t]
                    } else if cubic {
                        rotation_at(qa, qb, &self.turns[j][s], u)
                    } else {
                        quat::slerp(q[a], q[b], u)
                    };
                }
            }
        }
        let x = poses.root_path();
        let mut root = x.to_vec();
        for (s, w) in self.keys.keys[n].windows(2).enumerate() {
            let (a, b) = (w[0], w[1]);
            let inv = 1.0 / (b - a) as f64;
            for (t, r) in root.iter_mut().enumerate().take(b).skip(a + 1) {
                let u = (t - a) as f64 * inv;
                let d = self.path.get(s).copied().unwrap_or([DVec3::ZERO; 2]);
                *r = at(x[a], x[b], &d, u);
            }
        }
        let lengths = poses.lengths(0);
        let mut out = vec![DVec3::ZERO; frames * n];
        for (f, chunk) in out.chunks_exact_mut(n.max(1)).enumerate().take(frames) {
            reconstruct(
                poses.rig(),
                root[f],
                &turned[f * n..(f + 1) * n],
                lengths,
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
