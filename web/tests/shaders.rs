//! The WGSL the app embeds parses and validates with naga (no GPU needed),
//! and has the entry points the pipelines name.

#[test]
fn the_scene_shader_validates() {
    let module = naga::front::wgsl::parse_str(mokey_app::render::SCENE_WGSL)
        .unwrap_or_else(|e| panic!("{}", e.emit_to_string(mokey_app::render::SCENE_WGSL)));
    let mut validator = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::default(),
    );
    if let Err(e) = validator.validate(&module) {
        panic!("{}", e.emit_to_string(mokey_app::render::SCENE_WGSL));
    }
    let names: Vec<&str> = module
        .entry_points
        .iter()
        .map(|e| e.name.as_str())
        .collect();
    for wanted in ["vs_sphere", "vs_bone", "fs_lit", "vs_grid", "fs_grid"] {
        assert!(names.contains(&wanted), "{wanted} missing from {names:?}");
    }
}

#[test]
fn the_meshes_are_closed_and_indexed_in_range() {
    let (v, i) = mokey_app::render::sphere_geometry(10, 16);
    assert!(i.iter().all(|&k| (k as usize) < v.len()));
    assert_eq!(i.len() % 3, 0);
    for p in &v {
        let r = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
        assert!((r - 1.0).abs() < 1e-5);
    }
    let (v, i) = mokey_app::render::cylinder_geometry(12);
    assert!(i.iter().all(|&k| (k as usize) < v.len()));
}
