//! The key-frame file (SPEC §10): everything recovery needs and nothing
//! else — the rig (names, tree, reference directions), the timing, the
//! algorithm and its parameters, the anchors and the cluster centres.
//!
//! Layout (version 4; versions 1 to 3 still read): the 8 bytes
//! `MOKEYKF4`, then a DEFLATE stream (RFC 1951, raw, level 1) of a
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
//! str = u32 byte length · UTF-8;  uvar = unsigned LEB128
//! ```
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

use crate::extract::{FrameKind, Selection};
use crate::pose::{Pose, Poses, Rig, canonical};
use crate::presence::Presence;
use crate::recover::{Anchor, AnchorRef, Recovery};
use crate::report::ParseError;
use crate::skeleton::{Skeleton, SkeletonSource};

const MAGIC: &[u8; 8] = b"MOKEYKF4";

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
    /// Which samples the source had (version 4); `None` for files of
    /// versions 1 to 3, which did not record it.
    pub presence: Option<Presence>,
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
            presence: Some(poses.presence()),
        }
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

    /// The file's bytes (version 4).
    ///
    /// # Panics
    /// If a centre or a key frame has fewer rotations or lengths than the
    /// rig has nodes (a [`KeyFile`] built by hand; [`KeyFile::new`] and
    /// [`KeyFile::from_bytes`] never make one).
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
        let keys: Vec<&Pose> = self
            .anchors
            .iter()
            .filter_map(|a| match a {
                StoredAnchor::Key { pose, .. } => Some(pose),
                StoredAnchor::Reference { .. } => None,
            })
            .collect();
        w.u32(self.centres.len());
        w.u32(self.anchors.len());
        w.u32(keys.len());
        let mut previous: Option<usize> = None;
        for a in &self.anchors {
            let frame = anchor_frame(a);
            w.uvar(previous.map_or(frame, |p| frame.saturating_sub(p + 1)));
            previous = Some(frame);
        }
        for a in &self.anchors {
            w.0.push(match a {
                StoredAnchor::Key { .. } => 0,
                StoredAnchor::Reference { .. } => 1,
            });
        }
        for a in &self.anchors {
            if let StoredAnchor::Reference { centre, .. } = a {
                w.uvar(*centre);
            }
        }
        let roots: Vec<DVec3> = self
            .anchors
            .iter()
            .map(|a| match a {
                StoredAnchor::Key { pose, .. } => pose.root,
                StoredAnchor::Reference { root, .. } => *root,
            })
            .collect();
        w.columns(roots.len(), 3, |r, c| roots[r][c]);
        // Per node: rotation x, y, z (w ≥ 0 left out) and length.
        let value = |rotations: &[DQuat], lengths: &[f64], column: usize| {
            let (node, part) = (column / 4, column % 4);
            let q = canonical(rotations[node]);
            [q.x, q.y, q.z, lengths[node]][part]
        };
        let columns = s.len() * 4;
        w.columns(self.centres.len(), columns, |r, c| {
            value(&self.centres[r].0, &self.centres[r].1, c)
        });
        w.columns(keys.len(), columns, |r, c| {
            value(&keys[r].rotations, &keys[r].lengths, c)
        });
        let full = Presence::all(self.frames, s.len());
        let presence = self.presence.as_ref().unwrap_or(&full);
        w.uvar(presence.runs().len());
        for &run in presence.runs() {
            w.uvar(run);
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
        if bytes.len() < 8 || &bytes[..7] != b"MOKEYKF" {
            return Err(err(
                0,
                "not a Mokey key-frame file (expected `MOKEYKF4`)".to_owned(),
            ));
        }
        let version = bytes[7];
        if !matches!(version, b'1'..=b'4') {
            return Err(err(
                7,
                format!(
                    "key-frame file version {} is not one this build reads (1 to 4)",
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
        let rate_at = r.pos;
        let rate_hz = r.f64()?;
        if !(rate_hz.is_finite() && rate_hz > 0.0) {
            return Err(err(
                rate_at,
                format!("the frame rate {rate_hz} Hz is not a positive number"),
            ));
        }
        let number_at = r.pos;
        let first_frame_number = i64::from_le_bytes(r.take(8)?.try_into().map_err(|_| r.cut())?);
        if first_frame_number.checked_add(frames as i64).is_none() {
            return Err(err(
                number_at,
                format!("frame numbers from {first_frame_number} over {frames} frames overflow"),
            ));
        }
        let time_at = r.pos;
        let first_time_secs = r.f64()?;
        if !first_time_secs.is_finite() {
            return Err(err(
                time_at,
                format!("the first frame's time {first_time_secs} s is not a number"),
            ));
        }
        let units = r.str()?;
        let algorithm = r.str()?;
        let recovery_at = r.pos;
        let recovery_name = r.str()?;
        let recovery = Recovery::from_name(&recovery_name)
            .ok_or_else(|| err(recovery_at, format!("unknown recovery {recovery_name:?}")))?;
        let params = r.str()?;
        let nodes_at = r.pos;
        let nodes = r.u32()?;
        // Every node takes 32 bytes at least (name length, parent, reference).
        if nodes > r.left() / 32 {
            return Err(err(
                nodes_at,
                format!(
                    "{nodes} nodes announced, but only {} bytes follow",
                    r.left()
                ),
            ));
        }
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
        let (centres, anchors) = if version >= b'3' {
            columns_v3(&mut r, frames, nodes)?
        } else {
            records_v2(&mut r, frames, nodes)?
        };
        let presence = if version >= b'4' {
            Some(presence(&mut r, frames, nodes)?)
        } else {
            None
        };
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
            presence,
        })
    }
}

/// Version 4's presence mask: its runs, each checked against the bytes
/// left and the samples they must cover.
fn presence(r: &mut Reader<'_>, frames: usize, nodes: usize) -> Result<Presence, ParseError> {
    let at = r.pos;
    let count = r.uvar()?;
    // Every run takes a byte at least.
    if count > r.left() {
        return Err(err(
            at,
            format!(
                "{count} presence runs announced, but only {} bytes follow",
                r.left()
            ),
        ));
    }
    let mut runs = Vec::with_capacity(count);
    for _ in 0..count {
        runs.push(r.uvar()?);
    }
    Presence::from_runs(frames, nodes, runs).map_err(|e| err(at, e))
}

/// Centres and anchors in versions 1 and 2: each whole, one after another.
fn records_v2(
    r: &mut Reader<'_>,
    frames: usize,
    nodes: usize,
) -> Result<(Vec<Centre>, Vec<StoredAnchor>), ParseError> {
    let count = r.u32()?;
    let mut centres = Vec::with_capacity(count.min(1 << 16));
    for _ in 0..count {
        centres.push(r.pose(nodes)?);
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
                let (rotations, lengths) = r.pose(nodes)?;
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
    Ok((centres, anchors))
}

/// Centres and anchors in version 3: the anchors' frames, kinds and
/// centres, then every f64 in columns of byte planes.
fn columns_v3(
    r: &mut Reader<'_>,
    frames: usize,
    nodes: usize,
) -> Result<(Vec<Centre>, Vec<StoredAnchor>), ParseError> {
    let centre_count = r.u32()?;
    let anchor_count = r.u32()?;
    let key_count_at = r.pos;
    let key_count = r.u32()?;
    // Every anchor takes a byte at least (its kind): refuse counts the
    // body cannot hold before allocating for them.
    if anchor_count > r.bytes.len() - r.pos || centre_count > r.bytes.len() - r.pos {
        return Err(r.cut());
    }
    let mut anchor_frames = Vec::with_capacity(anchor_count);
    let mut previous: Option<usize> = None;
    for _ in 0..anchor_count {
        let at = r.pos;
        let gap = r.uvar()?;
        let frame = previous.map_or(Some(gap), |p| p.checked_add(gap)?.checked_add(1));
        match frame {
            Some(f) if f < frames => {
                anchor_frames.push(f);
                previous = Some(f);
            }
            _ => {
                return Err(err(
                    at,
                    format!("an anchor frame past the file's {frames} frames"),
                ));
            }
        }
    }
    let kinds_at = r.pos;
    let kinds = r.take(anchor_count)?;
    if let Some(i) = kinds.iter().position(|&k| k > 1) {
        return Err(err(
            kinds_at + i,
            format!("unknown anchor kind {}", kinds[i]),
        ));
    }
    let keys = kinds.iter().filter(|&&k| k == 0).count();
    if keys != key_count {
        return Err(err(
            key_count_at,
            format!("{key_count} key anchors announced, {keys} marked"),
        ));
    }
    let mut centre_of = Vec::with_capacity(anchor_count - keys);
    for _ in keys..anchor_count {
        let at = r.pos;
        let centre = r.uvar()?;
        if centre >= centre_count {
            return Err(err(
                at,
                format!("centre {centre} out of range ({centre_count} centres)"),
            ));
        }
        centre_of.push(centre);
    }
    let roots = r.columns(anchor_count, 3)?;
    let per_pose = nodes.checked_mul(4).ok_or_else(|| r.cut())?;
    let centre_values = r.columns(centre_count, per_pose)?;
    let key_values = r.columns(keys, per_pose)?;
    // A pose from its row of values: per node, rotation x, y, z and length.
    let pose = |row: &[f64]| -> Centre {
        row.chunks_exact(4)
            .map(|v| (stored(DQuat::from_xyzw(v[0], v[1], v[2], 0.0)), v[3]))
            .unzip()
    };
    let centres: Vec<Centre> = if per_pose == 0 {
        vec![(Vec::new(), Vec::new()); centre_count]
    } else {
        centre_values.chunks_exact(per_pose).map(pose).collect()
    };
    let mut key_rows = key_values.chunks_exact(per_pose.max(1));
    let mut centre_of = centre_of.into_iter();
    let anchors = anchor_frames
        .iter()
        .zip(kinds)
        .zip(roots.chunks_exact(3))
        .map(|((&frame, &kind), root)| {
            let root = DVec3::new(root[0], root[1], root[2]);
            if kind == 0 {
                let (rotations, lengths) = key_rows.next().map_or_else(|| (vec![], vec![]), pose);
                StoredAnchor::Key {
                    frame,
                    pose: Pose {
                        root,
                        rotations,
                        lengths,
                    },
                }
            } else {
                StoredAnchor::Reference {
                    frame,
                    root,
                    centre: centre_of.next().unwrap_or(0),
                }
            }
        })
        .collect();
    Ok((centres, anchors))
}

/// A centre as stored: rotations and lengths per node.
type Centre = (Vec<DQuat>, Vec<f64>);

/// An error at a byte of the decompressed body.
fn err(offset: usize, message: String) -> ParseError {
    ParseError {
        location: crate::report::Location::Byte(offset as u64),
        message,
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
    fn str(&mut self, s: &str) {
        self.u32(s.len());
        self.0.extend_from_slice(s.as_bytes());
    }
    /// Unsigned LEB128: seven bits a byte, low first, the top bit set on
    /// all but the last.
    fn uvar(&mut self, mut v: usize) {
        while v >= 0x80 {
            self.0.push((v as u8 & 0x7f) | 0x80);
            v >>= 7;
        }
        self.0.push(v as u8);
    }
    /// A `rows × columns` table of f64, column after column, each column
    /// as its 8 byte planes (see the module's documentation).
    fn columns(&mut self, rows: usize, columns: usize, value: impl Fn(usize, usize) -> f64) {
        if rows == 0 {
            return;
        }
        let start = self.0.len();
        self.0.resize(start + rows * columns * 8, 0);
        let mut bits = vec![0u64; rows];
        for (c, column) in self.0[start..].chunks_exact_mut(rows * 8).enumerate() {
            for (r, b) in bits.iter_mut().enumerate() {
                *b = value(r, c).to_bits();
            }
            // Plane by plane, each written in order.
            for (p, plane) in column.chunks_exact_mut(rows).enumerate() {
                for (byte, b) in plane.iter_mut().zip(&bits) {
                    *byte = (b >> (8 * p)) as u8;
                }
            }
        }
    }
}

struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    fn left(&self) -> usize {
        self.bytes.len() - self.pos
    }
    fn cut(&self) -> ParseError {
        err(self.pos, "the key-frame file ends too early".to_owned())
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
    fn uvar(&mut self) -> Result<usize, ParseError> {
        let at = self.pos;
        let mut v = 0usize;
        for shift in (0..64).step_by(7) {
            let b = self.take(1)?[0];
            let part = usize::from(b & 0x7f);
            if shift > 0 && part.leading_zeros() < shift as u32 {
                break;
            }
            v |= part << shift;
            if b & 0x80 == 0 {
                return Ok(v);
            }
        }
        Err(err(
            at,
            "a variable-length number does not fit 64 bits".to_owned(),
        ))
    }
    /// [`Writer::columns`]' table, row after row.
    fn columns(&mut self, rows: usize, columns: usize) -> Result<Vec<f64>, ParseError> {
        let bytes = rows
            .checked_mul(columns)
            .and_then(|v| v.checked_mul(8))
            .ok_or_else(|| self.cut())?;
        let planes = self.take(bytes)?;
        let mut out = vec![0.0; rows * columns];
        if rows == 0 {
            return Ok(out);
        }
        for (c, column) in planes.chunks_exact(rows * 8).enumerate() {
            for r in 0..rows {
                let mut b = [0u8; 8];
                for (p, byte) in b.iter_mut().enumerate() {
                    *byte = column[p * rows + r];
                }
                out[r * columns + c] = f64::from_le_bytes(b);
            }
        }
        Ok(out)
    }
    /// Version 2's pose: per node, rotation x, y, z and length.
    fn pose(&mut self, nodes: usize) -> Result<Centre, ParseError> {
        let mut rotations = Vec::with_capacity(nodes);
        let mut lengths = Vec::with_capacity(nodes);
        for _ in 0..nodes {
            rotations.push(self.rotation()?);
            lengths.push(self.f64()?);
        }
        Ok((rotations, lengths))
    }
    fn str(&mut self) -> Result<String, ParseError> {
        let n = self.u32()?;
        let at = self.pos;
        let b = self.take(n)?;
        String::from_utf8(b.to_vec()).map_err(|_| err(at, "a name is not UTF-8".to_owned()))
    }
}
