//! The per-channel key file (issue 29, part 2): each marker's own key
//! frames, the source's sample at each, and for cubic recovery each
//! segment's fitted tangents: everything [`ChannelCurves`] recovers from,
//! so recovery from the file equals recovery in memory bit for bit.
//!
//! Layout (version 1): the 8 bytes `MOKEYKC1`, then a DEFLATE stream (raw,
//! level 1) of a little-endian body:
//!
//! ```text
//! u32 frames · f64 rate_hz · i64 first_frame_number · f64 first_time_secs
//! str units · str recovery · str params ("key=value;…")
//! u32 markers · markers × str name
//! uvar runs · runs × uvar length: the source's presence mask, as in the
//!     key-frame file (frames × markers, frame-major, present first)
//! u32 channels · channels × (uvar marker · uvar keys · keys × uvar
//!     (frame − previous key's frame − 1; the first: its frame))
//! f64 columns (8 byte planes each) over every key of every channel in
//!     order: the value's x, y, z
//! cubic recovery only: f32 columns (4 byte planes each) over every
//!     segment of every channel in order: the out-tangent offset's x, y, z,
//!     then the in-tangent's
//! ```
//!
//! A different magic from the pose key-frame file (`MOKEYKF5`): the two
//! hold different things (poses of a rig at shared key frames; points at
//! each marker's own), and a reader of one refuses the other by name.

use glam::DVec3;

use super::read::{Reader, err, inflate, presence};
use super::write::Writer;
use crate::channels::{ChannelCurve, ChannelCurves};
use crate::diagnostics::ParseError;
use crate::motion::Motion;
use crate::presence::Presence;
use crate::recover::Recovery;

/// The per-channel key file's magic (version 1).
pub const CHANNEL_MAGIC: &[u8; 8] = b"MOKEYKC1";

/// A decoded (or about to be encoded) per-channel key file.
#[derive(Clone, Debug, PartialEq)]
pub struct ChannelFile {
    pub rate_hz: f64,
    pub first_frame_number: i64,
    pub first_time_secs: f64,
    pub units: String,
    pub params: String,
    /// Every marker of the take, channels or not.
    pub names: Vec<String>,
    /// Which samples the source had.
    pub presence: Presence,
    pub curves: ChannelCurves,
}

impl ChannelFile {
    /// The file of `curves` fitted on `motion`.
    #[must_use]
    pub fn new(motion: &Motion, curves: ChannelCurves, params: &str) -> Self {
        Self {
            rate_hz: motion.frame_rate_hz,
            first_frame_number: motion.frame_numbers.first().copied().unwrap_or(1),
            first_time_secs: motion.times_secs.first().copied().unwrap_or(0.0),
            units: motion.units.name.clone(),
            params: params.to_owned(),
            names: motion.marker_names.clone(),
            presence: Presence::of_positions(motion.positions(), motion.marker_count()),
            curves,
        }
    }

    /// Frames of the take.
    #[must_use]
    pub fn frames(&self) -> usize {
        self.curves.frames
    }

    /// The recovered take with a sample only where the source had one.
    #[must_use]
    pub fn recover_as_source(&self) -> Vec<DVec3> {
        let mut positions = self.curves.positions();
        self.presence.blank(&mut positions);
        positions
    }

    /// The file's bytes.
    #[must_use]
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut w = Writer(Vec::new());
        w.timing(
            self.curves.frames,
            self.rate_hz,
            self.first_frame_number,
            self.first_time_secs,
        );
        w.str(&self.units);
        w.str(self.curves.recovery.as_str());
        w.str(&self.params);
        w.u32(self.names.len());
        for name in &self.names {
            w.str(name);
        }
        w.uvar(self.presence.runs().len());
        for &run in self.presence.runs() {
            w.uvar(run);
        }
        let curves = &self.curves.curves;
        w.u32(curves.len());
        for c in curves {
            w.uvar(c.marker);
            w.uvar(c.keys.len());
            w.frames(c.keys.iter().copied());
        }
        let values: Vec<DVec3> = curves.iter().flat_map(|c| c.values.clone()).collect();
        w.columns(values.len(), 3, |r, c| values[r][c]);
        if self.curves.recovery == Recovery::Cubic {
            let tangents: Vec<_> = curves.iter().flat_map(|c| c.tangents.clone()).collect();
            w.columns32(tangents.len(), 6, |r, c| tangents[r][c / 3][c % 3]);
        }
        let mut out = CHANNEL_MAGIC.to_vec();
        out.extend_from_slice(&miniz_oxide::deflate::compress_to_vec(&w.0, 1));
        out
    }

    /// Reads a per-channel key file.
    ///
    /// # Errors
    /// Not a per-channel key file, or a body cut short or inconsistent,
    /// with the byte offset into the decompressed body.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, ParseError> {
        if bytes.len() < 8 || &bytes[..8] != CHANNEL_MAGIC {
            return Err(err(
                0,
                "not a Mokey per-channel key file (expected `MOKEYKC1`)".to_owned(),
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
            "linear" => Recovery::Linear,
            "cubic" => Recovery::Cubic,
            other => {
                return Err(err(
                    recovery_at,
                    format!("per-channel keys recover by linear or cubic, not `{other}`"),
                ));
            }
        };
        let params = r.str()?;
        let markers_at = r.pos;
        let markers = r.u32()?;
        // Every name takes its 4-byte length at least.
        if markers > r.left() / 4 {
            return Err(err(
                markers_at,
                format!(
                    "{markers} markers announced, but only {} bytes follow",
                    r.left()
                ),
            ));
        }
        let names = (0..markers)
            .map(|_| r.str())
            .collect::<Result<Vec<_>, _>>()?;
        let presence = presence(&mut r, frames, markers)?;
        let channels_at = r.pos;
        let channels = r.u32()?;
        if channels > markers {
            return Err(err(
                channels_at,
                format!("{channels} channels announced for {markers} markers"),
            ));
        }
        let mut curves: Vec<ChannelCurve> = Vec::with_capacity(channels);
        for _ in 0..channels {
            let at = r.pos;
            let marker = r.uvar()?;
            if marker >= markers || curves.last().is_some_and(|c| c.marker >= marker) {
                return Err(err(
                    at,
                    format!("channel marker {marker}: not a marker after the last channel's"),
                ));
            }
            let count_at = r.pos;
            let count = r.uvar()?;
            if count == 0 || count > r.left() {
                return Err(err(
                    count_at,
                    format!(
                        "{count} keys announced, but a channel has 1 to {} here",
                        r.left()
                    ),
                ));
            }
            let keys = r.frames(count, frames)?;
            curves.push(ChannelCurve {
                marker,
                keys,
                values: Vec::new(),
                tangents: Vec::new(),
            });
        }
        let total: usize = curves.iter().map(|c| c.keys.len()).sum();
        let values_at = r.pos;
        let values = r.columns(total, 3)?;
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err(err(
                values_at,
                format!("key value {} (of {total} keys × 3) is not a number", i + 1),
            ));
        }
        let mut k = 0;
        for c in &mut curves {
            c.values = (0..c.keys.len())
                .map(|i| DVec3::from_slice(&values[3 * (k + i)..3 * (k + i) + 3]))
                .collect();
            k += c.keys.len();
        }
        if recovery == Recovery::Cubic {
            let segments: usize = curves.iter().map(|c| c.keys.len() - 1).sum();
            let tangents_at = r.pos;
            let t = r.columns32(segments, 6)?;
            if let Some(i) = t.iter().position(|v| !v.is_finite()) {
                return Err(err(
                    tangents_at,
                    format!(
                        "tangent offset {} (of {segments} segments × 6) is not a number",
                        i + 1
                    ),
                ));
            }
            let mut s = 0;
            for c in &mut curves {
                c.tangents = (0..c.keys.len() - 1)
                    .map(|i| {
                        let row = &t[6 * (s + i)..6 * (s + i) + 6];
                        [DVec3::from_slice(&row[..3]), DVec3::from_slice(&row[3..])]
                    })
                    .collect();
                s += c.keys.len() - 1;
            }
        }
        if r.left() != 0 {
            return Err(err(
                r.pos,
                format!("{} bytes follow the last field", r.left()),
            ));
        }
        Ok(Self {
            rate_hz,
            first_frame_number,
            first_time_secs,
            units,
            params,
            names,
            presence,
            curves: ChannelCurves {
                recovery,
                frames,
                nodes: markers,
                curves,
            },
        })
    }
}
