//! The key-frame file (SPEC §10): everything recovery needs and nothing
//! else — the rig (names, tree, reference directions), the timing, the
//! algorithm and its parameters, the anchors and the cluster centres.
//!
//! Layout (version 5; versions 1 to 4 still read): the 8 bytes
//! `MOKEYKF5`, then a DEFLATE stream (RFC 1951, raw, level 1) of a
//! little-endian body:
//!
//! ```text
//! u32 frames · f64 rate_hz · i64 first_frame_number · f64 first_time_secs
//! str units · str algorithm · str recovery · str params ("key=value;…")
//! u32 nodes · u8 rig (0 markers: world swings; 1 skeletal: local
//!     rotations) · nodes × (str name · i32 parent (−1 root) · 3×f64 reference)
//! u32 centres · u32 anchors · u32 key anchors
//! anchors × uvar (frame − previous anchor's frame − 1; the first: its frame)
//! anchors × u8 kind (0 key, 1 reference)
//! reference anchors × uvar centre
//! f64 columns, each as 8 byte planes (byte 0 of every value, then byte 1,
//!     …, byte 7, each value little-endian), one column after another:
//!     anchors' roots: x, y, z over the anchors;
//!     centres: per node, rotation x, y, z and length, over the centres;
//!     key anchors: per node, rotation x, y, z and length, over the keys.
//! uvar runs · runs × uvar length: the source's presence mask over the
//!     frames × nodes samples, frame-major, as alternating runs of present
//!     and missing samples, present first (see [`crate::presence`])
//! cubic recovery only: f32 columns, each as 4 byte planes, over the
//!     segments (anchors − 1) ([`crate::cubic`]): on a marker rig, per
//!     node, the out-tangent offset's x, y, z then the in-tangent's; on a
//!     skeletal rig, the root path's out and in offsets (x, y, z each),
//!     then per node the rotation's out and in offsets (x, y, z, w each)
//! str = u32 byte length · UTF-8;  uvar = unsigned LEB128
//! ```
//!
//! Version 4 is version 5 without the tangents (it had no cubic recovery).
//!
//! Version 3 is version 4 without the presence mask: it cannot say which
//! samples the source lacked, so a recovery from it writes every sample
//! (and says so).
//!
//! Version 2 stored each anchor whole, one after another: `u32 centres ·
//! centres × nodes × (3×f64 rotation xyz · f64 length) · u32 anchors ·
//! anchors × (u32 frame · u8 kind · 3×f64 root · kind 0: nodes × (3×f64
//! rotation xyz · f64 length); kind 1: u32 centre)`. Version 1 is version 2
//! without the rig byte (marker rigs only).
//!
//! Why columns of byte planes: an f64's sign, exponent and top mantissa
//! bytes barely change from one root (or centre, or key frame) to the next,
//! and its low bytes are noise. Interleaved, DEFLATE sees noise everywhere;
//! in planes, the slow bytes are long runs it squeezes to nearly nothing.
//! On Cluster 4 at 3° over 10 478 frames of a repeated walk the file is
//! 301 KB in version 2 and 201 KB in version 3, and it is written faster
//! (less for DEFLATE to search), see `docs/benchmarks.md`.
//!
//! Rotations are stored with w ≥ 0 and w left out (w = √(1 − x² − y² − z²)).
//! Values are f64, not quantised: recovery from the file equals recovery in
//! memory bit for bit, because the in-memory path goes through the same
//! [`KeyFile`] values, and there is no second source of error to explain.
//! Binary rather than JSON because the payload is the point (JSON would
//! spell each f64 in ~20 bytes); DEFLATE recovers the redundancy of
//! repeated lengths and slowly varying rotations.

use glam::{DQuat, DVec3};

use crate::cubic::Fitted;
use crate::extract::{Centre, FrameKind, Selection};
use crate::pose::{Pose, Poses, Rig, canonical};
use crate::presence::Presence;
use crate::recover::{Anchor, AnchorRef, Recovery};
use crate::skeleton::SkeletonSource;

mod channels;
mod joints;
mod read;
mod write;

pub use channels::{CHANNEL_MAGIC, ChannelFile};
pub use joints::{JOINT_MAGIC, JointFile};

const MAGIC: &[u8; 8] = b"MOKEYKF5";

/// An anchor as stored.
#[derive(Clone, Debug, PartialEq)]
pub enum StoredAnchor {
    Key {
        frame: usize,
        pose: Pose,
    },
    Reference {
        frame: usize,
        root: DVec3,
        centre: usize,
    },
}

/// A decoded (or about to be encoded) key-frame file.
#[derive(Clone, Debug, PartialEq)]
pub struct KeyFile {
    pub frames: usize,
    pub rate_hz: f64,
    pub first_frame_number: i64,
    pub first_time_secs: f64,
    pub units: String,
    pub algorithm: String,
    pub recovery: Recovery,
    pub params: String,
    pub rig: Rig,
    /// Per centre: rotations and lengths per node.
    pub centres: Vec<Centre>,
    pub anchors: Vec<StoredAnchor>,
    /// Which samples the source had (version 4); `None` for files of
    /// versions 1 to 3, which did not record it.
    pub presence: Option<Presence>,
    /// Cubic recovery: each segment's tangent offsets (f32 values;
    /// [`crate::cubic::Fitted`]); empty for the other recoveries.
    pub tangents: Fitted,
}

/// A rotation as the file holds it: w ≥ 0, w recomputed from x, y, z.
#[must_use]
#[inline]
fn stored(q: DQuat) -> DQuat {
    let q = canonical(q);
    let w = (1.0 - q.x * q.x - q.y * q.y - q.z * q.z).max(0.0).sqrt();
    DQuat::from_xyzw(q.x, q.y, q.z, w)
}

pub(crate) fn anchor_frame(a: &StoredAnchor) -> usize {
    match a {
        StoredAnchor::Key { frame, .. } | StoredAnchor::Reference { frame, .. } => *frame,
    }
}

impl KeyFile {
    /// The file for a selection. Values go through the stored form, so what
    /// recovers from this equals what recovers from its bytes.
    #[must_use]
    #[expect(
        clippy::too_many_arguments,
        reason = "one constructor for the whole header"
    )]
    pub fn new(
        poses: &Poses,
        selection: &Selection,
        first_frame_number: i64,
        first_time_secs: f64,
        units: &str,
        algorithm: &str,
        recovery: Recovery,
        params: &str,
    ) -> Self {
        let used: Vec<usize> = {
            let mut u: Vec<usize> = selection
                .kinds
                .iter()
                .filter_map(|k| match k {
                    FrameKind::Reference { cluster } => Some(*cluster),
                    _ => None,
                })
                .collect();
            u.sort_unstable();
            u.dedup();
            u
        };
        // Only centres that a reference frame points to are stored.
        let centres = used
            .iter()
            .map(|&c| {
                let centre = &selection.centres[c];
                Centre {
                    rotations: centre.rotations.iter().map(|q| stored(*q)).collect(),
                    lengths: centre.lengths.clone(),
                }
            })
            .collect();
        let anchors = selection
            .kinds
            .iter()
            .enumerate()
            .filter_map(|(f, k)| match k {
                FrameKind::Key { .. } => {
                    let mut pose = poses.pose(f);
                    for q in &mut pose.rotations {
                        *q = stored(*q);
                    }
                    Some(StoredAnchor::Key { frame: f, pose })
                }
                FrameKind::Reference { cluster } => Some(StoredAnchor::Reference {
                    frame: f,
                    root: poses.root_path()[f],
                    centre: used.binary_search(cluster).unwrap_or(0),
                }),
                FrameKind::Interpolated => None,
            })
            .collect();
        let mut file = Self {
            frames: poses.frame_count(),
            rate_hz: poses.rate_hz(),
            first_frame_number,
            first_time_secs,
            units: units.to_owned(),
            algorithm: algorithm.to_owned(),
            recovery,
            params: params.to_owned(),
            rig: {
                let mut rig = poses.rig().clone();
                // What the file says of its tree: that it came with the file.
                rig.skeleton.source = SkeletonSource::File;
                rig
            },
            centres,
            anchors,
            presence: Some(poses.presence()),
            tangents: Fitted::default(),
        };
        if recovery == Recovery::Cubic {
            // Between the anchors as stored: what recovery from the file
            // passes through.
            file.tangents = crate::cubic::fit(poses, &file.anchor_views());
        }
        file
    }

    /// Bytes a recovery of every frame holds (frames × nodes positions):
    /// what a caller checks against its memory limit before
    /// [`KeyFile::recover`].
    #[must_use]
    pub fn recovery_bytes(&self) -> u64 {
        (self.frames as u64)
            .saturating_mul(self.rig.node_count() as u64)
            .saturating_mul(size_of::<DVec3>() as u64)
    }

    /// [`KeyFile::recover`] with a sample only where the source had one
    /// (the rest blank); every sample for a file that did not record its
    /// mask (versions 1 to 3).
    #[must_use]
    pub fn recover_as_source(&self) -> Vec<DVec3> {
        let mut positions = self.recover();
        if let Some(mask) = &self.presence {
            mask.blank(&mut positions);
        }
        positions
    }

    /// The anchors recovery passes through.
    #[must_use]
    pub fn anchors(&self) -> Vec<Anchor> {
        self.anchor_views()
            .iter()
            .map(AnchorRef::to_anchor)
            .collect()
    }

    /// The anchors, borrowed: a reference frame's pose is its centre's.
    fn anchor_views(&self) -> Vec<AnchorRef<'_>> {
        self.anchors
            .iter()
            .map(|a| match a {
                StoredAnchor::Key { frame, pose } => AnchorRef {
                    frame: *frame,
                    root: pose.root,
                    rotations: &pose.rotations,
                    lengths: &pose.lengths,
                },
                StoredAnchor::Reference {
                    frame,
                    root,
                    centre,
                } => {
                    let Centre { rotations, lengths } = &self.centres[*centre];
                    AnchorRef {
                        frame: *frame,
                        root: *root,
                        rotations,
                        lengths,
                    }
                }
            })
            .collect()
    }

    /// Counts of key and reference frames.
    #[must_use]
    pub fn counts(&self) -> (usize, usize) {
        let keys = self
            .anchors
            .iter()
            .filter(|a| matches!(a, StoredAnchor::Key { .. }))
            .count();
        (keys, self.anchors.len() - keys)
    }

    /// The recovered motion, frame-major positions in the file's units.
    #[must_use]
    pub fn recover(&self) -> Vec<DVec3> {
        crate::recover::recover_views(
            &self.rig,
            self.frames,
            &self.anchor_views(),
            self.recovery,
            &self.tangents,
        )
    }

    /// [`KeyFile::recover`], handing `each(frame, positions)` every frame
    /// as it is written, in order.
    pub fn recover_each(&self, each: impl FnMut(usize, &[DVec3])) -> Vec<DVec3> {
        crate::recover::recover_views_each(
            &self.rig,
            self.frames,
            &self.anchor_views(),
            self.recovery,
            &self.tangents,
            each,
        )
    }
}
