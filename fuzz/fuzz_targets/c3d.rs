//! Arbitrary bytes into the C3D reader, then the loader (tree inference and
//! the marker representation): nothing may panic, read out of bounds or
//! allocate without bound. Seeded with the C3D fixtures.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let zeros_are_missing = data.get(2).is_some_and(|b| b & 1 == 1);
    let options = mokey_core::c3d::ReadOptions { zeros_are_missing };
    let Ok(file) = mokey_core::c3d::read(data, &options) else {
        return;
    };
    let motion = file.motion;
    if motion.marker_count() > 0 {
        let (skeleton, _) = mokey_core::Skeleton::infer(&motion);
        let _ = mokey_core::pose::Poses::from_markers(&motion, &skeleton);
    }
});
