//! The sphere each marker or joint is drawn with, so that viewers show a
//! figure and not empties: one shared icosahedron mesh and its material.

use gltf_json as json;
use json::validation::Checked::Valid;
use json::validation::USize64;

/// The radius of the sphere each marker is drawn with (m).
pub(super) const MARKER_RADIUS_M: f32 = 0.012;

/// A unit icosahedron: 12 vertices, 20 triangles (counter-clockwise seen
/// from outside): the sphere viewers draw each marker with.
pub(super) fn icosahedron() -> (Vec<[f32; 3]>, Vec<[u16; 3]>) {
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
pub(super) fn sphere_mesh(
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
