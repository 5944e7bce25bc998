//! Arbitrary bytes into the TRC reader, then (if they read) the skeleton
//! inference and the writer: nothing may panic, and what is written must
//! read back to the same motion. The summary reader behind `mokey info`
//! must give the full read's counts, warnings and first error.
#![no_main]

use libfuzzer_sys::fuzz_target;
use mokey_core::trc::{self, ReadOptions, WriteOptions};

fuzz_target!(|data: &[u8]| {
    let zeros_are_missing = data.first().is_some_and(|b| b & 1 == 1);
    let options = ReadOptions { zeros_are_missing };
    let full = trc::read(data, &options);
    let summary = trc::summarize(data, &options);
    let file = match (full, summary) {
        (Err(a), Err(b)) => {
            assert_eq!(a, b);
            return;
        }
        (Ok(file), Ok(summary)) => {
            assert_eq!(summary.frame_numbers, file.motion.frame_numbers);
            assert_eq!(summary.missing_per_marker, file.motion.missing_per_marker());
            assert_eq!(format!("{:?}", summary.warnings), format!("{:?}", file.warnings));
            file
        }
        (a, b) => panic!("read {:?}, summary {:?}", a.err(), b.err()),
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
