//! Beyond the thesis (its §10.4 and ch. 11 ask for it): a refinement that
//! moves chosen key frames while the error falls.
//!
//! [`refine`] is coordinate descent on the total recovery error. Each key
//! frame in turn moves to the frame between its neighbouring anchors that
//! makes the two segments around it cheapest; passes repeat until none
//! moves. The count never changes; the error never rises. It only looks at
//! a key frame's two segments, so a streaming version would lag by two
//! segments. The linear refinement passes a candidate whose cost a floor
//! puts at or past the bar (`LinearAnchors::best`), and gives what
//! measuring every candidate gives, to the bit (`refine_exhaustive` and its
//! tests).

use glam::DVec3;

use crate::extract::{FrameKind, Selection};
use crate::measure::frame_error_mm;
use crate::pose::Poses;
use crate::recover::{Anchor, Recovery};
use crate::segment::{Reconstructed, key, lerp_into, segment_cost, velocity_step};

/// The most passes [`refine`] makes (each pass moves every key frame at
/// most once; on the fixtures it settles in 2–6).
pub const MAX_PASSES: usize = 12;

/// Moves key frames (never frame 0 or the last, never a reference frame)
/// while the total recovery error falls. Reference frames stay anchors
/// with their cluster's pose.
#[must_use]
pub fn refine(poses: &Poses, mode: Recovery, selection: &Selection) -> Selection {
    let mut r = Refiner::new(poses, mode, selection);
    while !r.step(poses, usize::MAX) {}
    r.finish()
}

/// [`refine`] measuring every candidate's segments as the slerp path does
/// (a segment set up afresh for each, every frame measured up to the
/// bar), with none of linear recovery's shortcuts: what they must not
/// change, for the tests.
#[cfg(any(test, feature = "testing"))]
#[must_use]
pub fn refine_exhaustive(poses: &Poses, mode: Recovery, selection: &Selection) -> Selection {
    let mut r = Refiner::new(poses, mode, selection);
    r.linear = None;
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
    /// Linear recovery: positions reconstructed once (see [`LinearAnchors`]).
    linear: Option<LinearAnchors>,
}

/// Under linear recovery a segment's cost interpolates its two anchors'
/// positions, and [`segment_cost`] reconstructed both for every candidate
/// frame a key frame was tried at. Here every frame's own positions (a key
/// frame's, and every candidate's) are reconstructed once, and a reference
/// frame's (its centre's pose at its root) once per refinement: the same
/// positions, interpolated and measured the same way, to the bit.
#[derive(Clone, Debug)]
struct LinearAnchors {
    frames: std::sync::Arc<Reconstructed>,
    /// Per anchor, its positions where they are not its frame's own (a
    /// reference frame's); those anchors never move.
    reference: Vec<Option<Vec<DVec3>>>,
}

impl LinearAnchors {
    fn new(poses: &Poses, anchors: &[Anchor], kinds: &[FrameKind]) -> Self {
        let reference = anchors
            .iter()
            .map(|a| {
                (!matches!(kinds[a.frame], FrameKind::Key { .. })).then(|| {
                    let mut x = vec![DVec3::ZERO; poses.node_count()];
                    poses.reconstruct_into(&a.pose, &mut x);
                    x
                })
            })
            .collect();
        Self {
            frames: std::sync::Arc::new(Reconstructed::new(poses, Recovery::Linear)),
            reference,
        }
    }

    /// Anchor `i`'s positions, at frame `frame`.
    fn anchor(&self, i: usize, frame: usize) -> &[DVec3] {
        self.reference[i]
            .as_deref()
            .unwrap_or_else(|| self.frames.row(frame))
    }

    /// [`segment_cost`] between positions `xa` at frame `a` and `xb` at
    /// frame `b`, with no bound (every frame measured, summed in the same
    /// order), handing `record(t, error)` each frame (−∞ for a frame with
    /// no marker).
    fn cost(
        poses: &Poses,
        (a, xa): (usize, &[DVec3]),
        (b, xb): (usize, &[DVec3]),
        scratch: &mut Vec<DVec3>,
        mut record: impl FnMut(usize, f64),
    ) -> f64 {
        if b <= a + 1 {
            return 0.0;
        }
        scratch.resize(xa.len(), DVec3::ZERO);
        let steps = (b - a) as f64;
        let mut total = 0.0;
        for t in a + 1..b {
            lerp_into(scratch, xa, xb, (t - a) as f64 / steps);
            let error = frame_error_mm(poses, t, scratch);
            record(t, error.unwrap_or(f64::NEG_INFINITY));
            if let Some(e) = error {
                total += e;
            }
        }
        total
    }

    /// The cheapest frame for anchor `i` between its neighbours (see
    /// [`Refiner::try_anchor`]), from `best` (its cost where it is, the
    /// frame, the two segments' costs), every candidate's two segments
    /// measured as [`segment_cost`] measures them, except where a bound
    /// shows the candidate cannot be nearer than the bar.
    ///
    /// The bound: with key frame a before and b after, frame t of the left
    /// segment recovers at x_a + (t − a)·v_q, v_q = (x_q − x_a)/(q − a), for
    /// a candidate q, and of the right one at x_b + (b − t)·w_q,
    /// w_q = (x_q − x_b)/(b − q). From the candidate where a frame was last
    /// measured to this one, its error falls by at most (t − a) (or
    /// (b − t)) times the drift Σ over the steps of Σ_m |v_{q+1} − v_q|
    /// (or of w), divided by its marker count ([`Reconstructed`]). The sum
    /// of those floors, each less a margin far above rounding, is at most
    /// the candidate's cost; where it reaches the bar the candidate is
    /// passed. Frames not measured yet count 0.
    fn best(
        &self,
        poses: &Poses,
        (a, i, b): (usize, usize, usize),
        mut best: (f64, usize, f64, f64),
        scratch: &mut Vec<DVec3>,
    ) -> (f64, usize, f64, f64) {
        let rows = &self.frames;
        let (xa, xb) = (self.anchor(i - 1, a), self.anchor(i + 1, b));
        let here = best.1;
        let mm = poses.mm_per_unit();
        let margin = rows.margin_mm;
        // Per frame strictly between a and b (at t − a − 1): its error in
        // the left and in the right segment when last measured, and the
        // drift then.
        let unmeasured = (f64::NEG_INFINITY, 0.0);
        let mut left_at = vec![unmeasured; b - a - 1];
        let mut right_at = vec![unmeasured; b - a - 1];
        let (mut v, mut w) = (Vec::new(), Vec::new());
        let (mut drift_left, mut drift_right) = (0.0f64, 0.0f64);
        for q in a + 1..b {
            // The velocities at q, and the drifts from q − 1.
            let xq = rows.row(q);
            let (to_a, to_b) = (1.0 / (q - a) as f64, 1.0 / (b - q) as f64);
            let vq = xq.iter().zip(xa).map(|(x, p)| (*x - *p) * to_a);
            let wq = xq.iter().zip(xb).map(|(x, p)| (*x - *p) * to_b);
            if q == a + 1 {
                v.extend(vq);
                w.extend(wq);
            } else {
                drift_left += velocity_step(&mut v, vq);
                drift_right += velocity_step(&mut w, wq);
            }
            if q == here {
                continue;
            }
            // Nearer by more than rounding, so that equal costs keep the key
            // frame where it is.
            let bar = best.0 * (1.0 - 1e-12) - 1e-12;
            let floor = |(error, then): (f64, f64), reach: usize, drift: f64, t: usize| {
                let fall = reach as f64 * (drift - then) * mm / rows.present[t];
                // NaN (an infinite drift, no marker) counts 0.
                (error - fall - margin).max(0.0)
            };
            let mut least = 0.0;
            for t in a + 1..q {
                least += floor(left_at[t - a - 1], t - a, drift_left, t);
            }
            for t in q + 1..b {
                least += floor(right_at[t - a - 1], b - t, drift_right, t);
            }
            if least >= bar {
                continue;
            }
            // Each segment measured in full, so that its errors serve the
            // next candidates' bounds; past its bar it is +∞, as
            // `segment_cost`'s early stop gives (partial sums of errors
            // only grow, so one passes the bar where the whole sum does).
            let left = Self::cost(poses, (a, xa), (q, xq), scratch, |t, e| {
                left_at[t - a - 1] = (e, drift_left);
            });
            if left.is_nan() || left > bar {
                continue;
            }
            let right = Self::cost(poses, (q, xq), (b, xb), scratch, |t, e| {
                right_at[t - a - 1] = (e, drift_right);
            });
            let right = if right > bar - left {
                f64::INFINITY
            } else {
                right
            };
            if left + right < bar {
                best = (left + right, q, left, right);
            }
        }
        best
    }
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
        let linear = (mode == Recovery::Linear && !done)
            .then(|| LinearAnchors::new(poses, &anchors, &selection.kinds));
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
            linear,
        }
    }

    /// Never moves the key frames at `holds` (sorted; the foot contact
    /// events, [`crate::pipeline::holds`]).
    #[must_use]
    pub fn holding(mut self, holds: &[usize]) -> Self {
        for (a, m) in self.anchors.iter().zip(&mut self.movable) {
            if holds.binary_search(&a.frame).is_ok() {
                *m = false;
            }
        }
        self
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
        let (a, b) = (anchors[i - 1].frame, anchors[i + 1].frame);
        let here = anchors[i].frame;
        let mut best = (after[i - 1] + after[i], here, after[i - 1], after[i]);
        if let Some(linear) = &self.linear {
            best = linear.best(poses, (a, i, b), best, scratch);
        } else {
            for q in a + 1..b {
                if q == here {
                    continue;
                }
                let candidate = key(poses, q);
                // Nearer by more than rounding, so that equal costs keep
                // the key frame where it is.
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
