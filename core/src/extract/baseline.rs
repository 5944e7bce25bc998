//! The baselines every method is measured against on the same recovery:
//! uniform sampling and curve simplification (Lim & Thalmann 2001).

use glam::DVec3;

use crate::pose::Poses;
use crate::recover::Recovery;
use crate::segment::{key, walk_segment};

use super::selection::Selection;

/// `count` key frames evenly spaced, first and last included.
#[must_use]
pub fn uniform(frames: usize, count: usize) -> Selection {
    Selection::from_keyframes(frames, &uniform_frames(frames, count))
}

fn uniform_frames(frames: usize, count: usize) -> Vec<usize> {
    if frames == 0 {
        return Vec::new();
    }
    let count = count.clamp(2.min(frames), frames);
    if count == 1 {
        return vec![0];
    }
    let mut keys: Vec<usize> = (0..count)
        .map(|k| ((k as f64) * (frames - 1) as f64 / (count - 1) as f64).round() as usize)
        .collect();
    keys.dedup();
    keys
}

/// Per-frame errors (mm) of the frames strictly between key frames `a` and
/// `b` when only those two are anchors, skipping frames where the file has
/// no marker. Calls `each(frame, error)`.
pub(super) fn segment_errors(
    poses: &Poses,
    a: usize,
    b: usize,
    mode: Recovery,
    scratch: &mut Vec<DVec3>,
    mut each: impl FnMut(usize, f64),
) {
    if b <= a + 1 {
        return;
    }
    walk_segment(
        poses,
        &key(poses, a),
        &key(poses, b),
        mode,
        scratch,
        |t, e| {
            each(t, e);
            true
        },
    );
}

/// Curve simplification (Lim & Thalmann 2001): from the first and last
/// frames, insert the frame of largest recovery error until `count` key
/// frames, or until no frame's error exceeds `tolerance_mm`.
#[must_use]
pub fn simplify(
    poses: &Poses,
    mode: Recovery,
    count: Option<usize>,
    tolerance_mm: Option<f64>,
) -> Selection {
    let frames = poses.frame_count();
    if frames <= 2 {
        return Selection::from_keyframes(frames, &(0..frames).collect::<Vec<_>>());
    }
    let target = count.unwrap_or(frames).clamp(2, frames);
    let mut keys = vec![0, frames - 1];
    let mut scratch = Vec::new();
    // Each segment's worst frame: (error, frame, a, b), in a max-heap.
    let worst = |a: usize, b: usize, scratch: &mut Vec<DVec3>| {
        let mut best: Option<(f64, usize)> = None;
        segment_errors(poses, a, b, mode, scratch, |t, e| {
            if best.is_none_or(|(be, _)| e > be) {
                best = Some((e, t));
            }
        });
        // A segment with no frame to add (or none with markers): pick its
        // middle frame at zero error, so counts are still met.
        best.or_else(|| (b > a + 1).then_some((0.0, (a + b) / 2)))
    };
    let mut heap = std::collections::BinaryHeap::new();
    if let Some((e, t)) = worst(0, frames - 1, &mut scratch) {
        heap.push(Entry {
            error: e,
            frame: t,
            a: 0,
            b: frames - 1,
        });
    }
    while keys.len() < target {
        let Some(top) = heap.pop() else { break };
        if tolerance_mm.is_some_and(|tol| top.error <= tol) {
            break;
        }
        keys.push(top.frame);
        for (a, b) in [(top.a, top.frame), (top.frame, top.b)] {
            if let Some((e, t)) = worst(a, b, &mut scratch) {
                heap.push(Entry {
                    error: e,
                    frame: t,
                    a,
                    b,
                });
            }
        }
    }
    keys.sort_unstable();
    Selection::from_keyframes(frames, &keys)
}

#[derive(Debug, PartialEq)]
struct Entry {
    error: f64,
    frame: usize,
    a: usize,
    b: usize,
}

impl Eq for Entry {}

impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Entry {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        // Largest error first; earlier frame first among equals.
        self.error
            .total_cmp(&other.error)
            .then_with(|| other.frame.cmp(&self.frame))
    }
}
