//! Arbitrary bytes into the BVH reader, then forward kinematics, the tree and
//! the marker representation: nothing may panic or allocate without bound.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(file) = mokey_core::bvh::read(data) else {
        return;
    };
    let motion = file.to_motion();
    if let Ok(skeleton) = file.skeleton() {
        let _ = mokey_core::pose::Poses::from_markers(&motion, &skeleton);
    }
});
