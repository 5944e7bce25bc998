//! HTR (Motion Analysis "Hierarchical Translation and Rotation") files, as
//! the thesis shows them (§8.2): a `[Header]` of keywords, the
//! `[SegmentNames&Hierarchy]` as `child parent` pairs (`GLOBAL` for the
//! root), the `[BasePosition]` of each segment (`Tx Ty Tz Rx Ry Rz
//! BoneLength`), then one block `[Segment]` per segment with a row per frame
//! (`Fr Tx Ty Tz Rx Ry Rz SF`), and `[EndOfFile]`. `#` starts a comment.
//!
//! A segment's transform in a frame is its base position's translation
//! plus the frame's, and its base rotation followed by the frame's (both
//! Euler angles in `EulerRotationOrder`, first axis outermost), relative to
//! its parent: the form Motion Analysis' readers use. A segment with no
//! children and a bone length has a tip, a node `<name>_End` at
//! `BoneLength × SF` along `BoneLengthAxis`. `ScaleFactor` scales every
//! translation. Values of 9 000 000 or more are Motion Analysis' mark for a
//! frame without data: in the positions ([`HtrFile::positions`]) that
//! segment's joint and every joint below it are missing in that frame, a
//! gap like any other; the angles ([`HtrFile::articulated`]) hold the
//! nearest good frame, for what cannot carry a gap; a warning says so.
//!
//! No public HTR file was found to test against; the reader is tested on
//! the thesis' own excerpt and on round trips with BVH.

use glam::{DQuat, DVec3};

use crate::articulated::{Articulated, EulerOrder};
use crate::diagnostics::Warning;
use crate::motion::{Motion, Units};

mod read;
pub use read::read;

mod write;
pub use write::{WriteOptions, write, write_with_gaps};

/// The `[Header]` keywords Mokey uses, as read.
#[derive(Clone, Debug, PartialEq)]
pub struct Header {
    pub file_type: String,
    pub data_type: String,
    pub file_version: String,
    pub num_segments: Option<usize>,
    pub num_frames: Option<usize>,
    pub rate_hz: f64,
    pub order: EulerOrder,
    pub units: Units,
    pub degrees: bool,
    /// `GlobalAxisofGravity`: 0 = X, 1 = Y, 2 = Z.
    pub gravity_axis: usize,
    /// `BoneLengthAxis`.
    pub bone_axis: usize,
    pub scale: f64,
}

/// One segment: its parent, base position and bone length.
#[derive(Clone, Debug, PartialEq)]
pub struct Segment {
    pub name: String,
    pub parent: Option<usize>,
    pub base_translation: DVec3,
    /// Base rotation, Euler angles per axis `[x, y, z]` in the file's units.
    pub base_rotation: [f64; 3],
    pub bone_length: f64,
}

/// A segment's values in one frame: `Tx Ty Tz Rx Ry Rz SF`.
pub type FrameValues = [f64; 7];

/// A read HTR file.
#[derive(Clone, Debug, PartialEq)]
pub struct HtrFile {
    pub header: Header,
    /// Parents before children.
    pub segments: Vec<Segment>,
    pub frames: usize,
    /// Segment-major: `values[segment][frame]`.
    pub values: Vec<Vec<FrameValues>>,
    /// The (frame, segment) values that held the no-data mark, held from
    /// the segment's nearest good frame in `values` (the representation
    /// needs a value); in frame order.
    pub held: Vec<(usize, usize)>,
    pub warnings: Vec<Warning>,
}

/// Motion Analysis writes 9999999 for "no data".
const NO_DATA: f64 = 9.0e6;

impl HtrFile {
    /// `figure`'s forward kinematics (from [`HtrFile::articulated`]) with
    /// every joint whose segment, or a segment above it, held the no-data
    /// mark in a frame blanked in that frame: what the file really has.
    #[must_use]
    pub fn positions(&self, figure: &Articulated) -> Motion {
        let motion = figure.forward();
        if self.held.is_empty() {
            return motion;
        }
        let n = figure.joint_count();
        let mut positions = motion.positions().to_vec();
        let mut missing = vec![false; n];
        for frame in self.held.chunk_by(|a, b| a.0 == b.0) {
            let f = frame[0].0;
            missing.fill(false);
            for &(_, k) in frame {
                missing[k] = true;
            }
            // Parents come before children (segments, then their tips).
            for j in 0..n {
                if missing[j] || figure.parents[j].is_some_and(|p| missing[p]) {
                    missing[j] = true;
                    positions[f * n + j] = crate::motion::MISSING;
                }
            }
        }
        motion.with_positions(positions)
    }

    /// The figure: each segment's base-then-frame transform, plus a tip node
    /// `<name>_End` for each leaf segment with a bone length.
    #[must_use]
    pub fn articulated(&self) -> Articulated {
        let h = &self.header;
        let angle = |v: f64| if h.degrees { v.to_radians() } else { v };
        let rot = |r: [f64; 3]| h.order.to_quat([angle(r[0]), angle(r[1]), angle(r[2])]);
        let s = h.scale;
        let mut names: Vec<String> = self.segments.iter().map(|g| g.name.clone()).collect();
        let mut parents: Vec<Option<usize>> = self.segments.iter().map(|g| g.parent).collect();
        let mut rest: Vec<DVec3> = self
            .segments
            .iter()
            .map(|g| g.base_translation * s)
            .collect();
        let mut has_children = vec![false; self.segments.len()];
        for p in parents.iter().flatten() {
            has_children[*p] = true;
        }
        let mut unit = DVec3::ZERO;
        unit[h.bone_axis] = 1.0;
        let tips: Vec<usize> = (0..self.segments.len())
            .filter(|&k| !has_children[k] && self.segments[k].bone_length != 0.0)
            .collect();
        for &k in &tips {
            names.push(format!("{}_End", self.segments[k].name));
            parents.push(Some(k));
            rest.push(unit * self.segments[k].bone_length * s);
        }
        let n = names.len();
        let mut translations = Vec::with_capacity(self.frames * n);
        let mut rotations = Vec::with_capacity(self.frames * n);
        let base_rot: Vec<DQuat> = self.segments.iter().map(|g| rot(g.base_rotation)).collect();
        for f in 0..self.frames {
            for (k, g) in self.segments.iter().enumerate() {
                let v = self.values[k][f];
                translations.push((g.base_translation + DVec3::new(v[0], v[1], v[2])) * s);
                rotations.push(base_rot[k] * rot([v[3], v[4], v[5]]));
            }
            for &k in &tips {
                let sf = self.values[k][f][6];
                translations.push(unit * self.segments[k].bone_length * sf * s);
                rotations.push(DQuat::IDENTITY);
            }
        }
        Articulated {
            names,
            parents,
            rest,
            frames: self.frames,
            rate_hz: h.rate_hz,
            units: h.units.clone(),
            translations,
            rotations,
        }
    }
}
