//! Arbitrary bytes into the HTR reader, then the figure, forward kinematics
//! and the skeletal representation: nothing may panic or allocate without
//! bound. Seeded with HTR written from the BVH fixtures and the thesis'
//! completed excerpt.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(file) = mokey_core::htr::read(data) else {
        return;
    };
    let figure = file.articulated();
    let _ = figure.forward();
    let _ = mokey_core::pose::Poses::from_articulated(&figure);
});
