//! Key frames out as glTF 2.0 (issue 25): one asset, one animation that
//! holds only the key frames (every anchor: key and reference frames), at
//! their times in seconds, for Blender, three.js, Babylon, Godot and the
//! game engines' importers.
//!
//! What is written, for linear recovery (what glTF's `LINEAR` sampler does
//! to a `translation`: lerp):
//! - one node per marker (or joint, in the skeletal mode's positions),
//!   named exactly as it, under one root node named for the take, each
//!   with a `translation` channel: the recovered position at each anchor;
//! - a channel has a key only where the source has the sample at that
//!   anchor (nothing invented, issue 7), so a marker's gaps at anchors are
//!   gaps in its keys, and glTF's player interpolates across them; a marker
//!   the source has at no anchor gets no channel (a warning names it);
//! - metres, +Y up: a +Z-up capture (detected, [`crate::axes::Up`]) is
//!   turned by −90° about X, (x, y, z) → (x, z, −y), and `asset.extras`
//!   says so; times are frame / rate, from 0;
//! - keys sharing their times share one input accessor.
//!
//! The error reported ([`Exported::measures`]) is that of the animation as
//! written: the f32 keys played back by glTF's rule at every source frame,
//! turned back into the source's units and axes, measured as every other
//! recovery is. The tests play the file back with three.js, which nobody
//! here wrote, and find the same error.

use std::borrow::Cow;
use std::collections::HashMap;

use base64::Engine as _;
use glam::DVec3;
use gltf_json as json;
use json::validation::Checked::Valid;
use json::validation::USize64;

use crate::axes::Up;
use crate::diagnostics::{Warning, WarningCode};
use crate::keyfile::KeyFile;
use crate::measure::{Measures, measure};
use crate::motion::is_present;
use crate::pose::Poses;
use crate::recover::Recovery;

/// How the asset is written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Container {
    /// `.glb`: the JSON and the buffer in one binary file.
    Binary,
    /// `.gltf`: JSON, the buffer inside it as a base64 data URI.
    Json,
}

/// What [`gltf()`] wrote.
#[derive(Clone, Debug)]
pub struct Exported {
    pub bytes: Vec<u8>,
    /// Nodes with a channel, and all nodes (the root included).
    pub channels: usize,
    pub nodes: usize,
    /// Keys over all channels.
    pub keys: usize,
    /// Whether the capture was +Z up and was turned to glTF's +Y.
    pub turned_from_z_up: bool,
    /// The animation as written, played back at every source frame and
    /// measured against the source.
    pub measures: Measures,
    pub warnings: Vec<Warning>,
}

/// Why a take cannot be exported (yet).
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum ExportError {
    #[error(
        "glTF export writes linear recovery for now (each marker's or joint's translation, lerped as glTF's LINEAR does); ask for --recovery linear"
    )]
    Recovery(Recovery),
    #[error("the take has no frames")]
    Empty,
    #[error("the glTF buffer would be {0} bytes, past the 4 GiB a .glb can hold")]
    TooLarge(usize),
    #[error("the glTF document does not serialise: {0}")]
    Serialise(String),
}

/// One animation channel's keys, in glTF's units and axes.
struct Channel {
    node: usize,
    frames: Vec<usize>,
    values: Vec<[f32; 3]>,
}

/// The glTF asset of a take's key frames: `keyfile` holds the anchors and
/// the recovery, `recovered` the positions it recovers (frames × nodes,
/// file units), `name` names the root node and the animation.
///
/// # Errors
/// A recovery glTF cannot play yet, an empty take, or a buffer too large.
pub fn gltf(
    poses: &Poses,
    keyfile: &KeyFile,
    recovered: &[DVec3],
    name: &str,
    container: Container,
) -> Result<Exported, ExportError> {
    if keyfile.recovery != Recovery::Linear {
        return Err(ExportError::Recovery(keyfile.recovery));
    }
    let frames = poses.frame_count();
    let n = poses.node_count();
    if frames == 0 {
        return Err(ExportError::Empty);
    }
    let names = poses.skeleton().names();
    let up = Up::detect(poses.originals(), n, frames);
    let metres = poses.metres_per_unit();
    let to_gltf = |p: DVec3| -> [f32; 3] {
        let m = p * metres;
        match up {
            Up::Y => [m.x as f32, m.y as f32, m.z as f32],
            Up::Z => [m.x as f32, m.z as f32, (-m.y) as f32],
        }
    };
    let anchors: Vec<usize> = keyfile.anchors().iter().map(|a| a.frame).collect();
    let mut channels = Vec::new();
    let mut keyless = Vec::new();
    let mut keyless_nodes = Vec::new();
    for node in 0..n {
        let frames_with: Vec<usize> = anchors
            .iter()
            .copied()
            .filter(|&f| is_present(poses.original(f)[node]))
            .collect();
        if frames_with.is_empty() {
            if (0..frames).any(|f| is_present(poses.original(f)[node])) {
                keyless.push(names[node].clone());
                keyless_nodes.push(node);
            }
            continue;
        }
        let values = frames_with
            .iter()
            .map(|&f| to_gltf(recovered[f * n + node]))
            .collect();
        channels.push(Channel {
            node,
            frames: frames_with,
            values,
        });
    }
    let rate = poses.rate_hz();
    let time = |f: usize| (f as f64 / rate) as f32;
    let (root, bin) = document(&channels, names, name, &time, (up, metres), keyfile)?;
    let bytes = write(&root, bin, container)?;
    let written = play_back(poses, &channels, &time, up);
    let (keys, references) = keyfile.counts();
    let measures = if keyless_nodes.is_empty() {
        measure(poses, &written, keys, references)
    } else {
        measure(
            &poses.without_nodes(&keyless_nodes),
            &written,
            keys,
            references,
        )
    };
    let mut warnings = Vec::new();
    if !keyless.is_empty() {
        warnings.push(Warning::new(
            WarningCode::KeylessMarker,
            format!(
                "{} markers have a sample in the source but none at a key frame, so no keys in the glTF and no error measured: {}",
                keyless.len(),
                keyless.join(", ")
            ),
        ));
    }
    Ok(Exported {
        bytes,
        nodes: n + 1,
        keys: channels.iter().map(|c| c.frames.len()).sum(),
        channels: channels.len(),
        turned_from_z_up: up == Up::Z,
        measures,
        warnings,
    })
}

/// The glTF document and its binary buffer.
fn document(
    channels: &[Channel],
    names: &[String],
    name: &str,
    time: &impl Fn(usize) -> f32,
    (up, metres): (Up, f64),
    keyfile: &KeyFile,
) -> Result<(json::Root, Vec<u8>), ExportError> {
    let mut root = json::Root::default();
    let mut bin: Vec<u8> = Vec::new();
    // Key times first (one accessor per distinct set), then values.
    let mut times: HashMap<&[usize], json::Index<json::Accessor>> = HashMap::new();
    let mut time_accessors = Vec::new();
    let mut time_blocks: Vec<(usize, usize, f32, f32)> = Vec::new(); // offset, count, min, max
    for c in channels {
        if times.contains_key(c.frames.as_slice()) {
            continue;
        }
        let offset = bin.len();
        for &f in &c.frames {
            bin.extend_from_slice(&time(f).to_le_bytes());
        }
        let (lo, hi) = (time(c.frames[0]), time(c.frames[c.frames.len() - 1]));
        time_blocks.push((offset, c.frames.len(), lo, hi));
        times.insert(c.frames.as_slice(), json::Index::new(0));
        time_accessors.push(c.frames.as_slice());
    }
    let times_len = bin.len();
    let mut value_blocks = Vec::with_capacity(channels.len());
    for c in channels {
        let offset = bin.len() - times_len;
        for v in &c.values {
            for x in v {
                bin.extend_from_slice(&x.to_le_bytes());
            }
        }
        value_blocks.push(offset);
    }
    // The marker sphere: vertices (positions, which are also its normals
    // scaled), then triangle indices.
    let (vertices, triangles) = icosahedron();
    let values_len = bin.len() - times_len;
    let sphere_at = bin.len();
    // The accessor's bounds must be the written values' own.
    let mut bounds = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
    for v in &vertices {
        for (k, x) in v.iter().enumerate() {
            let x = x * MARKER_RADIUS_M;
            bounds.0[k] = bounds.0[k].min(x);
            bounds.1[k] = bounds.1[k].max(x);
            bin.extend_from_slice(&x.to_le_bytes());
        }
    }
    let normals_at = bin.len();
    for v in &vertices {
        for x in v {
            bin.extend_from_slice(&x.to_le_bytes());
        }
    }
    let indices_at = bin.len();
    for i in triangles.iter().flatten() {
        bin.extend_from_slice(&i.to_le_bytes());
    }
    let indices_len = bin.len() - indices_at;
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    if u32::try_from(bin.len()).is_err() {
        return Err(ExportError::TooLarge(bin.len()));
    }
    let buffer = root.push(json::Buffer {
        byte_length: USize64::from(bin.len()),
        extensions: None,
        extras: None,
        name: None,
        uri: None,
    });
    let view = |root: &mut json::Root, offset: usize, length: usize, target| {
        root.push(json::buffer::View {
            buffer,
            byte_length: USize64::from(length),
            byte_offset: Some(USize64::from(offset)),
            byte_stride: None,
            extensions: None,
            extras: None,
            name: None,
            target,
        })
    };
    let times_view = view(&mut root, 0, times_len, None);
    let values_view = view(&mut root, times_len, values_len, None);
    let array = Some(Valid(json::buffer::Target::ArrayBuffer));
    let positions_view = view(&mut root, sphere_at, normals_at - sphere_at, array);
    let normals_view = view(&mut root, normals_at, indices_at - normals_at, array);
    let indices_view = view(
        &mut root,
        indices_at,
        indices_len,
        Some(Valid(json::buffer::Target::ElementArrayBuffer)),
    );
    let f32_type = Valid(json::accessor::GenericComponentType(
        json::accessor::ComponentType::F32,
    ));
    for (key, &(offset, count, lo, hi)) in time_accessors.iter().zip(&time_blocks) {
        let index = root.push(json::Accessor {
            buffer_view: Some(times_view),
            byte_offset: Some(USize64::from(offset)),
            count: USize64::from(count),
            component_type: f32_type,
            extensions: None,
            extras: None,
            type_: Valid(json::accessor::Type::Scalar),
            min: Some(json::Value::from(vec![lo])),
            max: Some(json::Value::from(vec![hi])),
            name: None,
            normalized: false,
            sparse: None,
        });
        times.insert(key, index);
    }
    let mesh = sphere_mesh(
        &mut root,
        (positions_view, normals_view),
        (indices_view, triangles.len() * 3),
        (vertices.len(), bounds),
    );
    let mut node_of = HashMap::new();
    let mut children = Vec::new();
    for (i, marker) in names.iter().enumerate() {
        let channel = channels.iter().position(|c| c.node == i);
        let node = root.push(json::Node {
            name: Some(marker.clone()),
            translation: channel.map(|c| channels[c].values[0]),
            // Shown only where it has keys: a marker without any stays empty.
            mesh: channel.map(|_| mesh),
            ..Default::default()
        });
        node_of.insert(i, node);
        children.push(node);
    }
    let extras = serde_json::json!({
        "mokey": {
            "units": "metres",
            "up": "+Y",
            "source_units": keyfile.units,
            "metres_per_source_unit": metres,
            "turned_from_z_up": up == Up::Z,
            "axes": if up == Up::Z { "source (x, y, z) written as (x, z, -y)" } else { "source axes kept" },
            "recovery": keyfile.recovery.as_str(),
            "algorithm": keyfile.algorithm,
            "frames": keyfile.frames,
            "rate_hz": keyfile.rate_hz,
            "gaps": "a channel has keys only at key frames where the source has the sample",
        }
    });
    let raw = |v: serde_json::Value| serde_json::value::to_raw_value(&v).ok();
    let scene_root = root.push(json::Node {
        name: Some(name.to_owned()),
        children: Some(children),
        ..Default::default()
    });
    root.push(json::Scene {
        extensions: None,
        extras: None,
        name: Some(name.to_owned()),
        nodes: vec![scene_root],
    });
    root.scene = Some(json::Index::new(0));
    let mut samplers = Vec::with_capacity(channels.len());
    let mut animation_channels = Vec::with_capacity(channels.len());
    for (k, (c, &offset)) in channels.iter().zip(&value_blocks).enumerate() {
        let output = root.push(json::Accessor {
            buffer_view: Some(values_view),
            byte_offset: Some(USize64::from(offset)),
            count: USize64::from(c.values.len()),
            component_type: f32_type,
            extensions: None,
            extras: None,
            type_: Valid(json::accessor::Type::Vec3),
            min: None,
            max: None,
            name: None,
            normalized: false,
            sparse: None,
        });
        samplers.push(json::animation::Sampler {
            extensions: None,
            extras: None,
            input: times[c.frames.as_slice()],
            interpolation: Valid(json::animation::Interpolation::Linear),
            output,
        });
        animation_channels.push(json::animation::Channel {
            sampler: json::Index::new(k as u32),
            target: json::animation::Target {
                extensions: None,
                extras: None,
                node: node_of[&c.node],
                path: Valid(json::animation::Property::Translation),
            },
            extensions: None,
            extras: None,
        });
    }
    if !animation_channels.is_empty() {
        root.push(json::Animation {
            extensions: None,
            extras: None,
            channels: animation_channels,
            name: Some(name.to_owned()),
            samplers,
        });
    }
    root.asset = json::Asset {
        copyright: None,
        extensions: None,
        extras: raw(extras),
        generator: Some(format!("Mokey {}", env!("CARGO_PKG_VERSION"))),
        min_version: None,
        version: "2.0".to_owned(),
    };
    Ok((root, bin))
}

/// The radius of the sphere each marker is drawn with (m).
const MARKER_RADIUS_M: f32 = 0.012;

/// A unit icosahedron: 12 vertices, 20 triangles (counter-clockwise seen
/// from outside): the sphere viewers draw each marker with.
fn icosahedron() -> (Vec<[f32; 3]>, Vec<[u16; 3]>) {
    let t = (1.0 + 5f32.sqrt()) / 2.0;
    let raw = [
        [-1.0, t, 0.0],
        [1.0, t, 0.0],
        [-1.0, -t, 0.0],
        [1.0, -t, 0.0],
        [0.0, -1.0, t],
        [0.0, 1.0, t],
        [0.0, -1.0, -t],
        [0.0, 1.0, -t],
        [t, 0.0, -1.0],
        [t, 0.0, 1.0],
        [-t, 0.0, -1.0],
        [-t, 0.0, 1.0],
    ];
    let norm = (1.0 + t * t).sqrt();
    let vertices = raw.iter().map(|v: &[f32; 3]| v.map(|x| x / norm)).collect();
    let triangles = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    (vertices, triangles)
}

/// The marker sphere's mesh and its material.
fn sphere_mesh(
    root: &mut json::Root,
    (positions_view, normals_view): (
        json::Index<json::buffer::View>,
        json::Index<json::buffer::View>,
    ),
    (indices_view, index_count): (json::Index<json::buffer::View>, usize),
    (vertex_count, (lo, hi)): (usize, ([f32; 3], [f32; 3])),
) -> json::Index<json::Mesh> {
    let f32_type = Valid(json::accessor::GenericComponentType(
        json::accessor::ComponentType::F32,
    ));
    let accessor = |root: &mut json::Root, view, bounds: Option<([f32; 3], [f32; 3])>| {
        root.push(json::Accessor {
            buffer_view: Some(view),
            byte_offset: Some(USize64(0)),
            count: USize64::from(vertex_count),
            component_type: f32_type,
            extensions: None,
            extras: None,
            type_: Valid(json::accessor::Type::Vec3),
            min: bounds.map(|(lo, _)| json::Value::from(lo.to_vec())),
            max: bounds.map(|(_, hi)| json::Value::from(hi.to_vec())),
            name: None,
            normalized: false,
            sparse: None,
        })
    };
    let positions = accessor(root, positions_view, Some((lo, hi)));
    let normals = accessor(root, normals_view, None);
    let indices = root.push(json::Accessor {
        buffer_view: Some(indices_view),
        byte_offset: Some(USize64(0)),
        count: USize64::from(index_count),
        component_type: Valid(json::accessor::GenericComponentType(
            json::accessor::ComponentType::U16,
        )),
        extensions: None,
        extras: None,
        type_: Valid(json::accessor::Type::Scalar),
        min: None,
        max: None,
        name: None,
        normalized: false,
        sparse: None,
    });
    let material = root.push(json::Material {
        name: Some("marker".to_owned()),
        pbr_metallic_roughness: json::material::PbrMetallicRoughness {
            base_color_factor: json::material::PbrBaseColorFactor([0.95, 0.55, 0.15, 1.0]),
            metallic_factor: json::material::StrengthFactor(0.0),
            roughness_factor: json::material::StrengthFactor(0.6),
            ..Default::default()
        },
        ..Default::default()
    });
    root.push(json::Mesh {
        extensions: None,
        extras: None,
        name: Some("marker".to_owned()),
        primitives: vec![json::mesh::Primitive {
            attributes: [
                (Valid(json::mesh::Semantic::Positions), positions),
                (Valid(json::mesh::Semantic::Normals), normals),
            ]
            .into_iter()
            .collect(),
            extensions: None,
            extras: None,
            indices: Some(indices),
            material: Some(material),
            mode: Valid(json::mesh::Mode::Triangles),
            targets: None,
        }],
        weights: None,
    })
}

/// The document in its container.
fn write(
    root: &json::Root,
    mut bin: Vec<u8>,
    container: Container,
) -> Result<Vec<u8>, ExportError> {
    let failed = |e: &dyn std::fmt::Display| ExportError::Serialise(e.to_string());
    match container {
        Container::Binary => {
            while !bin.len().is_multiple_of(4) {
                bin.push(0);
            }
            let text = json::serialize::to_string(root).map_err(|e| failed(&e))?;
            let mut json_bytes = text.into_bytes();
            while !json_bytes.len().is_multiple_of(4) {
                json_bytes.push(b' ');
            }
            let length = 12 + 8 + json_bytes.len() + if bin.is_empty() { 0 } else { 8 + bin.len() };
            let glb = ::gltf::binary::Glb {
                header: ::gltf::binary::Header {
                    magic: *b"glTF",
                    version: 2,
                    length: u32::try_from(length).unwrap_or(u32::MAX),
                },
                json: Cow::Owned(json_bytes),
                bin: (!bin.is_empty()).then_some(Cow::Owned(bin)),
            };
            glb.to_vec().map_err(|e| failed(&e))
        }
        Container::Json => {
            let mut root = root.clone();
            if let Some(buffer) = root.buffers.first_mut() {
                buffer.uri = Some(format!(
                    "data:application/octet-stream;base64,{}",
                    base64::engine::general_purpose::STANDARD.encode(&bin)
                ));
            }
            json::serialize::to_string_pretty(&root)
                .map(String::into_bytes)
                .map_err(|e| failed(&e))
        }
    }
}

/// The animation as a glTF player plays it (LINEAR: lerp between the two
/// keys around the time, the first key's value before it and the last's
/// after), at every source frame, back in the source's units and axes;
/// nodes without a channel are NaN (not measured).
fn play_back(
    poses: &Poses,
    channels: &[Channel],
    time: &impl Fn(usize) -> f32,
    up: Up,
) -> Vec<DVec3> {
    let frames = poses.frame_count();
    let n = poses.node_count();
    let units = 1.0 / poses.metres_per_unit();
    let from_gltf = |v: [f64; 3]| -> DVec3 {
        let p = match up {
            Up::Y => DVec3::new(v[0], v[1], v[2]),
            Up::Z => DVec3::new(v[0], -v[2], v[1]),
        };
        p * units
    };
    let mut out = vec![DVec3::NAN; frames * n];
    for c in channels {
        let times: Vec<f64> = c.frames.iter().map(|&f| f64::from(time(f))).collect();
        let mut k = 0;
        for f in 0..frames {
            let t = f64::from(time(f));
            while k + 1 < times.len() && times[k + 1] <= t {
                k += 1;
            }
            let value = if t <= times[0] {
                c.values[0].map(f64::from)
            } else if k + 1 >= times.len() {
                c.values[k].map(f64::from)
            } else {
                let s = (t - times[k]) / (times[k + 1] - times[k]);
                let (a, b) = (c.values[k], c.values[k + 1]);
                [0, 1, 2].map(|i| f64::from(a[i]) + s * (f64::from(b[i]) - f64::from(a[i])))
            };
            out[f * n + c.node] = from_gltf(value);
        }
    }
    out
}
