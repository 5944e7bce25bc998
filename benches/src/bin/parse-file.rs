//! Times `trc::read` and `trc::summarize` (what `mokey info` reads with) on
//! a file already in memory, best of 5 each (no file I/O, no tree
//! inference): `parse-file FILE.trc`.
/// The system allocator with large blocks on huge pages (see `alloc/`).
#[global_allocator]
static ALLOCATOR: mokey_alloc::HugePages = mokey_alloc::HugePages;

use std::time::Instant;

use mokey_core::trc::{self, ReadOptions};

fn main() {
    let path = std::env::args().nth(1).expect("a TRC file");
    let bytes = std::fs::read(&path).expect("reads");
    let mut best = f64::INFINITY;
    let mut frames = 0;
    for _ in 0..5 {
        let t = Instant::now();
        let file = trc::read(&bytes, &ReadOptions::default()).expect("parses");
        best = best.min(t.elapsed().as_secs_f64());
        frames = file.motion.frame_count();
    }
    let mut best_summary = f64::INFINITY;
    for _ in 0..5 {
        let t = Instant::now();
        let summary = trc::summarize(&bytes, &ReadOptions::default()).expect("parses");
        best_summary = best_summary.min(t.elapsed().as_secs_f64());
        assert_eq!(summary.frame_count(), frames);
    }
    let mb = bytes.len() as f64 / 1e6;
    println!(
        "{path}: {frames} frames, read {:.1} ms, {:.0} MB/s; summarize {:.1} ms, {:.0} MB/s",
        best * 1e3,
        mb / best,
        best_summary * 1e3,
        mb / best_summary
    );
}
