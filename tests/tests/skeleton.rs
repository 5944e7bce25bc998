//! The skeleton tree: inferred on the real fixtures, or given by the thesis'
//! `Child Parent` extension (header or sidecar), and the validator.
#![expect(
    clippy::unwrap_used,
    reason = "helpers outside #[test] fns fail loudly too"
)]

use mokey_core::skeleton::parse_hierarchy;
use mokey_core::trc::{self, ReadOptions, WriteOptions};
use mokey_core::{HierarchyEntry, LoadOptions, Skeleton, SkeletonError, SkeletonSource};
use mokey_tests::{fixture, json, trc_fixtures};

fn names(list: &[&str]) -> Vec<String> {
    list.iter().map(|s| (*s).to_owned()).collect()
}

fn entry(child: &str, parent: &str) -> HierarchyEntry {
    HierarchyEntry::new(child.to_owned(), parent, None)
}

#[test]
fn inferred_root_is_a_pelvis_marker_and_feet_hang_from_knees_or_thighs() {
    let expected = json("skeletons.json");
    let mut checked = 0;
    for (name, e) in expected.as_object().unwrap() {
        if name.starts_with('_') {
            continue;
        }
        let zeros_are_missing = e["zeros_missing"].as_bool().unwrap_or(false);
        let file = trc::read(&fixture(name), &ReadOptions { zeros_are_missing }).unwrap();
        let (s, _) = Skeleton::infer(&file.motion);
        let list = |k: &str| -> Vec<usize> {
            e[k].as_array()
                .unwrap()
                .iter()
                .map(|n| {
                    let n = n.as_str().unwrap();
                    file.motion
                        .marker_index(n)
                        .unwrap_or_else(|| panic!("{name}: no marker {n}"))
                })
                .collect()
        };
        let pelvis = list("pelvis");
        let root = s.root();
        assert!(
            pelvis.contains(&root),
            "{name}: root {} is not a pelvis marker",
            s.names()[root]
        );
        let knees = list("knee_or_thigh");
        for foot in list("feet") {
            let path = s.path_to_root(foot);
            assert!(
                path.iter().any(|n| knees.contains(n)),
                "{name}: {} reaches the root by {:?}, through no knee or thigh marker",
                s.names()[foot],
                path.iter()
                    .map(|&n| s.names()[n].as_str())
                    .collect::<Vec<_>>()
            );
        }
        checked += 1;
    }
    assert!(checked >= 8);
}

#[test]
fn every_fixture_gets_a_valid_tree() {
    for name in trc_fixtures() {
        let loaded = mokey_core::load(&name, &fixture(&name), None, &LoadOptions::default())
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let s = &loaded.skeleton;
        assert_eq!(s.len(), loaded.motion.marker_count(), "{name}");
        assert_eq!(s.order().len(), s.len(), "{name}: every node once");
        assert_eq!(s.order()[0], s.root());
        let mut seen = vec![false; s.len()];
        for &i in s.order() {
            if let Some(p) = s.parent(i) {
                assert!(seen[p], "{name}: {} before its parent", s.names()[i]);
            }
            seen[i] = true;
        }
        // The tree survives its own sidecar text.
        let entries = parse_hierarchy(&s.to_hierarchy_text()).unwrap();
        let again = Skeleton::from_hierarchy(s.names(), &entries, SkeletonSource::Sidecar).unwrap();
        assert_eq!(again.parents(), s.parents(), "{name}");
    }
}

#[test]
fn the_validator_names_what_is_wrong() {
    let n = names(&["Root", "A", "B"]);
    let ok = Skeleton::from_hierarchy(
        &n,
        &[entry("Root", "Global"), entry("A", "Root"), entry("B", "A")],
        SkeletonSource::Given,
    )
    .unwrap();
    assert_eq!(ok.root(), 0);
    assert_eq!(ok.depth(2), 2);

    let cycle = Skeleton::from_hierarchy(
        &n,
        &[entry("Root", "Global"), entry("A", "B"), entry("B", "A")],
        SkeletonSource::Given,
    );
    assert!(
        matches!(cycle, Err(SkeletonError::Cycle { .. })),
        "{cycle:?}"
    );
    let text = cycle.unwrap_err().to_string();
    assert!(text.contains("A") && text.contains("B"), "{text}");

    let unknown = Skeleton::from_hierarchy(
        &n,
        &[
            entry("Root", "Global"),
            entry("A", "Root"),
            entry("B", "Nose"),
        ],
        SkeletonSource::Given,
    );
    assert!(
        matches!(unknown, Err(SkeletonError::UnknownName { ref name, .. }) if name == "Nose"),
        "{unknown:?}"
    );

    let two_roots = Skeleton::from_hierarchy(
        &n,
        &[
            entry("Root", "Global"),
            entry("A", "Global"),
            entry("B", "A"),
        ],
        SkeletonSource::Given,
    );
    assert!(
        matches!(two_roots, Err(SkeletonError::SeveralRoots { .. })),
        "{two_roots:?}"
    );

    let no_root = Skeleton::from_hierarchy(
        &n,
        &[entry("Root", "B"), entry("A", "Root"), entry("B", "A")],
        SkeletonSource::Given,
    );
    assert!(matches!(no_root, Err(SkeletonError::NoRoot)), "{no_root:?}");

    let missing = Skeleton::from_hierarchy(
        &n,
        &[entry("Root", "Global"), entry("A", "Root")],
        SkeletonSource::Given,
    );
    assert!(
        matches!(missing, Err(SkeletonError::NotInHierarchy { ref names }) if names == &["B".to_owned()]),
        "{missing:?}"
    );

    let twice = Skeleton::from_hierarchy(
        &n,
        &[
            entry("Root", "Global"),
            entry("A", "Root"),
            entry("B", "A"),
            entry("B", "Root"),
        ],
        SkeletonSource::Given,
    );
    assert!(
        matches!(twice, Err(SkeletonError::DuplicateChild { .. })),
        "{twice:?}"
    );
}

/// The thesis' extension in the header of a real file: the `Child Parent`
/// lines go between the header values and the `Frame#` row (§8.1).
fn with_header_hierarchy(lines: &str) -> Vec<u8> {
    let original = String::from_utf8(fixture("opensim-core/exampleFormat.trc")).unwrap();
    let mut out: Vec<&str> = original.split('\n').collect();
    out.insert(3, lines);
    out.join("\n").into_bytes()
}

#[test]
fn the_header_extension_gives_the_tree() {
    let bytes = with_header_hierarchy("marker2 Global\nmarker1 marker2\nmarker3 marker1");
    let loaded = mokey_core::load("x.trc", &bytes, None, &LoadOptions::default()).unwrap();
    assert_eq!(loaded.skeleton.source, SkeletonSource::Header);
    assert_eq!(loaded.skeleton.names()[loaded.skeleton.root()], "marker2");
    assert_eq!(loaded.skeleton.parent(2), Some(0));
    // The motion itself is untouched by the extra lines.
    let plain = trc::read(
        &fixture("opensim-core/exampleFormat.trc"),
        &ReadOptions::default(),
    )
    .unwrap();
    assert_eq!(
        plain.motion.positions().len(),
        loaded.motion.positions().len()
    );
}

#[test]
fn a_bad_header_hierarchy_names_its_line() {
    let bytes = with_header_hierarchy("marker2 Global\nmarker1 marker2\nmarker3 elbow");
    let err = mokey_core::load("x.trc", &bytes, None, &LoadOptions::default()).unwrap_err();
    assert_eq!(
        err.to_string(),
        "hierarchy: line 6: `elbow` is not a marker of this motion"
    );
}

#[test]
fn the_sidecar_wins_and_keeps_the_file_plain() {
    let bytes = fixture("opensim-core/exampleFormat.trc");
    let sidecar = "# written by hand\nmarker3\tGlobal\nmarker2\tmarker3\nmarker1\tmarker2\n";
    let loaded = mokey_core::load(
        "example.trc",
        &bytes,
        Some(("example.trc.hierarchy", sidecar)),
        &LoadOptions::default(),
    )
    .unwrap();
    assert_eq!(loaded.skeleton.source, SkeletonSource::Sidecar);
    assert_eq!(loaded.skeleton.root(), 2);
    let err = mokey_core::load(
        "example.trc",
        &bytes,
        Some(("example.trc.hierarchy", "marker3 Global extra\n")),
        &LoadOptions::default(),
    )
    .unwrap_err();
    assert_eq!(
        err.to_string(),
        "example.trc.hierarchy: line 1: expected `Child Parent` (two names), found 3 fields"
    );
}

#[test]
fn an_embedded_hierarchy_is_written_and_read_back() {
    let loaded = mokey_core::load(
        "w.trc",
        &fixture("opensim-core/walk_free_01.trc"),
        None,
        &LoadOptions::default(),
    )
    .unwrap();
    let text = trc::write(
        &loaded.motion,
        &WriteOptions {
            embedded_hierarchy: Some(&loaded.skeleton),
            ..WriteOptions::default()
        },
    );
    let back = mokey_core::load("w.trc", text.as_bytes(), None, &LoadOptions::default()).unwrap();
    assert_eq!(back.skeleton.source, SkeletonSource::Header);
    assert_eq!(back.skeleton.parents(), loaded.skeleton.parents());
}

#[test]
fn too_many_markers_hang_from_the_root_instead_of_filling_memory() {
    // A synthetic cloud of 1 500 markers, one frame: past the inference's
    // limit, so the tree is flat, rooted at the pelvis-named marker.
    let n = 1500;
    let mut names: Vec<String> = (0..n).map(|i| format!("P{i}")).collect();
    names[700] = "Pelvis".to_owned();
    let positions = (0..n)
        .map(|i| glam::DVec3::new(i as f64, 0.0, 0.0))
        .collect();
    let motion = mokey_core::Motion::new(
        names,
        100.0,
        mokey_core::Units::new("mm"),
        vec![1],
        vec![0.0],
        positions,
    );
    let (skeleton, warnings) = Skeleton::infer(&motion);
    assert_eq!(skeleton.root(), 700);
    assert!((0..n).all(|i| i == 700 || skeleton.parent(i) == Some(700)));
    assert!(warnings.iter().any(|w| w.message.contains("1500 markers")));
}
