//! Per-channel keys on a skeleton (issue 29, part 1, the skeletal mode):
//! each joint's local rotation its own key frames (slerp between them),
//! the root's path its own (lerp), one budget shared, as a glTF player
//! plays a joint tree.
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

use glam::{DQuat, DVec3};

use super::ChannelTables;
use crate::pose::Poses;
use crate::quat;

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
}

/// Relative change of a bone's length over the take still taken as fixed.
const LENGTH_TOLERANCE: f64 = 1e-9;

/// The channels of a skeleton: channel `j < n` is joint `j`'s rotation,
/// channel `n` the root's path. Each channel's table as
/// [`ChannelTables`] keeps it, segments up to `bound` frames.
///
/// # Errors
/// Not a skeletal take, or a bone whose length changes.
pub fn joint_tables(poses: &Poses, bound: usize) -> Result<ChannelTables, JointChannelsError> {
    let rig = poses.rig();
    if !rig.local {
        return Err(JointChannelsError::NotSkeletal);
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
        let q: Vec<DQuat> = (0..frames).map(|f| poses.rotations(f)[j]).collect();
        tables.push(rotation_costs(&q, &lever, bound, mm));
    }
    let roots: Vec<DVec3> = poses.root_path().to_vec();
    tables.push(path_costs(&roots, n as f64, bound, mm));
    let all: Vec<usize> = (0..frames).collect();
    Ok(ChannelTables::from_tables(
        bound,
        (0..=n).collect(),
        tables,
        vec![all; n + 1],
    ))
}

/// The angle (radians) between two rotations.
#[inline]
fn angle(a: DQuat, b: DQuat) -> f64 {
    let d = a.dot(b).abs().min(1.0);
    2.0 * d.acos()
}

/// A rotation channel's segment costs: the slerp's angle from each frame
/// strictly inside, times the frame's lever, summed (mm).
fn rotation_costs(q: &[DQuat], lever: &[f64], bound: usize, mm: f64) -> Vec<f64> {
    let frames = q.len();
    let mut costs = vec![f64::INFINITY; frames * bound];
    for a in 0..frames {
        for b in a + 1..=(a + bound).min(frames.saturating_sub(1)) {
            let inv = 1.0 / (b - a) as f64;
            let total: f64 = (a + 1..b)
                .map(|t| {
                    let s = quat::slerp(q[a], q[b], (t - a) as f64 * inv);
                    angle(s, q[t]) * lever[t]
                })
                .sum();
            costs[a * bound + (b - a - 1)] = total * mm;
        }
    }
    costs
}

/// The root path's segment costs: the chord's distance from each frame
/// strictly inside, times `weight` (every node moves with it), summed (mm).
fn path_costs(x: &[DVec3], weight: f64, bound: usize, mm: f64) -> Vec<f64> {
    let frames = x.len();
    let mut costs = vec![f64::INFINITY; frames * bound];
    for a in 0..frames {
        for b in a + 1..=(a + bound).min(frames.saturating_sub(1)) {
            let inv = 1.0 / (b - a) as f64;
            let total: f64 = (a + 1..b)
                .map(|t| (x[a].lerp(x[b], (t - a) as f64 * inv) - x[t]).length())
                .sum();
            costs[a * bound + (b - a - 1)] = total * weight * mm;
        }
    }
    costs
}
