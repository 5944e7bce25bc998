//! Beyond the thesis (its §10.4 and ch. 11 ask for it): a single-pass
//! selection driven by the recovery error itself, and a refinement that
//! moves chosen key frames while the error falls.
//!
//! - [`window`]: the "opening window" of polyline simplification, on the
//!   recovery. From the last key frame a, the segment grows frame by frame
//!   while every frame inside recovers within a tolerance; when frame b
//!   breaks it, b − 1 becomes a key frame. One pass, online: it holds only
//!   the open segment, so it can run while a capture streams, as the
//!   thesis' clusterings can.
//! - [`refine`]: coordinate descent on the total recovery error. Each key
//!   frame in turn moves to the frame between its neighbouring anchors
//!   that makes the two segments around it cheapest; passes repeat until
//!   none moves. The count never changes; the error never rises. It only
//!   looks at a key frame's two segments, so a streaming version would lag
//!   by two segments.

use glam::DVec3;

use crate::extract::{FrameKind, Selection};
use crate::measure::frame_error_mm;
use crate::pose::Poses;
use crate::recover::{Anchor, Recovery, Segment};

/// The most passes [`refine`] makes (each pass moves every key frame at
/// most once; on the fixtures it settles in 2–6).
pub const MAX_PASSES: usize = 12;

/// Total error (mm, summed over frames) of the frames strictly between two
/// anchors; stops and returns +∞ once past `bound`.
fn segment_cost(
    poses: &Poses,
    a: &Anchor,
    b: &Anchor,
    mode: Recovery,
    scratch: &mut Vec<DVec3>,
    bound: f64,
) -> f64 {
    if b.frame <= a.frame + 1 {
        return 0.0;
    }
    let mut seg = Segment::new(poses.rig(), a, b, mode);
    scratch.resize(poses.node_count(), DVec3::ZERO);
    let mut total = 0.0;
    for t in a.frame + 1..b.frame {
        seg.frame_into(t, scratch);
        if let Some(e) = frame_error_mm(poses, t, scratch) {
            total += e;
            if total > bound {
                return f64::INFINITY;
            }
        }
    }
    total
}

/// Whether every frame strictly between key frames `a` and `b` recovers
/// within `tolerance_mm`.
fn segment_within(
    poses: &Poses,
    a: &Anchor,
    b: &Anchor,
    mode: Recovery,
    scratch: &mut Vec<DVec3>,
    tolerance_mm: f64,
) -> bool {
    let mut seg = Segment::new(poses.rig(), a, b, mode);
    scratch.resize(poses.node_count(), DVec3::ZERO);
    for t in a.frame + 1..b.frame {
        seg.frame_into(t, scratch);
        if frame_error_mm(poses, t, scratch).is_some_and(|e| e > tolerance_mm) {
            return false;
        }
    }
    true
}

fn key(poses: &Poses, frame: usize) -> Anchor {
    Anchor {
        frame,
        pose: poses.pose(frame),
    }
}

/// The opening window at a tolerance (mm, per frame): key frames where a
/// segment could grow no further.
#[must_use]
pub fn window(poses: &Poses, mode: Recovery, tolerance_mm: f64) -> Selection {
    window_capped(poses, mode, tolerance_mm, usize::MAX, usize::MAX)
        .unwrap_or_else(|_| unreachable!("no cap"))
}

/// [`window`] with segments at most `longest` frames (a stream's buffer:
/// a key frame is forced there), or, once more than `cap` key frames are
/// placed, an estimate of the count it was heading for.
pub(crate) fn window_capped(
    poses: &Poses,
    mode: Recovery,
    tolerance_mm: f64,
    cap: usize,
    longest: usize,
) -> Result<Selection, usize> {
    let longest = longest.max(2);
    let frames = poses.frame_count();
    if frames <= 2 {
        return Ok(Selection::from_keyframes(
            frames,
            &(0..frames).collect::<Vec<_>>(),
        ));
    }
    let mut keys = vec![0];
    let mut a = key(poses, 0);
    let mut b = 2;
    let mut scratch = Vec::new();
    // Linear recovery: every frame's own positions once, and each check
    // straight from them (no per-check set-up).
    let n = poses.node_count();
    let anchors: Vec<DVec3> = if mode == Recovery::Linear {
        poses.reconstruct_all()
    } else {
        Vec::new()
    };
    let within = |a: &Anchor, b: usize, scratch: &mut Vec<DVec3>| {
        if mode != Recovery::Linear {
            return segment_within(poses, a, &key(poses, b), mode, scratch, tolerance_mm);
        }
        let (xa, xb) = (
            &anchors[a.frame * n..(a.frame + 1) * n],
            &anchors[b * n..(b + 1) * n],
        );
        scratch.resize(n, DVec3::ZERO);
        let span = (b - a.frame) as f64;
        for t in a.frame + 1..b {
            let u = (t - a.frame) as f64 / span;
            for ((o, p), q) in scratch.iter_mut().zip(xa).zip(xb) {
                *o = p.lerp(*q, u);
            }
            if frame_error_mm(poses, t, scratch).is_some_and(|e| e > tolerance_mm) {
                return false;
            }
        }
        true
    };
    while b < frames {
        if b - a.frame <= longest && within(&a, b, &mut scratch) {
            b += 1;
            continue;
        }
        keys.push(b - 1);
        // With the last frame still to come.
        if keys.len() + 1 > cap {
            let pace = (keys.len() + 1) as f64 / b as f64;
            return Err(((pace * frames as f64) as usize).max(cap + 1));
        }
        a = key(poses, b - 1);
        b += 1;
    }
    keys.push(frames - 1);
    Ok(Selection::from_keyframes(frames, &keys))
}

/// The largest per-frame error of recovering the whole motion from its
/// first and last frames: at this tolerance the window keeps two key
/// frames.
#[must_use]
pub fn window_ceiling_mm(poses: &Poses, mode: Recovery) -> f64 {
    let frames = poses.frame_count();
    if frames <= 2 {
        return 1.0;
    }
    let (a, b) = (key(poses, 0), key(poses, frames - 1));
    let mut seg = Segment::new(poses.rig(), &a, &b, mode);
    let mut scratch = vec![DVec3::ZERO; poses.node_count()];
    let mut worst: f64 = 0.0;
    for t in 1..frames - 1 {
        seg.frame_into(t, &mut scratch);
        if let Some(e) = frame_error_mm(poses, t, &scratch) {
            worst = worst.max(e);
        }
    }
    worst.max(1e-6) * 1.001
}

/// Moves key frames (never frame 0 or the last, never a reference frame)
/// while the total recovery error falls. Reference frames stay anchors
/// with their cluster's pose.
#[must_use]
pub fn refine(poses: &Poses, mode: Recovery, selection: &Selection) -> Selection {
    let mut r = Refiner::new(poses, mode, selection);
    while !r.step(poses, usize::MAX) {}
    r.finish()
}

/// [`refine`] a few key frames at a time (pass the same poses each time),
/// so that a UI can spread it over frames with a progress bar.
#[derive(Clone, Debug)]
pub struct Refiner {
    mode: Recovery,
    anchors: Vec<Anchor>,
    movable: Vec<bool>,
    /// Cost of the segment after each anchor, kept current.
    after: Vec<f64>,
    kinds: Vec<FrameKind>,
    centres: Vec<crate::extract::Centre>,
    pass: usize,
    /// The next anchor to try in this pass.
    next: usize,
    moved: bool,
    done: bool,
}

impl Refiner {
    #[must_use]
    pub fn new(poses: &Poses, mode: Recovery, selection: &Selection) -> Self {
        let frames = poses.frame_count();
        let anchors = selection.anchors(poses);
        let movable: Vec<bool> = anchors
            .iter()
            .map(|a| {
                a.frame != 0
                    && a.frame + 1 != frames
                    && matches!(selection.kinds[a.frame], FrameKind::Key { .. })
            })
            .collect();
        let mut scratch = Vec::new();
        let after: Vec<f64> = anchors
            .windows(2)
            .map(|w| segment_cost(poses, &w[0], &w[1], mode, &mut scratch, f64::INFINITY))
            .collect();
        let done = anchors.len() < 3;
        Self {
            mode,
            anchors,
            movable,
            after,
            kinds: selection.kinds.clone(),
            centres: selection.centres.clone(),
            pass: 0,
            next: 1,
            moved: false,
            done,
        }
    }

    /// The share of the anchors tried in this pass (passes after the
    /// first are usually short), 0–1.
    #[must_use]
    pub fn progress(&self) -> f64 {
        if self.done {
            return 1.0;
        }
        let per_pass = self.anchors.len().saturating_sub(2).max(1) as f64;
        let within = (self.next.saturating_sub(1) as f64 / per_pass).min(1.0);
        // Each later pass fills half the rest.
        let base = 1.0 - 0.5f64.powi(self.pass as i32);
        base + (1.0 - base) * 0.5 * within
    }

    /// Passes so far.
    #[must_use]
    pub fn passes(&self) -> usize {
        self.pass
    }

    /// Tries up to `keys` more key frames; returns whether it is done.
    pub fn step(&mut self, poses: &Poses, keys: usize) -> bool {
        let mut scratch = Vec::new();
        let mut tried = 0;
        while !self.done && tried < keys {
            if self.next + 1 >= self.anchors.len() {
                // The end of a pass.
                self.pass += 1;
                if !self.moved || self.pass >= MAX_PASSES {
                    self.done = true;
                    break;
                }
                self.moved = false;
                self.next = 1;
                continue;
            }
            let i = self.next;
            self.next += 1;
            if !self.movable[i] {
                continue;
            }
            tried += 1;
            self.try_anchor(poses, i, &mut scratch);
        }
        self.done
    }

    fn try_anchor(&mut self, poses: &Poses, i: usize, scratch: &mut Vec<DVec3>) {
        let (anchors, after, mode) = (&self.anchors, &self.after, self.mode);
        let (lo, hi) = (anchors[i - 1].frame + 1, anchors[i + 1].frame - 1);
        let here = anchors[i].frame;
        let mut best = (after[i - 1] + after[i], here, after[i - 1], after[i]);
        for q in lo..=hi {
            if q == here {
                continue;
            }
            let candidate = key(poses, q);
            // Nearer by more than rounding, so that equal costs keep the key
            // frame where it is.
            let bar = best.0 * (1.0 - 1e-12) - 1e-12;
            let left = segment_cost(poses, &anchors[i - 1], &candidate, mode, scratch, bar);
            if !left.is_finite() {
                continue;
            }
            let right = segment_cost(
                poses,
                &candidate,
                &anchors[i + 1],
                mode,
                scratch,
                bar - left,
            );
            if left + right < bar {
                best = (left + right, q, left, right);
            }
        }
        if best.1 != here {
            let kind = self.kinds[here];
            self.kinds[here] = FrameKind::Interpolated;
            self.kinds[best.1] = kind;
            self.anchors[i] = key(poses, best.1);
            self.after[i - 1] = best.2;
            self.after[i] = best.3;
            self.moved = true;
        }
    }

    /// The refined selection (as far as it got).
    #[must_use]
    pub fn finish(self) -> Selection {
        Selection {
            kinds: self.kinds,
            centres: self.centres,
        }
    }
}
