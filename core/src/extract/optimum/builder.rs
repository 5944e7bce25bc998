//! The segment-cost table built a few rows at a time ([`CostsBuilder`]).

use super::{Evaluator, Scratch, SegmentCosts, grid_len};
use crate::pose::Poses;
use crate::recover::Recovery;

/// The segment-cost table computed a few rows at a time, so that a UI
/// can show progress and stay responsive (the browser has no threads):
/// row i holds the costs of every segment starting at grid point i.
#[derive(Clone, Debug)]
pub struct CostsBuilder {
    frames: usize,
    bound: usize,
    stride: usize,
    steps: usize,
    next: usize,
    costs: Vec<f64>,
    eval: Evaluator,
}

impl CostsBuilder {
    /// Ready to compute the table over every frame for `poses` (the same
    /// poses must be passed to [`Self::advance`]); `bound` is clamped to
    /// `frames − 1`.
    #[must_use]
    pub fn new(poses: &Poses, mode: Recovery, bound: usize) -> Self {
        Self::with_stride(poses, mode, bound, 1)
    }

    /// Ready to compute the table over every `stride`-th frame (and the
    /// last).
    #[must_use]
    pub fn with_stride(poses: &Poses, mode: Recovery, bound: usize, stride: usize) -> Self {
        let frames = poses.frame_count();
        let stride = stride.max(1);
        let bound = bound.clamp(1, frames.saturating_sub(1).max(1));
        let steps = (bound / stride).max(1);
        let rows = grid_len(frames, stride);
        Self {
            frames,
            bound,
            stride,
            steps,
            next: 0,
            costs: vec![f64::INFINITY; rows * steps],
            eval: Evaluator::new(poses, mode),
        }
    }

    fn rows(&self) -> usize {
        grid_len(self.frames, self.stride)
    }

    /// The share of the work done, 0–1 (by segment-frames, not rows: the
    /// last rows are short).
    #[must_use]
    pub fn progress(&self) -> f64 {
        // Row i evaluates about m²/2 grid steps of frames, m = min(steps,
        // rows − 1 − i): `full` rows of steps²/2, then a tail of m³/6.
        let b = self.steps as f64;
        let rows = self.rows();
        let full = rows.saturating_sub(1 + self.steps) as f64;
        let work_before = |row: usize| -> f64 {
            let row = row as f64;
            if row <= full {
                row * b * b / 2.0
            } else {
                let m = (rows as f64 - 1.0 - row).max(0.0);
                full * b * b / 2.0 + (b.powi(3) - m.powi(3)) / 6.0
            }
        };
        let total = work_before(rows).max(1.0);
        (work_before(self.next) / total).clamp(0.0, 1.0)
    }

    #[must_use]
    pub fn is_done(&self) -> bool {
        self.next >= self.rows()
    }

    /// The longest segment the table will hold.
    #[must_use]
    pub fn bound(&self) -> usize {
        self.bound
    }

    /// The grid's spacing.
    #[must_use]
    pub fn stride(&self) -> usize {
        self.stride
    }

    /// Computes up to `rows` more rows; returns whether the table is done.
    pub fn advance(&mut self, poses: &Poses, rows: usize) -> bool {
        let total_rows = self.rows();
        let end = self.next.saturating_add(rows).min(total_rows);
        let mut scratch = Scratch::default();
        let last = self.frames.saturating_sub(1);
        for i in self.next..end {
            let a = (i * self.stride).min(last);
            for j in 1..=self.steps {
                if i + j >= total_rows {
                    break;
                }
                let b = ((i + j) * self.stride).min(last);
                self.costs[i * self.steps + j - 1] = self.eval.cost(poses, a, b, &mut scratch);
            }
        }
        self.next = end;
        self.is_done()
    }

    /// The table, once every row is computed (`None` before: check
    /// [`Self::is_done`]).
    #[must_use]
    pub fn finish(self) -> Option<SegmentCosts> {
        if !self.is_done() {
            return None;
        }
        Some(SegmentCosts {
            frames: self.frames,
            bound: self.bound,
            stride: self.stride,
            steps: self.steps,
            costs: self.costs,
            eval: self.eval,
        })
    }
}
