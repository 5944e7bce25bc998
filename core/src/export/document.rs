//! The glTF document and its buffer, from the nodes and channels the
//! export chose: key times (one accessor per distinct set), key values,
//! the marker sphere, nodes, the scene, the animation, the asset; and the
//! container it is written in.

use std::borrow::Cow;
use std::collections::HashMap;

use base64::Engine as _;
use gltf_json as json;
use json::validation::Checked::Valid;
use json::validation::USize64;

use super::sphere::{MARKER_RADIUS_M, icosahedron, sphere_mesh};
use super::{Channel, Container, ExportError, Node, Path};

/// The document, its binary buffer, and the views of the animation's data
/// with their element strides (what a codec compresses).
pub(super) struct Written {
    pub(super) root: json::Root,
    pub(super) bin: Vec<u8>,
    pub(super) animation_views: Vec<(json::Index<json::buffer::View>, usize)>,
}

/// The document and its binary buffer. `nodes[scene_root]` is the scene's
/// one root; `time` turns a frame into seconds; `short_rotations` writes
/// LINEAR rotations as normalised `SHORT`s (values
/// [`super::storage::quantise_rotations`] left on their grid).
pub(super) fn document(
    nodes: &[Node],
    scene_root: usize,
    channels: &[Channel],
    (name, time): (&str, &impl Fn(usize) -> f32),
    extras: &serde_json::Value,
    short_rotations: bool,
) -> Result<Written, ExportError> {
    let mut root = json::Root::default();
    let mut bin: Vec<u8> = Vec::new();
    // Key times first (one accessor per distinct set), then values.
    let mut time_sets: Vec<&[usize]> = Vec::new();
    let mut time_blocks: Vec<(usize, usize, f32, f32)> = Vec::new();
    for c in channels {
        if time_sets.contains(&c.frames.as_slice()) {
            continue;
        }
        let offset = bin.len();
        for &f in &c.frames {
            bin.extend_from_slice(&time(f).to_le_bytes());
        }
        let (lo, hi) = (time(c.frames[0]), time(c.frames[c.frames.len() - 1]));
        time_blocks.push((offset, c.frames.len(), lo, hi));
        time_sets.push(c.frames.as_slice());
    }
    let times_len = bin.len();
    // Values in four views: translations and rotations, LINEAR and
    // CUBICSPLINE. A view's elements are whole keys (a cubic key is its
    // in-tangent, value and out-tangent), so a codec's deltas run between
    // neighbouring keys of one kind.
    let kinds = [
        (Path::Translation, false),
        (Path::Translation, true),
        (Path::Rotation, false),
        (Path::Rotation, true),
    ];
    let mut value_blocks = vec![0; channels.len()];
    let mut value_lens = [0usize; 4];
    for (p, &(path, cubic)) in kinds.iter().enumerate() {
        let start = bin.len();
        for (k, c) in channels.iter().enumerate() {
            if (c.path, c.cubic) != (path, cubic) {
                continue;
            }
            value_blocks[k] = bin.len() - start;
            let short = short_rotations && (path, cubic) == (Path::Rotation, false);
            for v in &c.values {
                for &x in &v[..path.width()] {
                    if short {
                        bin.extend_from_slice(&super::storage::short(x).to_le_bytes());
                    } else {
                        bin.extend_from_slice(&x.to_le_bytes());
                    }
                }
            }
        }
        value_lens[p] = bin.len() - start;
    }
    let view_of = |c: &Channel| kinds.iter().position(|&k| k == (c.path, c.cubic));
    // The marker sphere: positions, normals (the unit vertices), indices.
    let (vertices, triangles) = icosahedron();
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
    // The animation's views (none empty) and their element strides.
    let mut animation_views = Vec::new();
    let mut at = 0;
    let mut views = [None; 5];
    let lengths = [
        times_len,
        value_lens[0],
        value_lens[1],
        value_lens[2],
        value_lens[3],
    ];
    let rotation_stride = if short_rotations { 8 } else { 16 };
    let strides = [4, 12, 36, rotation_stride, 48];
    for (k, (length, stride)) in lengths.into_iter().zip(strides).enumerate() {
        if length > 0 {
            let index = view(&mut root, at, length, None);
            animation_views.push((index, stride));
            views[k] = Some(index);
        }
        at += length;
    }
    let times_view = views[0];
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
    let i16_type = Valid(json::accessor::GenericComponentType(
        json::accessor::ComponentType::I16,
    ));
    let mut times: HashMap<&[usize], json::Index<json::Accessor>> = HashMap::new();
    for (key, &(offset, count, lo, hi)) in time_sets.iter().zip(&time_blocks) {
        let index = root.push(json::Accessor {
            buffer_view: times_view,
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
    // Nodes in order, so node i of the export is glTF node i.
    for node in nodes {
        root.push(json::Node {
            name: Some(node.name.clone()),
            translation: node.translation,
            rotation: node.rotation.map(json::scene::UnitQuaternion),
            children: (!node.children.is_empty()).then(|| {
                node.children
                    .iter()
                    .map(|&c| json::Index::new(c as u32))
                    .collect()
            }),
            mesh: node.mesh.then_some(mesh),
            ..Default::default()
        });
    }
    root.push(json::Scene {
        extensions: None,
        extras: None,
        name: Some(name.to_owned()),
        nodes: vec![json::Index::new(scene_root as u32)],
    });
    root.scene = Some(json::Index::new(0));
    let mut samplers = Vec::with_capacity(channels.len());
    let mut animation_channels = Vec::with_capacity(channels.len());
    for (k, (c, &offset)) in channels.iter().zip(&value_blocks).enumerate() {
        let short = short_rotations && c.path == Path::Rotation && !c.cubic;
        let output = root.push(json::Accessor {
            buffer_view: view_of(c).and_then(|k| views[k + 1]),
            byte_offset: Some(USize64::from(offset)),
            count: USize64::from(c.values.len()),
            component_type: if short { i16_type } else { f32_type },
            extensions: None,
            extras: None,
            type_: Valid(match c.path {
                Path::Translation => json::accessor::Type::Vec3,
                Path::Rotation => json::accessor::Type::Vec4,
            }),
            min: None,
            max: None,
            name: None,
            normalized: short,
            sparse: None,
        });
        samplers.push(json::animation::Sampler {
            extensions: None,
            extras: None,
            input: times[c.frames.as_slice()],
            interpolation: Valid(if c.cubic {
                json::animation::Interpolation::CubicSpline
            } else {
                json::animation::Interpolation::Linear
            }),
            output,
        });
        animation_channels.push(json::animation::Channel {
            sampler: json::Index::new(k as u32),
            target: json::animation::Target {
                extensions: None,
                extras: None,
                node: json::Index::new(c.node as u32),
                path: Valid(match c.path {
                    Path::Translation => json::animation::Property::Translation,
                    Path::Rotation => json::animation::Property::Rotation,
                }),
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
        extras: serde_json::value::to_raw_value(extras).ok(),
        generator: Some(format!("Mokey {}", env!("CARGO_PKG_VERSION"))),
        min_version: None,
        version: "2.0".to_owned(),
    };
    Ok(Written {
        root,
        bin,
        animation_views,
    })
}

/// The document in its container.
pub(super) fn write(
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
