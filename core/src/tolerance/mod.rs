//! Reduction to a tolerance, as production key reducers are driven (ozz,
//! gltfpack, Unity, Unreal, Maya): the fewest key frames such that every
//! frame recovers within `tolerance_mm` under a [`Norm`] (the frame's worst
//! marker by default, or its mean).
//!
//! - [`fewest`]: the exact minimum, the shortest path over feasible
//!   segments (a segment is feasible when every frame strictly inside it
//!   recovers within the tolerance). Breadth first from frame 0: layer k
//!   holds the frames that end k segments at the least, each reached once,
//!   so a frame is never checked again once reached; before a layer is
//!   spread, each of its frames tries the last frame, and the search ends
//!   when one reaches it. Feasibility is not monotone in the segment's
//!   length (a longer segment can be within the tolerance where a shorter
//!   one is not), so segments of every length up to a bound are tried: the
//!   bound is 4× the opening window's longest segment, at least 64 frames
//!   (reported; past it nothing is tried).
//! - [`opening_window`]: from the last key frame the segment grows while it
//!   stays feasible; where it breaks, the frame before becomes a key
//!   frame. One pass, online, a segment behind.
//! - [`single_pass`]: the opening window with one segment of look-ahead
//!   (the product's default): a few more checks per key frame, and on the
//!   four experiment motions at 1, 2, 5 and 10 mm the exact minimum's
//!   count in all 16 (`docs/decisions.md`).
//!
//! Segments are checked by `probe`: running sums make the cubic fit
//! cheap from one start, and the frame that failed last is tried first.
//! All three take `holds`, frames that must be key frames (the foot
//! contact events, [`crate::contact::events`]): no segment spans one.

mod probe;

use probe::Checker;

use crate::extract::Selection;
use crate::measure::Norm;
use crate::pose::Poses;
use crate::recover::Recovery;

/// What a tolerance bounds: every frame's error, under `norm` with each
/// marker's distance multiplied by its weight
/// ([`crate::measure::FrameNorm`]), within `mm`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bound<'a> {
    pub mm: f64,
    pub norm: Norm,
    /// Per node (empty: every weight 1).
    pub weights: &'a [f64],
}

impl Bound<'_> {
    /// Every weight 1.
    #[must_use]
    pub const fn new(mm: f64, norm: Norm) -> Self {
        Self {
            mm,
            norm,
            weights: &[],
        }
    }
}

/// A selection within a tolerance, and the longest segment tried for it.
#[derive(Clone, Debug, PartialEq)]
pub struct Reduced {
    pub selection: Selection,
    /// The longest segment (frames) [`fewest`] tried; for
    /// [`single_pass`], its longest segment.
    pub segment_bound: usize,
}

/// The opening window at a tolerance: the segment grows while every frame
/// inside it recovers within `tolerance_mm` under `norm`; where it
/// breaks, the frame before becomes a key frame.
#[must_use]
pub fn opening_window(
    poses: &Poses,
    mode: Recovery,
    bound: &Bound<'_>,
    holds: &[usize],
) -> Reduced {
    let checker = Checker::new(poses, mode, bound);
    pass(poses.frame_count(), holds, |a, stop| {
        let mut start = checker.start(a);
        let mut b = a + 1;
        while b < stop && checker.within(&mut start, b + 1) {
            b += 1;
        }
        b
    })
}

/// The single pass at a tolerance, with one segment of look-ahead: from
/// each key frame, the ends within the tolerance are found up to twice
/// the farthest one (a longer segment can hold where a shorter one does
/// not); of the [`CANDIDATES`] farthest, the next key frame is the one
/// from which the segment after reaches farthest. Online, two segments
/// behind.
#[must_use]
pub fn single_pass(poses: &Poses, mode: Recovery, bound: &Bound<'_>, holds: &[usize]) -> Reduced {
    let checker = Checker::new(poses, mode, bound);
    let frames = poses.frame_count();
    pass(frames, holds, |a, stop| {
        // The ends are screened (`probe`): the one taken is checked
        // exactly, the next nearer one taken where it fails.
        let ends = checker.ends(a, stop);
        let exact = |e: usize| checker.exact(&mut checker.start(a), e);
        let nearest_exact = |e: usize| {
            ends.iter()
                .rev()
                .copied()
                .filter(|&f| f <= e)
                .find(|&f| exact(f))
                .unwrap_or(a + 1)
        };
        let far = *ends.last().unwrap_or(&(a + 1));
        if far == stop {
            return nearest_exact(far);
        }
        // An end from which one segment reaches the stop, when the stop
        // is as near as the look-ahead goes: the pass ends there.
        let reach = 2 * (far - a).max(1);
        if let Some(&e) = ends
            .iter()
            .rev()
            .filter(|&&e| stop - e <= reach)
            .find(|&&e| exact(e) && checker.within(&mut checker.start(e), stop))
        {
            return e;
        }
        let next_stop = |e: usize| {
            holds
                .get(holds.partition_point(|&h| h <= e))
                .copied()
                .unwrap_or(frames - 1)
                .min(frames - 1)
        };
        let best = ends
            .iter()
            .rev()
            .take(CANDIDATES)
            .map(|&e| {
                (
                    checker
                        .ends(e, next_stop(e))
                        .last()
                        .copied()
                        .unwrap_or(e + 1),
                    e,
                )
            })
            .max()
            .map_or(far, |(_, e)| e);
        nearest_exact(best)
    })
}

/// How many of the farthest ends [`single_pass`] weighs by the reach of
/// the segment after.
pub const CANDIDATES: usize = 4;

/// A pass from frame 0: `next(a, stop)` gives the key frame after `a`
/// (at most `stop`, the next held frame or the last).
fn pass(frames: usize, holds: &[usize], mut next: impl FnMut(usize, usize) -> usize) -> Reduced {
    let mut held = holds.iter().copied().peekable();
    let mut keys = vec![0];
    let mut longest = 1;
    let mut a = 0;
    while a + 1 < frames {
        while held.next_if(|&h| h <= a).is_some() {}
        let stop = held.peek().copied().unwrap_or(frames - 1).min(frames - 1);
        let b = next(a, stop).clamp(a + 1, stop);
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
pub fn fewest(poses: &Poses, mode: Recovery, bound: &Bound<'_>, holds: &[usize]) -> Reduced {
    let frames = poses.frame_count();
    if frames <= 2 {
        let keys: Vec<usize> = (0..frames).collect();
        return Reduced {
            selection: Selection::from_keyframes(frames, &keys),
            segment_bound: 1,
        };
    }
    let greedy = opening_window(poses, mode, bound, holds).segment_bound;
    let longest = (4 * greedy).max(64).min(frames - 1);
    let mut from = vec![usize::MAX; frames];
    from[0] = 0;
    let mut layer = vec![0];
    let checker = Checker::new(poses, mode, bound);
    let last = frames - 1;
    // The end of the segments from `i`: its bound, or the next held frame
    // (no segment spans one).
    let end_of = |i: usize| {
        let next_hold = holds
            .get(holds.partition_point(|&h| h <= i))
            .copied()
            .unwrap_or(last);
        (i + longest).min(last).min(next_hold)
    };
    while from[last] == usize::MAX {
        // The last frame first: when a frame of this layer reaches it,
        // the path is found and the layer need not be spread.
        if let Some(&i) = layer
            .iter()
            .find(|&&i| end_of(i) == last && checker.within(&mut checker.start(i), last))
        {
            from[last] = i;
            break;
        }
        let mut next = Vec::new();
        for &i in &layer {
            let mut start = checker.start(i);
            let end = end_of(i);
            let ends = from.iter_mut().enumerate().take(end.min(last - 1) + 1);
            for (j, reached) in ends.skip(i + 1) {
                if *reached == usize::MAX && checker.within(&mut start, j) {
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
        segment_bound: longest,
    }
}
