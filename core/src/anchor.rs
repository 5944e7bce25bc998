//! Anchors: the frames a recovery passes through exactly (key frames at
//! their own pose, reference frames at their cluster's centre), owned or
//! borrowed. Every recovery (`recover`, `cubic`) and the key-frame file
//! speak of them.

use glam::{DQuat, DVec3};

use crate::pose::Pose;

/// A frame the recovery passes through exactly.
#[derive(Clone, Debug, PartialEq)]
pub struct Anchor {
    pub frame: usize,
    pub pose: Pose,
}

impl Anchor {
    /// The anchor, borrowed.
    #[must_use]
    pub fn view(&self) -> AnchorRef<'_> {
        AnchorRef {
            frame: self.frame,
            root: self.pose.root,
            rotations: &self.pose.rotations,
            lengths: &self.pose.lengths,
        }
    }
}

/// An [`Anchor`] whose pose lives elsewhere (a key-frame file's centre,
/// shared by its reference frames), so recovery copies no pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AnchorRef<'a> {
    pub frame: usize,
    /// The root's position (file units).
    pub root: DVec3,
    /// Per node.
    pub rotations: &'a [DQuat],
    /// Per node.
    pub lengths: &'a [f64],
}

impl AnchorRef<'_> {
    /// The anchor with its pose copied out.
    #[must_use]
    pub fn to_anchor(&self) -> Anchor {
        Anchor {
            frame: self.frame,
            pose: Pose {
                root: self.root,
                rotations: self.rotations.to_vec(),
                lengths: self.lengths.to_vec(),
            },
        }
    }
}
