//! Reduction to a tolerance, as production key reducers are driven (ozz,
//! gltfpack, Unity, Unreal, Maya): the fewest key frames such that every
//! frame recovers within `tolerance_mm` under a [`Norm`] (the frame's worst
//! marker by default, or its mean).
//!
//! - [`fewest`]: the exact minimum, the shortest path over feasible
//!   segments (a segment is feasible when every frame strictly inside it
//!   recovers within the tolerance). Breadth first from frame 0: layer k
//!   holds the frames that end k segments at the least, each reached once,
//!   so a frame is never checked again once reached. Feasibility is not
//!   monotone in the segment's length (a longer segment can be within the
//!   tolerance where a shorter one is not), so segments of every length up
//!   to a bound are tried: the bound is 4× the single pass's longest
//!   segment, at least 64 frames (reported; past it nothing is tried).
//! - [`single_pass`]: the opening window with the same check: from the
//!   last key frame the segment grows while it stays feasible; where it
//!   breaks, the frame before becomes a key frame. One pass, online.
//!
//! Both take `holds`, frames that must be key frames (the foot contact
//! events, [`crate::contact::events`]): no segment spans one.

use crate::extract::Selection;
use crate::measure::Norm;
use crate::pose::Poses;
use crate::recover::Recovery;
use crate::segment::{key, segment_within_norm};

/// A selection within a tolerance, and the longest segment tried for it.
#[derive(Clone, Debug, PartialEq)]
pub struct Reduced {
    pub selection: Selection,
    /// The longest segment (frames) [`fewest`] tried; for
    /// [`single_pass`], its longest segment.
    pub segment_bound: usize,
}

/// The opening window at a tolerance: the segment grows while every frame
/// inside it recovers within `tolerance_mm` under `norm`.
#[must_use]
pub fn single_pass(
    poses: &Poses,
    mode: Recovery,
    tolerance_mm: f64,
    norm: Norm,
    holds: &[usize],
) -> Reduced {
    let frames = poses.frame_count();
    let mut held = holds.iter().copied().peekable();
    let mut keys = vec![0];
    let mut scratch = Vec::new();
    let mut longest = 1;
    let mut a = 0;
    while a + 1 < frames {
        let from = key(poses, a);
        while held.next_if(|&h| h <= a).is_some() {}
        let stop = held.peek().copied().unwrap_or(frames - 1).min(frames - 1);
        let mut b = a + 1;
        while b < stop
            && segment_within_norm(
                poses,
                &from,
                &key(poses, b + 1),
                mode,
                &mut scratch,
                tolerance_mm,
                norm,
            )
        {
            b += 1;
        }
        longest = longest.max(b - a);
        keys.push(b);
        a = b;
    }
    Reduced {
        selection: Selection::from_keyframes(frames, &keys),
        segment_bound: longest,
    }
}

/// The fewest key frames (the first and last frames among them) such that
/// every frame recovers within `tolerance_mm` under `norm`, over segments
/// up to the bound described in the module.
#[must_use]
pub fn fewest(
    poses: &Poses,
    mode: Recovery,
    tolerance_mm: f64,
    norm: Norm,
    holds: &[usize],
) -> Reduced {
    let frames = poses.frame_count();
    if frames <= 2 {
        let keys: Vec<usize> = (0..frames).collect();
        return Reduced {
            selection: Selection::from_keyframes(frames, &keys),
            segment_bound: 1,
        };
    }
    let greedy = single_pass(poses, mode, tolerance_mm, norm, holds).segment_bound;
    let bound = (4 * greedy).max(64).min(frames - 1);
    let mut from = vec![usize::MAX; frames];
    from[0] = 0;
    let mut layer = vec![0];
    let mut scratch = Vec::new();
    let last = frames - 1;
    while from[last] == usize::MAX {
        let mut next = Vec::new();
        for &i in &layer {
            let start = key(poses, i);
            // No segment spans a held frame.
            let next_hold = holds
                .get(holds.partition_point(|&h| h <= i))
                .copied()
                .unwrap_or(last);
            let end = (i + bound).min(last).min(next_hold);
            for (j, reached) in from.iter_mut().enumerate().take(end + 1).skip(i + 1) {
                if *reached == usize::MAX
                    && segment_within_norm(
                        poses,
                        &start,
                        &key(poses, j),
                        mode,
                        &mut scratch,
                        tolerance_mm,
                        norm,
                    )
                {
                    *reached = i;
                    next.push(j);
                }
            }
        }
        // (i, i + 1) is always feasible, so each layer reaches further.
        next.sort_unstable();
        layer = next;
    }
    let mut keys = vec![last];
    let mut at = last;
    while at != 0 {
        at = from[at];
        keys.push(at);
    }
    keys.reverse();
    Reduced {
        selection: Selection::from_keyframes(frames, &keys),
        segment_bound: bound,
    }
}
