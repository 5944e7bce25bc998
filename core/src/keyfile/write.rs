//! Writing a key-frame file (version 5): the body's fields in order, the
//! columns as byte planes, DEFLATE at level 1.

use glam::{DQuat, DVec3};

use super::{KeyFile, MAGIC, StoredAnchor, anchor_frame};
use crate::pose::{Pose, Rig, canonical};
use crate::presence::Presence;
use crate::recover::Recovery;

impl KeyFile {
    /// The file's bytes (version 5).
    ///
    /// # Panics
    /// If a centre or a key frame has fewer rotations or lengths than the
    /// rig has nodes (a [`KeyFile`] built by hand; [`KeyFile::new`] and
    /// [`KeyFile::from_bytes`] never make one).
    #[must_use]
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut w = Writer(Vec::new());
        w.timing(
            self.frames,
            self.rate_hz,
            self.first_frame_number,
            self.first_time_secs,
        );
        w.str(&self.units);
        w.str(&self.algorithm);
        w.str(self.recovery.as_str());
        w.str(&self.params);
        let s = &self.rig.skeleton;
        w.rig(&self.rig);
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
        w.frames(self.anchors.iter().map(anchor_frame));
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
            value(&self.centres[r].rotations, &self.centres[r].lengths, c)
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
        if self.recovery == Recovery::Cubic {
            let n = s.len();
            let segments = self.anchors.len().saturating_sub(1);
            let (points, turns) = (&self.tangents.points, &self.tangents.turns);
            if self.rig.local {
                // The root's path (6), then per node its turn (8).
                w.columns32(segments, 6 + n * 8, |r, c| {
                    if c < 6 {
                        return points.get(r).map_or(0.0, |d| d[c / 3][c % 3]);
                    }
                    let (node, part) = ((c - 6) / 8, (c - 6) % 8);
                    turns
                        .get(r * n + node)
                        .map_or(0.0, |d| d[part / 4][part % 4])
                });
            } else {
                w.columns32(segments, n * 6, |r, c| {
                    let (node, part) = (c / 6, c % 6);
                    points
                        .get(r * n + node)
                        .map_or(0.0, |d| d[part / 3][part % 3])
                });
            }
        }
        let mut out = MAGIC.to_vec();
        out.extend_from_slice(&miniz_oxide::deflate::compress_to_vec(&w.0, 1));
        out
    }
}

pub(super) struct Writer(pub(super) Vec<u8>);

impl Writer {
    pub(super) fn u32(&mut self, v: usize) {
        self.0
            .extend_from_slice(&u32::try_from(v).unwrap_or(u32::MAX).to_le_bytes());
    }
    pub(super) fn f64(&mut self, v: f64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    pub(super) fn vec3(&mut self, v: DVec3) {
        for x in v.to_array() {
            self.f64(x);
        }
    }
    /// `u32 frames · f64 rate_hz · i64 first_frame_number · f64
    /// first_time_secs`, what [`super::read::Reader::timing`] reads.
    pub(super) fn timing(
        &mut self,
        frames: usize,
        rate_hz: f64,
        first_number: i64,
        first_secs: f64,
    ) {
        self.u32(frames);
        self.f64(rate_hz);
        self.0.extend_from_slice(&first_number.to_le_bytes());
        self.f64(first_secs);
    }
    /// Frames in order as uvars: the first as it is, then each one's step
    /// past the one before, less one (what [`super::read::Reader::frames`]
    /// reads).
    pub(super) fn frames(&mut self, frames: impl IntoIterator<Item = usize>) {
        let mut previous: Option<usize> = None;
        for f in frames {
            self.uvar(previous.map_or(f, |p| f.saturating_sub(p + 1)));
            previous = Some(f);
        }
    }
    pub(super) fn str(&mut self, s: &str) {
        self.u32(s.len());
        self.0.extend_from_slice(s.as_bytes());
    }
    /// `u32 nodes · u8 rig (0 markers, 1 skeletal) · nodes × (str name ·
    /// i32 parent (−1 root) · 3×f64 reference)`.
    pub(super) fn rig(&mut self, rig: &Rig) {
        let s = &rig.skeleton;
        self.u32(s.len());
        self.0.push(u8::from(rig.local));
        for i in 0..s.len() {
            self.str(&s.names()[i]);
            let parent = s
                .parent(i)
                .map_or(-1i32, |p| i32::try_from(p).unwrap_or(i32::MAX));
            self.0.extend_from_slice(&parent.to_le_bytes());
            self.vec3(rig.reference[i]);
        }
    }
    /// Unsigned LEB128: seven bits a byte, low first, the top bit set on
    /// all but the last.
    pub(super) fn uvar(&mut self, mut v: usize) {
        while v >= 0x80 {
            self.0.push((v as u8 & 0x7f) | 0x80);
            v >>= 7;
        }
        self.0.push(v as u8);
    }
    /// [`Self::columns`] of f32 values (each given as an f64 that is one),
    /// in 4 byte planes.
    pub(super) fn columns32(
        &mut self,
        rows: usize,
        columns: usize,
        value: impl Fn(usize, usize) -> f64,
    ) {
        self.planes(rows, columns, 4, |r, c| {
            u64::from((value(r, c) as f32).to_bits())
        });
    }
    /// A `rows × columns` table of f64, column after column, each column
    /// as its 8 byte planes (see the module's documentation).
    pub(super) fn columns(
        &mut self,
        rows: usize,
        columns: usize,
        value: impl Fn(usize, usize) -> f64,
    ) {
        self.planes(rows, columns, 8, |r, c| value(r, c).to_bits());
    }
    /// A table of `width`-byte values (the low bytes of `bits`), column
    /// after column, each as its `width` byte planes.
    fn planes(
        &mut self,
        rows: usize,
        columns: usize,
        width: usize,
        bits: impl Fn(usize, usize) -> u64,
    ) {
        if rows == 0 {
            return;
        }
        let start = self.0.len();
        self.0.resize(start + rows * columns * width, 0);
        let mut row = vec![0u64; rows];
        for (c, column) in self.0[start..].chunks_exact_mut(rows * width).enumerate() {
            for (r, b) in row.iter_mut().enumerate() {
                *b = bits(r, c);
            }
            // Plane by plane, each written in order.
            for (p, plane) in column.chunks_exact_mut(rows).enumerate() {
                for (byte, b) in plane.iter_mut().zip(&row) {
                    *byte = (b >> (8 * p)) as u8;
                }
            }
        }
    }
}
