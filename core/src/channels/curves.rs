//! What per-channel keys recover (issue 29, part 2): each marker on its own
//! key frames, the source's sample at each key, between two keys the chord
//! (linear) or the cubic Hermite segment whose two tangents are fitted by
//! least squares to the marker's samples inside ([`crate::cubic`]'s form,
//! offsets rounded to f32 as the file stores them). Before a channel's
//! first key and after its last it holds that key's value (glTF's rule);
//! a marker without a channel is not recovered (NaN).
//!
//! This is what the per-channel key file stores and what the glTF export
//! writes, so the error measured in memory is the file's.

use glam::DVec3;

use super::ChannelKeys;
use crate::cubic::{Normal, Tangents, at};
use crate::motion::{Motion, is_present};
use crate::recover::Recovery;

/// One marker's keys and what it needs to be recovered between them.
#[derive(Clone, Debug, PartialEq)]
pub struct ChannelCurve {
    /// The marker (node) this channel moves.
    pub marker: usize,
    /// Key frames in order, each one where the source has the sample.
    pub keys: Vec<usize>,
    /// The source's sample at each key (file units).
    pub values: Vec<DVec3>,
    /// Cubic recovery: per segment (keys − 1), the tangent offsets (f32
    /// values); empty for linear recovery.
    pub tangents: Vec<Tangents>,
}

/// Every channel's curve: a take recovered from per-channel keys.
#[derive(Clone, Debug, PartialEq)]
pub struct ChannelCurves {
    pub recovery: Recovery,
    pub frames: usize,
    /// Markers of the take (channels or not).
    pub nodes: usize,
    pub curves: Vec<ChannelCurve>,
}

impl ChannelCurves {
    /// The curves of `keys` on `motion` under `recovery` (linear or cubic;
    /// slerp moves no marker on its own and is taken as linear). Keys where
    /// the source lacks the sample are left out.
    #[must_use]
    pub fn fit(motion: &Motion, keys: &ChannelKeys, recovery: Recovery) -> Self {
        let frames = motion.frame_count();
        let cubic = recovery == Recovery::Cubic;
        let curves = keys
            .markers
            .iter()
            .zip(&keys.keys)
            .filter_map(|(&marker, k)| {
                let sample = |f: usize| motion.frame(f)[marker];
                let keys: Vec<usize> = k
                    .iter()
                    .copied()
                    .filter(|&f| f < frames && is_present(sample(f)))
                    .collect();
                if keys.is_empty() {
                    return None;
                }
                let values: Vec<DVec3> = keys.iter().map(|&f| sample(f)).collect();
                let tangents = if cubic {
                    keys.windows(2)
                        .zip(values.windows(2))
                        .map(|(f, x)| {
                            let mut normal = Normal::<DVec3>::default();
                            let inv = 1.0 / (f[1] - f[0]) as f64;
                            for t in f[0] + 1..f[1] {
                                let o = sample(t);
                                if is_present(o) {
                                    let u = (t - f[0]) as f64 * inv;
                                    normal.add(u, x[0].lerp(x[1], u), o);
                                }
                            }
                            normal.solve()
                        })
                        .collect()
                } else {
                    Vec::new()
                };
                Some(ChannelCurve {
                    marker,
                    keys,
                    values,
                    tangents,
                })
            })
            .collect();
        Self {
            recovery: if cubic {
                Recovery::Cubic
            } else {
                Recovery::Linear
            },
            frames,
            nodes: motion.marker_count(),
            curves,
        }
    }

    /// Keys over every channel.
    #[must_use]
    pub fn total_keys(&self) -> usize {
        self.curves.iter().map(|c| c.keys.len()).sum()
    }

    /// The recovered take, frames × nodes (file units): every channel at
    /// every frame, NaN for a marker without a channel.
    #[must_use]
    pub fn positions(&self) -> Vec<DVec3> {
        let n = self.nodes;
        let mut out = vec![DVec3::NAN; self.frames * n];
        for c in &self.curves {
            let (Some(&first), Some(&last)) = (c.keys.first(), c.keys.last()) else {
                continue;
            };
            for f in 0..self.frames.min(first + 1) {
                out[f * n + c.marker] = c.values[0];
            }
            for f in last..self.frames {
                out[f * n + c.marker] = c.values[c.values.len() - 1];
            }
            for (s, w) in c.keys.windows(2).enumerate() {
                let (fa, fb) = (w[0], w[1]);
                let (xa, xb) = (c.values[s], c.values[s + 1]);
                let inv = 1.0 / (fb - fa) as f64;
                for t in fa..fb {
                    let u = (t - fa) as f64 * inv;
                    out[t * n + c.marker] = match c.tangents.get(s) {
                        Some(d) => at(xa, xb, d, u),
                        None => xa.lerp(xb, u),
                    };
                }
            }
        }
        out
    }
}
