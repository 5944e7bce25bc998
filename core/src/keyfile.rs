//! The key-frame file (SPEC §10): everything recovery needs and nothing
//! else — the rig (names, tree, reference directions), the timing, the
//! algorithm and its parameters, the anchors and the cluster centres.
//!
//! Layout (version 2; version 1 files, from before the skeletal mode, still
//! read): the 8 bytes `MOKEYKF2`, then a DEFLATE stream (RFC 1951, raw) of
//! a little-endian body:
//!
//! ```text
//! u32 frames · f64 rate_hz · i64 first_frame_number · f64 first_time_secs
//! str units · str algorithm · str recovery · str params ("key=value;…")
//! u32 nodes · u8 rig (0 markers: world swings; 1 skeletal: local
//!     rotations; absent in version 1) ·
//!     nodes × (str name · i32 parent (−1 root) · 3×f64 reference)
//! u32 centres · centres × nodes × (3×f64 rotation xyz · f64 length)
//! u32 anchors · anchors × (u32 frame · u8 kind · 3×f64 root ·
//!     kind 0 (key): nodes × (3×f64 rotation xyz · f64 length)
//!     kind 1 (reference): u32 centre)
//! str = u32 byte length · UTF-8
//! ```
//!
//! Rotations are stored with w ≥ 0 and w left out (w = √(1 − x² − y² − z²)).
//! Values are f64, not quantised: recovery from the file equals recovery in
//! memory bit for bit, because the in-memory path goes through the same
//! [`KeyFile`] values, and there is no second source of error to explain.
//! Binary rather than JSON because the payload is the point (JSON would
//! spell each f64 in ~20 bytes); DEFLATE recovers the redundancy of
//! repeated lengths and slowly varying rotations.

use glam::{DQuat, DVec3};

use crate::extract::{FrameKind, Selection};
use crate::pose::{Pose, Poses, Rig, canonical};
use crate::recover::{Anchor, AnchorRef, Recovery};
use crate::report::ParseError;
use crate::skeleton::{Skeleton, SkeletonSource};

const MAGIC: &[u8; 8] = b"MOKEYKF2";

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
    pub centres: Vec<(Vec<DQuat>, Vec<f64>)>,
    pub anchors: Vec<StoredAnchor>,
}

/// A rotation as the file holds it: w ≥ 0, w recomputed from x, y, z.
#[must_use]
#[inline]
fn stored(q: DQuat) -> DQuat {
    let q = canonical(q);
    let w = (1.0 - q.x * q.x - q.y * q.y - q.z * q.z).max(0.0).sqrt();
    DQuat::from_xyzw(q.x, q.y, q.z, w)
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
                (
                    centre.rotations.iter().map(|q| stored(*q)).collect(),
                    centre.lengths.clone(),
                )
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
        Self {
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
        }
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
                    let (rotations, lengths) = &self.centres[*centre];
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
        crate::recover::recover_views(&self.rig, self.frames, &self.anchor_views(), self.recovery)
    }

    /// [`KeyFile::recover`], handing `each(frame, positions)` every frame
    /// as it is written, in order.
    pub fn recover_each(&self, each: impl FnMut(usize, &[DVec3])) -> Vec<DVec3> {
        crate::recover::recover_views_each(
            &self.rig,
            self.frames,
            &self.anchor_views(),
            self.recovery,
            each,
        )
    }

    /// The file's bytes.
    #[must_use]
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut w = Writer(Vec::new());
        w.u32(self.frames);
        w.f64(self.rate_hz);
        w.0.extend_from_slice(&self.first_frame_number.to_le_bytes());
        w.f64(self.first_time_secs);
        w.str(&self.units);
        w.str(&self.algorithm);
        w.str(self.recovery.as_str());
        w.str(&self.params);
        let s = &self.rig.skeleton;
        w.u32(s.len());
        w.0.push(u8::from(self.rig.local));
        for i in 0..s.len() {
            w.str(&s.names()[i]);
            let parent = s
                .parent(i)
                .map_or(-1i32, |p| i32::try_from(p).unwrap_or(i32::MAX));
            w.0.extend_from_slice(&parent.to_le_bytes());
            w.vec3(self.rig.reference[i]);
        }
        w.u32(self.centres.len());
        for (rotations, lengths) in &self.centres {
            for (q, l) in rotations.iter().zip(lengths) {
                w.rotation(*q);
                w.f64(*l);
            }
        }
        w.u32(self.anchors.len());
        for a in &self.anchors {
            match a {
                StoredAnchor::Key { frame, pose } => {
                    w.u32(*frame);
                    w.0.push(0);
                    w.vec3(pose.root);
                    for (q, l) in pose.rotations.iter().zip(&pose.lengths) {
                        w.rotation(*q);
                        w.f64(*l);
                    }
                }
                StoredAnchor::Reference {
                    frame,
                    root,
                    centre,
                } => {
                    w.u32(*frame);
                    w.0.push(1);
                    w.vec3(*root);
                    w.u32(*centre);
                }
            }
        }
        let mut out = MAGIC.to_vec();
        out.extend_from_slice(&miniz_oxide::deflate::compress_to_vec(&w.0, 1));
        out
    }

    /// Reads a key-frame file.
    ///
    /// # Errors
    /// Not a Mokey key-frame file, a version this build does not read, or a
    /// body cut short or inconsistent, with the byte offset into the
    /// decompressed body.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, ParseError> {
        let err = |offset: usize, message: String| ParseError {
            location: crate::report::Location::Byte(offset as u64),
            message,
        };
        if bytes.len() < 8 || &bytes[..7] != b"MOKEYKF" {
            return Err(err(
                0,
                "not a Mokey key-frame file (expected `MOKEYKF2`)".to_owned(),
            ));
        }
        let version = bytes[7];
        if !matches!(version, b'1' | b'2') {
            return Err(err(
                7,
                format!(
                    "key-frame file version {} is not one this build reads (1, 2)",
                    char::from(version)
                ),
            ));
        }
        let body = miniz_oxide::inflate::decompress_to_vec_with_limit(&bytes[8..], 1 << 30)
            .map_err(|e| err(8, format!("the compressed body does not inflate: {e:?}")))?;
        let mut r = Reader {
            bytes: &body,
            pos: 0,
        };
        let frames = r.u32()?;
        let rate_hz = r.f64()?;
        let first_frame_number = i64::from_le_bytes(r.take(8)?.try_into().map_err(|_| r.cut())?);
        let first_time_secs = r.f64()?;
        let units = r.str()?;
        let algorithm = r.str()?;
        let recovery_at = r.pos;
        let recovery_name = r.str()?;
        let recovery = Recovery::from_name(&recovery_name)
            .ok_or_else(|| err(recovery_at, format!("unknown recovery {recovery_name:?}")))?;
        let params = r.str()?;
        let nodes = r.u32()?;
        let local = if version == b'1' {
            false
        } else {
            let at = r.pos;
            match r.take(1)?[0] {
                0 => false,
                1 => true,
                other => {
                    return Err(err(
                        at,
                        format!("unknown rig kind {other} (expected 0 or 1)"),
                    ));
                }
            }
        };
        let mut names = Vec::with_capacity(nodes.min(1 << 16));
        let mut parents = Vec::with_capacity(nodes.min(1 << 16));
        let mut reference = Vec::with_capacity(nodes.min(1 << 16));
        for _ in 0..nodes {
            names.push(r.str()?);
            let at = r.pos;
            let p = i32::from_le_bytes(r.take(4)?.try_into().map_err(|_| r.cut())?);
            parents.push(match p {
                -1 => None,
                p if p >= 0 && (p as usize) < nodes => Some(p as usize),
                _ => {
                    return Err(err(
                        at,
                        format!("parent index {p} out of range for {nodes} nodes"),
                    ));
                }
            });
            reference.push(r.vec3()?);
        }
        // A recovery holds frames × nodes positions: refuse what no capture
        // is (and what would exhaust memory) before allocating it.
        if frames.saturating_mul(nodes.max(1)) > 1 << 31 {
            return Err(err(
                0,
                format!("{frames} frames × {nodes} nodes is more than a key-frame file can hold"),
            ));
        }
        let skeleton = Skeleton::from_parents(names, parents, SkeletonSource::File)
            .map_err(|e| err(r.pos, format!("the tree is not valid: {e}")))?;
        let count = r.u32()?;
        let mut centres = Vec::with_capacity(count.min(1 << 16));
        for _ in 0..count {
            let mut rotations = Vec::with_capacity(nodes);
            let mut lengths = Vec::with_capacity(nodes);
            for _ in 0..nodes {
                rotations.push(r.rotation()?);
                lengths.push(r.f64()?);
            }
            centres.push((rotations, lengths));
        }
        let count = r.u32()?;
        let mut anchors = Vec::with_capacity(count.min(1 << 20));
        let mut last: Option<usize> = None;
        for _ in 0..count {
            let at = r.pos;
            let frame = r.u32()?;
            if frame >= frames || last.is_some_and(|l| frame <= l) {
                return Err(err(
                    at,
                    format!("anchor frame {frame} is out of order or past {frames} frames"),
                ));
            }
            last = Some(frame);
            let kind_at = r.pos;
            let kind = r.take(1)?[0];
            let root = r.vec3()?;
            anchors.push(match kind {
                0 => {
                    let mut rotations = Vec::with_capacity(nodes);
                    let mut lengths = Vec::with_capacity(nodes);
                    for _ in 0..nodes {
                        rotations.push(r.rotation()?);
                        lengths.push(r.f64()?);
                    }
                    StoredAnchor::Key {
                        frame,
                        pose: Pose {
                            root,
                            rotations,
                            lengths,
                        },
                    }
                }
                1 => {
                    let c_at = r.pos;
                    let centre = r.u32()?;
                    if centre >= centres.len() {
                        return Err(err(
                            c_at,
                            format!("centre {centre} out of range ({} centres)", centres.len()),
                        ));
                    }
                    StoredAnchor::Reference {
                        frame,
                        root,
                        centre,
                    }
                }
                k => return Err(err(kind_at, format!("unknown anchor kind {k}"))),
            });
        }
        if anchors.first().is_none_or(|a| anchor_frame(a) != 0)
            || anchors.last().is_none_or(|a| anchor_frame(a) + 1 != frames)
        {
            return Err(err(
                r.pos,
                "the anchors must start at the first frame and end at the last".to_owned(),
            ));
        }
        if r.pos != body.len() {
            return Err(err(
                r.pos,
                format!("{} bytes after the last anchor", body.len() - r.pos),
            ));
        }
        Ok(Self {
            frames,
            rate_hz,
            first_frame_number,
            first_time_secs,
            units,
            algorithm,
            recovery,
            params,
            rig: Rig {
                skeleton,
                reference,
                local,
            },
            centres,
            anchors,
        })
    }
}

fn anchor_frame(a: &StoredAnchor) -> usize {
    match a {
        StoredAnchor::Key { frame, .. } | StoredAnchor::Reference { frame, .. } => *frame,
    }
}

struct Writer(Vec<u8>);

impl Writer {
    fn u32(&mut self, v: usize) {
        self.0
            .extend_from_slice(&u32::try_from(v).unwrap_or(u32::MAX).to_le_bytes());
    }
    fn f64(&mut self, v: f64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn vec3(&mut self, v: DVec3) {
        for x in v.to_array() {
            self.f64(x);
        }
    }
    fn rotation(&mut self, q: DQuat) {
        let q = canonical(q);
        for x in [q.x, q.y, q.z] {
            self.f64(x);
        }
    }
    fn str(&mut self, s: &str) {
        self.u32(s.len());
        self.0.extend_from_slice(s.as_bytes());
    }
}

struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    fn cut(&self) -> ParseError {
        ParseError {
            location: crate::report::Location::Byte(self.pos as u64),
            message: "the key-frame file ends too early".to_owned(),
        }
    }
    fn take(&mut self, n: usize) -> Result<&'a [u8], ParseError> {
        let end = self
            .pos
            .checked_add(n)
            .filter(|&e| e <= self.bytes.len())
            .ok_or_else(|| self.cut())?;
        let s = &self.bytes[self.pos..end];
        self.pos = end;
        Ok(s)
    }
    fn u32(&mut self) -> Result<usize, ParseError> {
        let b = self.take(4)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize)
    }
    fn f64(&mut self) -> Result<f64, ParseError> {
        let b = self.take(8)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(b);
        Ok(f64::from_le_bytes(a))
    }
    fn vec3(&mut self) -> Result<DVec3, ParseError> {
        Ok(DVec3::new(self.f64()?, self.f64()?, self.f64()?))
    }
    fn rotation(&mut self) -> Result<DQuat, ParseError> {
        let (x, y, z) = (self.f64()?, self.f64()?, self.f64()?);
        Ok(stored(DQuat::from_xyzw(x, y, z, 0.0)))
    }
    fn str(&mut self) -> Result<String, ParseError> {
        let n = self.u32()?;
        let at = self.pos;
        let b = self.take(n)?;
        String::from_utf8(b.to_vec()).map_err(|_| ParseError {
            location: crate::report::Location::Byte(at as u64),
            message: "a name is not UTF-8".to_owned(),
        })
    }
}
