//! How an asset stores its key values (issue 29, part 3): as computed, or
//! compact.
//!
//! glTF 2.0 lets an animation's translations be f32 only
//! (`KHR_mesh_quantization` widens mesh attributes, not samplers), so a
//! compact asset is what gltfpack's `-c` writes for them, in two steps:
//! - **a grid** (lossy, and measured): every translation value (and cubic
//!   tangent, in metres per second) rounded to a power-of-two grid of
//!   metres, so its low mantissa bits are zero; the error Mokey reports is
//!   that of the rounded file;
//! - **rotations as normalised 16-bit integers** (lossy, and measured):
//!   glTF allows `SHORT` normalised outputs for rotations. Each LINEAR
//!   rotation key's components are rounded to the nearest step (1/32767);
//!   the key is then unit only to about 10⁻⁴, and a player that builds its
//!   matrix with the unit formula without normalising (three.js) plays it
//!   slightly scaled, which Mokey's playback does too, so the error it
//!   reports is three.js's. (Choosing, of the 16 roundings up or down, the
//!   one closest to unit length, as session 23 did, gave 1.4–1.8× the
//!   error of the nearest on the three BVH fixtures at every frame.)
//!   CUBICSPLINE rotations stay f32 (their tangents are not in [−1, 1]);
//! - **`EXT_meshopt_compression`** (lossless): the animation's buffer
//!   views through meshoptimizer's vertex codec (`ATTRIBUTES` mode), which
//!   turns those zero bits, and the small steps between neighbouring keys,
//!   into bytes saved. The file then requires the extension; three.js
//!   (`MeshoptDecoder`), Babylon, Godot 4 and gltfpack read it.
//!
//! The codec is a trait: the core has no C++ in it (it builds for
//! wasm32), and the command line plugs meshoptimizer in.

use gltf_json as json;
use json::validation::USize64;

use super::{Channel, ExportError, Node, Path};

/// meshoptimizer's vertex codec, as `EXT_meshopt_compression` asks for it.
pub trait Codec {
    /// `data` (elements of `stride` bytes, a multiple of 4) encoded by the
    /// vertex codec, bitstream version 0 (the only one the extension
    /// allows).
    ///
    /// # Errors
    /// The encoder failed, or its output does not decode to `data`.
    fn attributes(&self, data: &[u8], stride: usize) -> Result<Vec<u8>, String>;
}

/// How the asset is written: its container, the grid its values are
/// rounded to, and the codec of its animation's buffer views.
#[derive(Clone, Copy)]
pub struct Format<'a> {
    pub container: super::Container,
    /// Metres between the values a translation key may take (a power of
    /// two, [`grid_for`]); `None` writes the f32 of the computed value.
    pub grid_m: Option<f64>,
    /// With a codec: LINEAR rotations as normalised 16-bit integers
    /// (each component rounded to the nearest step); else the f32 of the
    /// computed value.
    pub short_rotations: bool,
    /// `EXT_meshopt_compression` on the animation's buffer views.
    pub codec: Option<&'a dyn Codec>,
}

impl std::fmt::Debug for Format<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Format")
            .field("container", &self.container)
            .field("grid_m", &self.grid_m)
            .field("codec", &self.codec.is_some())
            .finish()
    }
}

impl Format<'_> {
    /// The values as computed, nothing compressed.
    #[must_use]
    pub fn plain(container: super::Container) -> Self {
        Self {
            container,
            grid_m: None,
            short_rotations: false,
            codec: None,
        }
    }
}

/// The coarsest power-of-two grid (metres) no coarser than `precision_m`:
/// a value then moves by at most half of it. `None` for a precision that
/// is not a positive finite number, or past 2⁻⁴⁰ m or 1 m.
#[must_use]
pub fn grid_for(precision_m: f64) -> Option<f64> {
    if !(precision_m.is_finite() && precision_m > 0.0) {
        return None;
    }
    let k = (-precision_m.log2()).ceil();
    (0.0..=40.0).contains(&k).then(|| (-k).exp2())
}

/// Every translation value (and tangent) of `channels` on `grid` metres.
pub(super) fn round_to_grid(channels: &mut [Channel], grid: f64) {
    for c in channels.iter_mut().filter(|c| c.path == Path::Translation) {
        for v in &mut c.values {
            for x in &mut v[..3] {
                *x = ((f64::from(*x) / grid).round() * grid) as f32;
            }
        }
    }
}

/// A normalised `SHORT`'s scale: glTF dequantises c to max(c / 32767, −1).
const SHORT_MAX: f64 = 32767.0;

/// The f32 a player reads for the normalised `SHORT` `c` (three.js: the
/// f64 product with 1 / 32767, stored in a `Float32Array`).
#[inline]
fn dequantise(c: i16) -> f32 {
    (f64::from(c) * (1.0 / SHORT_MAX)) as f32
}

/// The normalised `SHORT` of a value [`quantise_rotations`] left on the
/// integer grid.
#[inline]
pub(super) fn short(v: f32) -> i16 {
    (f64::from(v) * SHORT_MAX)
        .round()
        .clamp(-SHORT_MAX, SHORT_MAX) as i16
}

/// The LINEAR rotation channels whose every key lies within half a
/// 16-bit step of their mean, component by component (motion no
/// normalised `SHORT` can carry, as gltfpack drops such tracks): each
/// becomes its node's rotation, the mean normalised, as f32 (nearer each
/// key than its rounding could be), and leaves `channels`.
pub(super) fn hold_still(nodes: &mut [Node], channels: &mut Vec<Channel>) {
    channels.retain(|c| {
        if c.path != Path::Rotation || c.cubic || c.values.is_empty() {
            return true;
        }
        let mut mean = [0.0f64; 4];
        for v in &c.values {
            for (m, x) in mean.iter_mut().zip(v) {
                *m += f64::from(*x);
            }
        }
        let mean = mean.map(|m| m / c.values.len() as f64);
        let half = 0.5 / SHORT_MAX;
        let still = c.values.iter().all(|v| {
            v.iter()
                .zip(&mean)
                .all(|(x, m)| (f64::from(*x) - m).abs() <= half)
        });
        let length = mean.iter().map(|m| m * m).sum::<f64>().sqrt();
        if !still || length == 0.0 {
            return true;
        }
        nodes[c.node].rotation = Some(mean.map(|m| (m / length) as f32));
        false
    });
}

/// Every LINEAR rotation key of `channels` replaced by what its
/// normalised `SHORT`s dequantise to; whether there was any.
pub(super) fn quantise_rotations(channels: &mut [Channel]) -> bool {
    let mut any = false;
    for c in channels
        .iter_mut()
        .filter(|c| c.path == Path::Rotation && !c.cubic)
    {
        for v in &mut c.values {
            *v = v.map(|x| dequantise(short(x)));
            any = true;
        }
    }
    any
}

/// `EXT_meshopt_compression`'s name.
pub(super) const MESHOPT: &str = "EXT_meshopt_compression";

/// Bytes a compressed view must save to be compressed: about what the
/// extension's object adds to its view in the JSON.
const WORTH_BYTES: usize = 128;

/// The buffer views listed in `candidates` (each with its element stride)
/// encoded by `codec` into a new buffer 0, those that save at least
/// [`WORTH_BYTES`], the other views copied after them; the compressed
/// views' uncompressed layout moves to a fallback buffer 1 without data,
/// as the extension lays it out. Returns the new buffer 0, or `None` (the
/// document untouched) when no view is worth it.
///
/// # Errors
/// The codec failed.
pub(super) fn compress(
    root: &mut json::Root,
    bin: &[u8],
    candidates: &[(json::Index<json::buffer::View>, usize)],
    codec: &dyn Codec,
) -> Result<Option<Vec<u8>>, ExportError> {
    let range = |view: &json::buffer::View| {
        let at = view.byte_offset.map_or(0, |o| o.0 as usize);
        at..at + view.byte_length.0 as usize
    };
    let mut compressed = Vec::new();
    for &(index, stride) in candidates {
        let data = &bin[range(&root.buffer_views[index.value()])];
        let encoded = codec
            .attributes(data, stride)
            .map_err(|e| ExportError::Serialise(format!("{MESHOPT}: {e}")))?;
        if encoded.len() + WORTH_BYTES <= data.len() {
            compressed.push((index, stride, encoded));
        }
    }
    if compressed.is_empty() {
        return Ok(None);
    }
    let mut out: Vec<u8> = Vec::with_capacity(bin.len() / 2);
    let mut fallback = 0usize;
    for (index, stride, encoded) in &compressed {
        let (index, stride) = (*index, *stride);
        let view = &mut root.buffer_views[index.value()];
        let data = &bin[range(view)];
        let at = out.len();
        out.extend_from_slice(encoded);
        while !out.len().is_multiple_of(4) {
            out.push(0);
        }
        let extension = serde_json::json!({
            "buffer": 0,
            "byteOffset": at,
            "byteLength": encoded.len(),
            "byteStride": stride,
            "mode": "ATTRIBUTES",
            "count": data.len() / stride,
        });
        let mut others = serde_json::Map::new();
        others.insert(MESHOPT.to_owned(), extension);
        view.extensions = Some(json::extensions::buffer::View { others });
        view.buffer = json::Index::new(1);
        view.byte_offset = Some(USize64::from(fallback));
        fallback += data.len();
        while !fallback.is_multiple_of(4) {
            fallback += 1;
        }
    }
    let moved: Vec<usize> = compressed.iter().map(|(i, _, _)| i.value()).collect();
    for (k, view) in root.buffer_views.iter_mut().enumerate() {
        if moved.contains(&k) {
            continue;
        }
        let data = &bin[range(view)];
        view.byte_offset = Some(USize64::from(out.len()));
        out.extend_from_slice(data);
        while !out.len().is_multiple_of(4) {
            out.push(0);
        }
    }
    if u32::try_from(out.len().max(fallback)).is_err() {
        return Err(ExportError::TooLarge(out.len().max(fallback)));
    }
    root.buffers[0].byte_length = USize64::from(out.len());
    let mut others = serde_json::Map::new();
    others.insert(MESHOPT.to_owned(), serde_json::json!({ "fallback": true }));
    root.push(json::Buffer {
        byte_length: USize64::from(fallback.max(4)),
        extensions: Some(json::extensions::buffer::Buffer { others }),
        extras: None,
        name: None,
        uri: None,
    });
    for list in [&mut root.extensions_used, &mut root.extensions_required] {
        if !list.iter().any(|e| e == MESHOPT) {
            list.push(MESHOPT.to_owned());
        }
    }
    Ok(Some(out))
}

#[cfg(test)]
mod tests {
    use super::grid_for;

    #[test]
    fn the_grid_is_the_coarsest_power_of_two_within_the_precision() {
        assert_eq!(grid_for(1e-5), Some((-17.0f64).exp2()));
        assert!(grid_for(1e-5).is_some_and(|g| g <= 1e-5 && 2.0 * g > 1e-5));
        assert_eq!(grid_for(0.25), Some(0.25));
        assert_eq!(grid_for(0.0), None);
        assert_eq!(grid_for(f64::NAN), None);
        assert_eq!(grid_for(2.0), None);
    }
}
