//! The export's `CUBICSPLINE` keys: a marker's (with its tangents from
//! the key-frame file, or fitted again across a key frame where the marker
//! is missing) and any channel's from its values and offsets.

use glam::{DVec3, DVec4};

use super::to_gltf;
use crate::axes::Up;
use crate::cubic::Normal;
use crate::keyfile::KeyFile;
use crate::motion::is_present;
use crate::pose::Poses;

/// A marker's CUBICSPLINE keys at `frames` (the anchors where the source
/// has it): in-tangent, value, out-tangent per key, in metres (per second)
/// and glTF's axes. Between two keys that are consecutive anchors the
/// tangents are the key-frame file's, so the curve is Mokey's; across an
/// anchor where the marker is missing, they are fitted again, the same
/// way, to the marker's samples over the whole span. A tangent glTF
/// scales by the span's duration t_d: the stored m (file units per span,
/// the chord plus its offset) divided by t_d.
pub(super) fn cubic_keys(
    poses: &Poses,
    keyfile: &KeyFile,
    recovered: &[DVec3],
    node: usize,
    frames: &[usize],
    up: Up,
) -> Vec<[f32; 4]> {
    let n = poses.node_count();
    let metres = poses.metres_per_unit();
    let rate = poses.rate_hz();
    let seconds = |f: usize| f64::from((f as f64 / rate) as f32);
    let anchor = |f: usize| {
        keyfile
            .anchors
            .binary_search_by_key(&f, crate::keyfile::anchor_frame)
            .ok()
    };
    let vector = |v: DVec3| {
        let [x, y, z] = to_gltf(v, metres, up);
        [x, y, z, 0.0]
    };
    let mut out = vec![[0.0f32; 4]; 3 * frames.len()];
    for (k, &f) in frames.iter().enumerate() {
        out[3 * k + 1] = vector(recovered[f * n + node]);
    }
    for (k, w) in frames.windows(2).enumerate() {
        let (fa, fb) = (w[0], w[1]);
        let (xa, xb) = (recovered[fa * n + node], recovered[fb * n + node]);
        let d = match (anchor(fa), anchor(fb)) {
            (Some(i), Some(j)) if j == i + 1 => keyfile.tangents.points[i * n + node],
            _ => {
                let mut normal = Normal::<DVec3>::default();
                let inv = 1.0 / (fb - fa) as f64;
                for t in fa + 1..fb {
                    let o = poses.original(t)[node];
                    if is_present(o) {
                        let u = (t - fa) as f64 * inv;
                        normal.add(u, xa.lerp(xb, u), o);
                    }
                }
                normal.solve()
            }
        };
        let chord = xb - xa;
        let duration = seconds(fb) - seconds(fa);
        out[3 * k + 2] = vector((chord + d[0]) / duration);
        out[3 * (k + 1)] = vector((chord + d[1]) / duration);
    }
    out
}

/// CUBICSPLINE keys at `frames` (in-tangent, value, out-tangent each, as
/// f32): `value(k)` is key k's value, `offsets(i)` the tangents' offsets
/// from the chord of the segment starting at anchor i (in the values'
/// units), and `segment_of(fa, fb)` that anchor when keys fa and fb are
/// consecutive anchors; across a missing anchor, the chord (no offsets).
/// A tangent is (chord + offset) / t_d, t_d the f32 key times' difference,
/// which glTF multiplies back.
pub(super) fn curve_keys(
    frames: &[usize],
    value: &dyn Fn(usize) -> DVec4,
    offsets: &dyn Fn(usize) -> [DVec4; 2],
    segment_of: &dyn Fn(usize, usize) -> Option<usize>,
    seconds: &dyn Fn(usize) -> f64,
) -> Vec<[f32; 4]> {
    let f32s = |v: DVec4| [v.x as f32, v.y as f32, v.z as f32, v.w as f32];
    let mut out = vec![[0.0f32; 4]; 3 * frames.len()];
    for k in 0..frames.len() {
        out[3 * k + 1] = f32s(value(k));
    }
    for (k, w) in frames.windows(2).enumerate() {
        let (va, vb) = (value(k), value(k + 1));
        let d = segment_of(w[0], w[1]).map_or([DVec4::ZERO; 2], offsets);
        let duration = seconds(w[1]) - seconds(w[0]);
        out[3 * k + 2] = f32s((vb - va + d[0]) / duration);
        out[3 * (k + 1)] = f32s((vb - va + d[1]) / duration);
    }
    out
}
