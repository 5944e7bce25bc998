//! Arbitrary bytes into the TRC reader, then (if they read) the skeleton
//! inference and the writer: nothing may panic, and what is written must
//! read back to the same motion.
#![no_main]

use libfuzzer_sys::fuzz_target;
use mokey_core::trc::{self, ReadOptions, WriteOptions};

fuzz_target!(|data: &[u8]| {
    let zeros_are_missing = data.first().is_some_and(|b| b & 1 == 1);
    let Ok(file) = trc::read(data, &ReadOptions { zeros_are_missing }) else {
        return;
    };
    let _ = mokey_core::Skeleton::infer(&file.motion);
    let text = trc::write(&file.motion, &WriteOptions::default());
    let back = trc::read(text.as_bytes(), &ReadOptions::default()).expect("written TRC reads");
    assert_eq!(back.motion.marker_names, file.motion.marker_names);
    assert_eq!(back.motion.frame_count(), file.motion.frame_count());
    for (p, q) in back.motion.positions().iter().zip(file.motion.positions()) {
        assert!((p.is_nan() && q.is_nan()) || p == q);
    }
});
