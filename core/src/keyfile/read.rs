//! Reading a key-frame file, every version (1 to 5), each field checked
//! against the bytes left and the counts before it, errors at the byte
//! offset into the decompressed body.

use glam::{DQuat, DVec3, DVec4};

use super::{KeyFile, StoredAnchor, anchor_frame, stored};
use crate::cubic::Fitted;
use crate::diagnostics::ParseError;
use crate::extract::Centre;
use crate::pose::{Pose, Rig};
use crate::presence::Presence;
use crate::recover::Recovery;
use crate::skeleton::{Skeleton, SkeletonSource};

impl KeyFile {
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
                "not a Mokey key-frame file (expected `MOKEYKF5`)".to_owned(),
            ));
        }
        let version = bytes[7];
        if !matches!(version, b'1'..=b'5') {
            return Err(err(
                7,
                format!(
                    "key-frame file version {} is not one this build reads (1 to 5)",
                    char::from(version)
                ),
            ));
        }
        let body = inflate(bytes)?;
        let mut r = Reader {
            bytes: &body,
            pos: 0,
        };
        let (frames, rate_hz, first_frame_number, first_time_secs) = r.timing()?;
        let units = r.str()?;
        let algorithm = r.str()?;
        let recovery_at = r.pos;
        let recovery_name = r.str()?;
        let recovery = Recovery::from_name(&recovery_name)
            .ok_or_else(|| err(recovery_at, format!("unknown recovery {recovery_name:?}")))?;
        let params = r.str()?;
        let rig = r.rig(version != b'1')?;
        let (nodes, local) = (rig.skeleton.len(), rig.local);
        // A recovery holds frames × nodes positions: refuse what no capture
        // is (and what would exhaust memory) before allocating it.
        if frames.saturating_mul(nodes.max(1)) > 1 << 31 {
            return Err(err(
                0,
                format!("{frames} frames × {nodes} nodes is more than a key-frame file can hold"),
            ));
        }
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
        let mut tangents = Fitted::default();
        if recovery == Recovery::Cubic {
            if version < b'5' {
                return Err(err(
                    recovery_at,
                    format!(
                        "cubic recovery in a version {} file, which cannot hold its tangents",
                        char::from(version)
                    ),
                ));
            }
            let segments = anchors.len().saturating_sub(1);
            let at = r.pos;
            let width = if local { 6 + nodes * 8 } else { nodes * 6 };
            let values = r.columns32(segments, width)?;
            if let Some(i) = values.iter().position(|v| !v.is_finite()) {
                return Err(err(at, format!("tangent value {i} is not a finite number")));
            }
            let pair3 = |v: &[f64]| [DVec3::new(v[0], v[1], v[2]), DVec3::new(v[3], v[4], v[5])];
            if local {
                for row in values.chunks_exact(width) {
                    tangents.points.push(pair3(&row[..6]));
                    tangents.turns.extend(row[6..].chunks_exact(8).map(|v| {
                        [
                            DVec4::new(v[0], v[1], v[2], v[3]),
                            DVec4::new(v[4], v[5], v[6], v[7]),
                        ]
                    }));
                }
            } else {
                tangents.points = values.chunks_exact(6).map(pair3).collect();
            }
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
            rig,
            centres,
            anchors,
            presence,
            tangents,
        })
    }
}

/// Version 4's presence mask: its runs, each checked against the bytes
/// left and the samples they must cover.
pub(super) fn presence(
    r: &mut Reader<'_>,
    frames: usize,
    nodes: usize,
) -> Result<Presence, ParseError> {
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
pub(super) fn records_v2(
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
                let Centre { rotations, lengths } = r.pose(nodes)?;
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
pub(super) fn columns_v3(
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
        let (rotations, lengths) = row
            .chunks_exact(4)
            .map(|v| (stored(DQuat::from_xyzw(v[0], v[1], v[2], 0.0)), v[3]))
            .unzip();
        Centre { rotations, lengths }
    };
    let centres: Vec<Centre> = if per_pose == 0 {
        vec![
            Centre {
                rotations: Vec::new(),
                lengths: Vec::new(),
            };
            centre_count
        ]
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
                let Centre { rotations, lengths } = key_rows.next().map_or_else(
                    || Centre {
                        rotations: vec![],
                        lengths: vec![],
                    },
                    pose,
                );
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

/// The body after a file's 8-byte magic, inflated.
pub(super) fn inflate(bytes: &[u8]) -> Result<Vec<u8>, ParseError> {
    miniz_oxide::inflate::decompress_to_vec_with_limit(&bytes[8..], 1 << 30)
        .map_err(|e| err(8, format!("the compressed body does not inflate: {e:?}")))
}

/// An error at a byte of the decompressed body.
pub(super) fn err(offset: usize, message: String) -> ParseError {
    ParseError {
        location: crate::diagnostics::Location::Byte(offset as u64),
        message,
    }
}

pub(super) struct Reader<'a> {
    pub(super) bytes: &'a [u8],
    pub(super) pos: usize,
}

impl<'a> Reader<'a> {
    /// Both files' first fields: the frame count, the rate (a positive
    /// number), the first frame number (frame numbers that do not
    /// overflow) and the first frame's time (a number).
    pub(super) fn timing(&mut self) -> Result<(usize, f64, i64, f64), ParseError> {
        let frames = self.u32()?;
        let rate_at = self.pos;
        let rate_hz = self.f64()?;
        if !(rate_hz.is_finite() && rate_hz > 0.0) {
            return Err(err(
                rate_at,
                format!("the frame rate {rate_hz} Hz is not a positive number"),
            ));
        }
        let number_at = self.pos;
        let first_frame_number =
            i64::from_le_bytes(self.take(8)?.try_into().map_err(|_| self.cut())?);
        if first_frame_number.checked_add(frames as i64).is_none() {
            return Err(err(
                number_at,
                format!("frame numbers from {first_frame_number} over {frames} frames overflow"),
            ));
        }
        let time_at = self.pos;
        let first_time_secs = self.f64()?;
        if !first_time_secs.is_finite() {
            return Err(err(
                time_at,
                format!("the first frame's time {first_time_secs} s is not a number"),
            ));
        }
        Ok((frames, rate_hz, first_frame_number, first_time_secs))
    }

    pub(super) fn left(&self) -> usize {
        self.bytes.len() - self.pos
    }
    pub(super) fn cut(&self) -> ParseError {
        err(self.pos, "the key-frame file ends too early".to_owned())
    }
    pub(super) fn take(&mut self, n: usize) -> Result<&'a [u8], ParseError> {
        let end = self
            .pos
            .checked_add(n)
            .filter(|&e| e <= self.bytes.len())
            .ok_or_else(|| self.cut())?;
        let s = &self.bytes[self.pos..end];
        self.pos = end;
        Ok(s)
    }
    pub(super) fn u32(&mut self) -> Result<usize, ParseError> {
        let b = self.take(4)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize)
    }
    pub(super) fn f64(&mut self) -> Result<f64, ParseError> {
        let b = self.take(8)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(b);
        Ok(f64::from_le_bytes(a))
    }
    pub(super) fn vec3(&mut self) -> Result<DVec3, ParseError> {
        Ok(DVec3::new(self.f64()?, self.f64()?, self.f64()?))
    }
    pub(super) fn rotation(&mut self) -> Result<DQuat, ParseError> {
        let (x, y, z) = (self.f64()?, self.f64()?, self.f64()?);
        Ok(stored(DQuat::from_xyzw(x, y, z, 0.0)))
    }
    pub(super) fn uvar(&mut self) -> Result<usize, ParseError> {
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
    pub(super) fn columns(&mut self, rows: usize, columns: usize) -> Result<Vec<f64>, ParseError> {
        self.planes::<8>(rows, columns, f64::from_le_bytes)
    }
    /// [`Writer::columns32`]' table (f32 in 4 byte planes), widened to f64.
    pub(super) fn columns32(
        &mut self,
        rows: usize,
        columns: usize,
    ) -> Result<Vec<f64>, ParseError> {
        self.planes::<4>(rows, columns, |b| f64::from(f32::from_le_bytes(b)))
    }
    /// A table of `W`-byte values, column after column, each as its `W`
    /// byte planes, read row after row through `value`.
    fn planes<const W: usize>(
        &mut self,
        rows: usize,
        columns: usize,
        value: impl Fn([u8; W]) -> f64,
    ) -> Result<Vec<f64>, ParseError> {
        let bytes = rows
            .checked_mul(columns)
            .and_then(|v| v.checked_mul(W))
            .ok_or_else(|| self.cut())?;
        let planes = self.take(bytes)?;
        let mut out = vec![0.0; rows * columns];
        if rows == 0 {
            return Ok(out);
        }
        for (c, column) in planes.chunks_exact(rows * W).enumerate() {
            for r in 0..rows {
                let mut b = [0u8; W];
                for (p, byte) in b.iter_mut().enumerate() {
                    *byte = column[p * rows + r];
                }
                out[r * columns + c] = value(b);
            }
        }
        Ok(out)
    }
    /// Version 2's pose without its root: per node, rotation x, y, z and length.
    pub(super) fn pose(&mut self, nodes: usize) -> Result<Centre, ParseError> {
        let mut rotations = Vec::with_capacity(nodes);
        let mut lengths = Vec::with_capacity(nodes);
        for _ in 0..nodes {
            rotations.push(self.rotation()?);
            lengths.push(self.f64()?);
        }
        Ok(Centre { rotations, lengths })
    }
    /// A rig as [`super::write::Writer::rig`] writes it; without `kind`
    /// (version 1 of the key-frame file) the rig byte is absent and the rig
    /// is a marker rig.
    pub(super) fn rig(&mut self, kind: bool) -> Result<Rig, ParseError> {
        let nodes_at = self.pos;
        let nodes = self.u32()?;
        // Every node takes 32 bytes at least (name length, parent, reference).
        if nodes > self.left() / 32 {
            return Err(err(
                nodes_at,
                format!(
                    "{nodes} nodes announced, but only {} bytes follow",
                    self.left()
                ),
            ));
        }
        let local = if kind {
            let at = self.pos;
            match self.take(1)?[0] {
                0 => false,
                1 => true,
                other => {
                    return Err(err(
                        at,
                        format!("unknown rig kind {other} (expected 0 or 1)"),
                    ));
                }
            }
        } else {
            false
        };
        let mut names = Vec::with_capacity(nodes);
        let mut parents = Vec::with_capacity(nodes);
        let mut reference = Vec::with_capacity(nodes);
        for _ in 0..nodes {
            names.push(self.str()?);
            let at = self.pos;
            let p = i32::from_le_bytes(self.take(4)?.try_into().map_err(|_| self.cut())?);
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
            reference.push(self.vec3()?);
        }
        let skeleton = Skeleton::from_parents(names, parents, SkeletonSource::File)
            .map_err(|e| err(self.pos, format!("the tree is not valid: {e}")))?;
        Ok(Rig {
            skeleton,
            reference,
            local,
        })
    }
    /// `count` frames as [`super::write::Writer::frames`] writes them, each
    /// below `frames`.
    pub(super) fn frames(&mut self, count: usize, frames: usize) -> Result<Vec<usize>, ParseError> {
        let mut out: Vec<usize> = Vec::with_capacity(count.min(self.left()));
        for _ in 0..count {
            let at = self.pos;
            let step = self.uvar()?;
            let frame = out
                .last()
                .map_or(Some(step), |&p| p.checked_add(step + 1))
                .filter(|&f| f < frames)
                .ok_or_else(|| err(at, format!("a key past the take's {frames} frames")))?;
            out.push(frame);
        }
        Ok(out)
    }

    pub(super) fn str(&mut self) -> Result<String, ParseError> {
        let n = self.u32()?;
        let at = self.pos;
        let b = self.take(n)?;
        String::from_utf8(b.to_vec()).map_err(|_| err(at, "a name is not UTF-8".to_owned()))
    }
}
