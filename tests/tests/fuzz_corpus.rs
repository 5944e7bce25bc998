//! Every input the fuzzer kept (`fuzz/corpus/trc`) runs through the reader,
//! the skeleton inference and the writer again in `cargo test`, so what the
//! fuzzer once found stays fixed without nightly or cargo-fuzz.

use mokey_core::trc::{self, ReadOptions, WriteOptions};

#[test]
fn the_fuzz_corpus_reads_or_errs_and_round_trips() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz/corpus/trc");
    let mut count = 0;
    let mut read_ok = 0;
    for entry in std::fs::read_dir(&dir)
        .expect("fuzz/corpus/trc exists")
        .flatten()
    {
        let bytes = std::fs::read(entry.path()).expect("corpus file reads");
        count += 1;
        let zeros_are_missing = bytes.first().is_some_and(|b| b & 1 == 1);
        let Ok(file) = trc::read(&bytes, &ReadOptions { zeros_are_missing }) else {
            continue;
        };
        read_ok += 1;
        let _ = mokey_core::Skeleton::infer(&file.motion);
        let text = trc::write(&file.motion, &WriteOptions::default());
        let back = trc::read(text.as_bytes(), &ReadOptions::default()).unwrap_or_else(|e| {
            panic!(
                "{}: written file does not read: {e}",
                entry.path().display()
            )
        });
        assert_eq!(back.motion.marker_names, file.motion.marker_names);
        for (p, q) in back.motion.positions().iter().zip(file.motion.positions()) {
            assert!(
                (p.is_nan() && q.is_nan()) || p == q,
                "{}",
                entry.path().display()
            );
        }
    }
    assert!(count >= 100, "only {count} corpus files");
    assert!(read_ok >= 10, "only {read_ok} corpus files read as TRC");
}

#[test]
fn the_bvh_fuzz_corpus_reads_or_errs() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz/corpus/bvh");
    let mut count = 0;
    for entry in std::fs::read_dir(&dir)
        .expect("fuzz/corpus/bvh exists")
        .flatten()
    {
        let bytes = std::fs::read(entry.path()).expect("corpus file reads");
        count += 1;
        if let Ok(file) = mokey_core::bvh::read(&bytes) {
            let motion = file.to_motion();
            if let Ok(skeleton) = file.skeleton() {
                let _ = mokey_core::pose::Poses::from_markers(&motion, &skeleton);
            }
        }
    }
    assert!(count >= 3, "only {count} corpus files");
}

#[test]
fn the_c3d_fuzz_corpus_reads_or_errs() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz/corpus/c3d");
    let (mut count, mut read_ok) = (0, 0);
    for entry in std::fs::read_dir(&dir)
        .expect("fuzz/corpus/c3d exists")
        .flatten()
    {
        let bytes = std::fs::read(entry.path()).expect("corpus file reads");
        count += 1;
        let zeros_are_missing = bytes.get(2).is_some_and(|b| b & 1 == 1);
        let options = mokey_core::c3d::ReadOptions { zeros_are_missing };
        if let Ok(file) = mokey_core::c3d::read(&bytes, &options) {
            read_ok += 1;
            let motion = file.motion;
            if motion.marker_count() > 0 {
                let (skeleton, _) = mokey_core::Skeleton::infer(&motion);
                let _ = mokey_core::pose::Poses::from_markers(&motion, &skeleton);
            }
        }
    }
    assert!(count >= 100, "only {count} corpus files");
    assert!(read_ok >= 10, "only {read_ok} corpus files read as C3D");
}

#[test]
fn the_htr_fuzz_corpus_reads_or_errs() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz/corpus/htr");
    let (mut count, mut read_ok) = (0, 0);
    for entry in std::fs::read_dir(&dir)
        .expect("fuzz/corpus/htr exists")
        .flatten()
    {
        let bytes = std::fs::read(entry.path()).expect("corpus file reads");
        count += 1;
        if let Ok(file) = mokey_core::htr::read(&bytes) {
            read_ok += 1;
            let figure = file.articulated();
            let _ = figure.forward();
            let _ = mokey_core::pose::Poses::from_articulated(&figure);
        }
    }
    assert!(count >= 2, "only {count} corpus files");
    assert!(read_ok >= 2, "only {read_ok} corpus files read as HTR");
}

/// The key-frame reader's corpus (`fuzz run keyfile`): every input reads or
/// errs, what reads recovers (when small, as the target runs it) with a
/// sample exactly where its mask says, and writes back to what it read.
#[test]
fn the_keyfile_fuzz_corpus_reads_or_errs_and_writes_back() {
    use mokey_core::keyfile::KeyFile;
    let (mut count, mut read_ok) = (0, 0);
    for (path, bytes) in mokey_tests::fuzz_corpus("keyfile") {
        count += 1;
        let Ok(file) = KeyFile::from_bytes(&bytes) else {
            continue;
        };
        read_ok += 1;
        if file.recovery_bytes() <= 4 << 20 {
            let shown = file.recover_as_source();
            assert_eq!(shown.len(), file.frames * file.rig.node_count());
            if let Some(mask) = &file.presence {
                let missing = shown
                    .iter()
                    .filter(|p| !mokey_core::motion::is_present(**p))
                    .count();
                // A recovered value may itself be NaN in a hostile file;
                // every masked sample is blank at least.
                assert!(missing >= mask.missing_count(), "{}", path.display());
            }
        }
        let again = KeyFile::from_bytes(&file.to_bytes())
            .unwrap_or_else(|e| panic!("{}: written file does not read: {e}", path.display()));
        assert_eq!(again.to_bytes(), file.to_bytes(), "{}", path.display());
    }
    assert!(count >= 7, "only {count} corpus files");
    assert!(
        read_ok >= 7,
        "only {read_ok} corpus files read as key-frame files"
    );
}
