//! Long motions for the benchmarks, built at bench time by tiling a real
//! fixture (no big file is committed).

use mokey_core::Motion;
use mokey_core::trc::{self, ReadOptions};

/// A fixture repeated end to end until it has at least `min_frames` frames,
/// frame numbers and times continuing across the copies.
///
/// # Panics
/// If the fixture does not read: the benchmark cannot run without it.
#[must_use]
pub fn tiled_motion(fixture: &str, min_frames: usize) -> Motion {
    tiled_motion_with(fixture, min_frames, ReadOptions::default())
}

/// [`tiled_motion`] with read options (zeros as gaps, say).
///
/// # Panics
/// If the fixture does not read.
#[must_use]
pub fn tiled_motion_with(fixture: &str, min_frames: usize, options: ReadOptions) -> Motion {
    let bytes = mokey_tests::fixture(fixture);
    let m = trc::read(&bytes, &options)
        .unwrap_or_else(|e| panic!("{fixture}: {e}"))
        .motion;
    let copies = min_frames.div_ceil(m.frame_count().max(1));
    let frames = copies * m.frame_count();
    let dt = 1.0 / m.frame_rate_hz;
    let frame_numbers = (0..frames as i64).map(|k| k + 1).collect();
    let times = (0..frames).map(|k| k as f64 * dt).collect();
    let mut positions = Vec::with_capacity(frames * m.marker_count());
    for _ in 0..copies {
        positions.extend_from_slice(m.positions());
    }
    let mut tiled = Motion::new(
        m.marker_names.clone(),
        m.frame_rate_hz,
        m.units.clone(),
        frame_numbers,
        times,
        positions,
    );
    tiled.trc_header = m.trc_header;
    tiled.trc_header.orig_num_frames = None;
    tiled
}
