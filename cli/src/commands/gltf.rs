//! What `export` and `export --per-channel` share about the glTF they
//! write: the container a path asks for, how its values are stored (the
//! grid, meshoptimizer's codec), and the `gltf` object of `--json`.

use std::path::Path;

use mokey_core::export::{Codec, Container, Exported, Format, grid_for};
use serde_json::{Value, json};

use crate::args::GltfArgs;
use crate::input::InputError;

/// The grid `--compress` rounds translations to unless `--grid-mm` says
/// otherwise (mm): a tenth of what the best optical systems resolve.
const COMPRESS_GRID_MM: f64 = 0.01;

/// The glTF container a path asks for, by its extension.
pub(crate) fn container(path: &Path) -> Result<Container, InputError> {
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("glb") => Ok(Container::Binary),
        Some("gltf") => Ok(Container::Json),
        _ => Err(InputError(format!(
            "{}: expected a .glb or .gltf path for the glTF asset",
            path.display()
        ))),
    }
}

/// meshoptimizer's vertex codec (the `meshopt` crate's bindings), bitstream
/// version 0 as `EXT_meshopt_compression` requires, each output decoded
/// again and compared before it is written.
pub(crate) struct Meshopt;

/// One element of a view, as the codec takes it (its size is the stride).
#[derive(Clone, Copy, PartialEq, Eq)]
#[repr(transparent)]
struct Element<const N: usize>([u8; N]);

impl<const N: usize> Default for Element<N> {
    fn default() -> Self {
        Self([0; N])
    }
}

fn encode<const N: usize>(data: &[u8]) -> Result<Vec<u8>, String> {
    let elements: Vec<Element<N>> = data
        .chunks_exact(N)
        .map(|c| {
            let mut e = [0u8; N];
            e.copy_from_slice(c);
            Element(e)
        })
        .collect();
    let encoded =
        meshopt::encode_vertex_buffer_level(&elements, 2, Some(0)).map_err(|e| e.to_string())?;
    let decoded: Vec<Element<N>> =
        meshopt::decode_vertex_buffer(&encoded, elements.len()).map_err(|e| e.to_string())?;
    if decoded != elements || encoded.first() != Some(&0xa0) {
        return Err("the encoded view does not decode to its data".to_owned());
    }
    Ok(encoded)
}

impl Codec for Meshopt {
    fn attributes(&self, data: &[u8], stride: usize) -> Result<Vec<u8>, String> {
        if !data.len().is_multiple_of(stride) {
            return Err(format!(
                "{} bytes are not whole elements of {stride}",
                data.len()
            ));
        }
        match stride {
            4 => encode::<4>(data),
            8 => encode::<8>(data),
            12 => encode::<12>(data),
            16 => encode::<16>(data),
            36 => encode::<36>(data),
            48 => encode::<48>(data),
            _ => Err(format!("no codec for elements of {stride} bytes")),
        }
    }
}

/// The format `out` and the flags ask for.
pub(crate) fn format<'a>(
    out: &Path,
    args: &GltfArgs,
    codec: &'a Meshopt,
) -> Result<Format<'a>, InputError> {
    let container = container(out)?;
    let grid_mm = args
        .grid_mm
        .unwrap_or(if args.compress { COMPRESS_GRID_MM } else { 0.0 });
    let grid_m = if grid_mm == 0.0 {
        None
    } else {
        Some(grid_for(grid_mm * 1e-3).ok_or_else(|| {
            InputError(format!(
                "--grid-mm {grid_mm}: expected 0 (as computed) or a grid between 1e-9 and 1000 mm"
            ))
        })?)
    };
    Ok(Format {
        container,
        grid_m,
        // `--grid-mm 0` keeps every computed value: rotations too.
        short_rotations: grid_m.is_some(),
        codec: args.compress.then_some(codec as &dyn Codec),
    })
}

/// `--json`'s `gltf` object for the asset written to `file` from `source`.
pub(crate) fn gltf_json(file: &Path, source: &Path, e: &Exported) -> Value {
    let source_bytes = std::fs::metadata(source).map_or(0, |m| m.len());
    json!({
        "file": file.display().to_string(),
        "nodes": e.nodes,
        "channels": e.channels,
        "keys": e.keys,
        "bytes": e.bytes.len(),
        "source_bytes": source_bytes,
        "turned_from_z_up": e.turned_from_z_up,
        "hierarchy": e.hierarchy,
        "grid_mm": e.grid_m.map(|g| g * 1e3),
        "compression": e.compressed.then_some("EXT_meshopt_compression"),
        "rotations": if e.short_rotations { "i16" } else { "f32" },
    })
}
