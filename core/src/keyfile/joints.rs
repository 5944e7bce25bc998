//! The per-joint key file (issue 29, part 2, the skeletal mode): a
//! skeleton's per-channel keys, each joint's local rotation and the root's
//! path at their own key frames, and for cubic recovery each segment's
//! fitted offsets: everything [`JointCurves`] recovers from, so recovery
//! from the file equals recovery in memory bit for bit.
//!
//! Layout (version 1): the 8 bytes `MOKEYKJ1`, then a DEFLATE stream (raw,
//! level 1) of a little-endian body:
//!
//! ```text
//! u32 frames · f64 rate_hz · i64 first_frame_number · f64 first_time_secs
//! str units · str recovery (slerp or cubic) · str params ("key=value;…")
//! the rig as the key-frame file writes it (u32 nodes · u8 1 · nodes ×
//!     (str name · i32 parent (−1 root) · 3×f64 reference))
//! f64 column (8 byte planes) over the nodes: each bone's length
//! nodes + 1 channels (each joint's rotation, then the root's path) ×
//!     (uvar keys · keys × uvar (frame − previous key's frame − 1; the
//!     first: its frame))
//! f64 columns over every rotation key of every joint in order: x, y, z, w
//! f64 columns over every key of the root's path: x, y, z
//! cubic recovery only: f32 columns (4 byte planes each) over every
//!     segment of every joint in order: the out-offset's x, y, z, w, then
//!     the in-offset's; then over the root path's segments: the out-offset's
//!     x, y, z, then the in-offset's
//! ```
//!
//! Its own magic, as the per-marker file (`MOKEYKC1`) has: a reader of one
//! refuses the others by name. Rotations keep their four components (the
//! pose file's w ≥ 0 form would flip the signs the offsets were fitted on).
//! A skeleton's take has every sample, so there is no presence mask.

use glam::{DQuat, DVec3, DVec4};

use super::read::{Reader, err, inflate};
use super::write::Writer;
use crate::channels::{ChannelKeys, JointCurves};
use crate::diagnostics::ParseError;
use crate::motion::Motion;
use crate::recover::Recovery;

/// How far a stored rotation's length may be from 1.
const UNIT: f64 = 1e-9;

/// The per-joint key file's magic (version 1).
pub const JOINT_MAGIC: &[u8; 8] = b"MOKEYKJ1";

/// A decoded (or about to be encoded) per-joint key file.
#[derive(Clone, Debug, PartialEq)]
pub struct JointFile {
    pub rate_hz: f64,
    pub first_frame_number: i64,
    pub first_time_secs: f64,
    pub units: String,
    pub params: String,
    pub curves: JointCurves,
}

impl JointFile {
    /// The file of `curves` fitted on `motion`'s skeleton.
    #[must_use]
    pub fn new(motion: &Motion, curves: JointCurves, params: &str) -> Self {
        Self {
            rate_hz: motion.frame_rate_hz,
            first_frame_number: motion.frame_numbers.first().copied().unwrap_or(1),
            first_time_secs: motion.times_secs.first().copied().unwrap_or(0.0),
            units: motion.units.name.clone(),
            params: params.to_owned(),
            curves,
        }
    }

    /// The file's bytes.
    #[must_use]
    pub fn to_bytes(&self) -> Vec<u8> {
        let c = &self.curves;
        let mut w = Writer(Vec::new());
        w.timing(
            c.frames,
            self.rate_hz,
            self.first_frame_number,
            self.first_time_secs,
        );
        w.str(&self.units);
        w.str(c.recovery.as_str());
        w.str(&self.params);
        w.rig(&c.rig);
        w.columns(c.lengths.len(), 1, |r, _| c.lengths[r]);
        for keys in &c.keys.keys {
            w.uvar(keys.len());
            w.frames(keys.iter().copied());
        }
        let rotations: Vec<DQuat> = c.rotations.iter().flatten().copied().collect();
        w.columns(rotations.len(), 4, |r, k| rotations[r].to_array()[k]);
        w.columns(c.roots.len(), 3, |r, k| c.roots[r][k]);
        if c.recovery == Recovery::Cubic {
            let turns: Vec<_> = c.turns.iter().flatten().collect();
            w.columns32(turns.len(), 8, |r, k| turns[r][k / 4][k % 4]);
            w.columns32(c.path.len(), 6, |r, k| c.path[r][k / 3][k % 3]);
        }
        let mut out = JOINT_MAGIC.to_vec();
        out.extend_from_slice(&miniz_oxide::deflate::compress_to_vec(&w.0, 1));
        out
    }

    /// Reads a per-joint key file.
    ///
    /// # Errors
    /// Not a per-joint key file, or a body cut short or inconsistent, with
    /// the byte offset into the decompressed body.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, ParseError> {
        if bytes.len() < 8 || &bytes[..8] != JOINT_MAGIC {
            return Err(err(
                0,
                "not a Mokey per-joint key file (expected `MOKEYKJ1`)".to_owned(),
            ));
        }
        let body = inflate(bytes)?;
        let mut r = Reader {
            bytes: &body,
            pos: 0,
        };
        let (frames, rate_hz, first_frame_number, first_time_secs) = r.timing()?;
        let units = r.str()?;
        let recovery_at = r.pos;
        let recovery = match r.str()?.as_str() {
            "slerp" => Recovery::Slerp,
            "cubic" => Recovery::Cubic,
            other => {
                return Err(err(
                    recovery_at,
                    format!(
                        "a skeleton's per-channel keys recover by slerp or cubic, not `{other}`"
                    ),
                ));
            }
        };
        let params = r.str()?;
        let rig_at = r.pos;
        let rig = r.rig(true)?;
        if !rig.local {
            return Err(err(
                rig_at,
                "a per-joint key file holds a skeletal rig (local rotations)".to_owned(),
            ));
        }
        let n = rig.skeleton.len();
        if n == 0 || frames == 0 || frames.saturating_mul(n) > 1 << 31 {
            return Err(err(
                0,
                format!("{frames} frames × {n} joints is not a take a per-joint key file holds"),
            ));
        }
        let lengths_at = r.pos;
        let lengths = r.columns(n, 1)?;
        if let Some(i) = lengths.iter().position(|v| !v.is_finite()) {
            return Err(err(
                lengths_at,
                format!("bone length {} is not a number", i + 1),
            ));
        }
        let mut keys = Vec::with_capacity(n + 1);
        for channel in 0..=n {
            let count_at = r.pos;
            let count = r.uvar()?;
            if count == 0 || count > r.left() || count > frames {
                return Err(err(
                    count_at,
                    format!(
                        "channel {channel}: {count} keys announced, for a take of {frames} frames"
                    ),
                ));
            }
            let own = r.frames(count, frames)?;
            if own.first() != Some(&0) || own.last() != Some(&(frames - 1)) {
                return Err(err(
                    count_at,
                    format!(
                        "channel {channel}: its keys must start at frame 0 and end at the last"
                    ),
                ));
            }
            keys.push(own);
        }
        let joint_keys: usize = keys[..n].iter().map(Vec::len).sum();
        let finite = |values: &[f64], at: usize, what: &str| {
            values
                .iter()
                .position(|v| !v.is_finite())
                .map_or(Ok(()), |i| {
                    Err(err(at, format!("{what} value {} is not a number", i + 1)))
                })
        };
        let at = r.pos;
        let q = r.columns(joint_keys, 4)?;
        finite(&q, at, "rotation")?;
        if let Some(i) = q
            .chunks_exact(4)
            .position(|v| (DVec4::from_slice(v).length() - 1.0).abs() > UNIT)
        {
            return Err(err(
                at,
                format!("rotation key {} is not a unit quaternion", i + 1),
            ));
        }
        let at = r.pos;
        let x = r.columns(keys[n].len(), 3)?;
        finite(&x, at, "root")?;
        let mut rotations = Vec::with_capacity(n);
        let mut k = 0;
        for own in &keys[..n] {
            rotations.push(
                (k..k + own.len())
                    .map(|i| DQuat::from_slice(&q[4 * i..4 * i + 4]))
                    .collect(),
            );
            k += own.len();
        }
        let roots = x.chunks_exact(3).map(DVec3::from_slice).collect();
        let (mut turns, mut path) = (Vec::new(), Vec::new());
        if recovery == Recovery::Cubic {
            let at = r.pos;
            let t = r.columns32(joint_keys - n, 8)?;
            finite(&t, at, "rotation offset")?;
            let mut s = 0;
            for own in &keys[..n] {
                let segments = own.len() - 1;
                turns.push(
                    (s..s + segments)
                        .map(|i| {
                            let row = &t[8 * i..8 * i + 8];
                            [DVec4::from_slice(&row[..4]), DVec4::from_slice(&row[4..])]
                        })
                        .collect(),
                );
                s += segments;
            }
            let at = r.pos;
            let p = r.columns32(keys[n].len() - 1, 6)?;
            finite(&p, at, "root offset")?;
            path = p
                .chunks_exact(6)
                .map(|row| [DVec3::from_slice(&row[..3]), DVec3::from_slice(&row[3..])])
                .collect();
        }
        if r.left() != 0 {
            return Err(err(
                r.pos,
                format!("{} bytes follow the last field", r.left()),
            ));
        }
        let channels = keys.len();
        Ok(Self {
            rate_hz,
            first_frame_number,
            first_time_secs,
            units,
            params,
            curves: JointCurves {
                recovery,
                frames,
                rig,
                lengths,
                keys: ChannelKeys {
                    markers: (0..channels).collect(),
                    keys,
                    errors: vec![0.0; channels],
                },
                rotations,
                roots,
                turns,
                path,
            },
        })
    }
}
