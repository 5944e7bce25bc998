//! Long motions for the benchmarks, built at bench time by tiling a real
//! fixture (no big file is committed): [`mokey_tests::tiled_motion`],
//! which the app's tests use too.

pub use mokey_tests::{tiled_motion, tiled_motion_with};
