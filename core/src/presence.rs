//! Which (frame, node) samples the source had: the mask every output keeps,
//! so that nothing Mokey writes holds a position the capture never had.
//!
//! Gap filling is what the pose representation needs inside (every bone
//! needs a value in every frame); it never leaves the core unless the user
//! asks for it by name (`--fill-gaps`). The mask is kept as runs over the
//! samples in frame-major order — present, missing, present, … starting
//! with a (possibly empty) present run — which is what the key-frame file
//! stores and which stays small whatever the take's length: a capture with
//! no gap is one run.

use glam::DVec3;

use crate::motion::{MISSING, is_present};

/// The source's presence mask over `frames × nodes` samples.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Presence {
    frames: usize,
    nodes: usize,
    /// Alternating run lengths, present first; they sum to frames × nodes.
    runs: Vec<usize>,
}

impl Presence {
    /// Every sample present.
    #[must_use]
    pub fn all(frames: usize, nodes: usize) -> Self {
        Self {
            frames,
            nodes,
            runs: vec![frames * nodes],
        }
    }

    /// The mask of frame-major positions, `nodes` a frame: a sample is
    /// present when all three of its coordinates are finite.
    #[must_use]
    pub fn of_positions(positions: &[DVec3], nodes: usize) -> Self {
        let frames = positions.len().checked_div(nodes).unwrap_or(0);
        let mut runs = Vec::new();
        let mut present = true;
        let mut run = 0usize;
        for p in &positions[..frames * nodes] {
            if is_present(*p) == present {
                run += 1;
            } else {
                runs.push(run);
                present = !present;
                run = 1;
            }
        }
        runs.push(run);
        Self {
            frames,
            nodes,
            runs,
        }
    }

    /// A mask from its runs, checked: they must cover exactly
    /// `frames × nodes` samples.
    ///
    /// # Errors
    /// A sum that differs (or overflows), in words.
    pub fn from_runs(frames: usize, nodes: usize, runs: Vec<usize>) -> Result<Self, String> {
        let samples = frames
            .checked_mul(nodes)
            .ok_or_else(|| format!("{frames} frames × {nodes} nodes overflow"))?;
        let mut sum = 0usize;
        for &r in &runs {
            sum = sum
                .checked_add(r)
                .filter(|&s| s <= samples)
                .ok_or_else(|| format!("the presence runs cover more than {samples} samples"))?;
        }
        if sum != samples || runs.is_empty() {
            return Err(format!(
                "the presence runs cover {sum} samples, not {frames} frames × {nodes} nodes = {samples}"
            ));
        }
        Ok(Self {
            frames,
            nodes,
            runs,
        })
    }

    #[must_use]
    pub fn frames(&self) -> usize {
        self.frames
    }

    #[must_use]
    pub fn nodes(&self) -> usize {
        self.nodes
    }

    /// The runs, present first (see the module's documentation).
    #[must_use]
    pub fn runs(&self) -> &[usize] {
        &self.runs
    }

    /// Samples with no position in the source.
    #[must_use]
    pub fn missing_count(&self) -> usize {
        self.runs.iter().skip(1).step_by(2).sum()
    }

    /// Whether every sample is present.
    #[must_use]
    pub fn is_full(&self) -> bool {
        self.missing_count() == 0
    }

    /// Calls `each(sample)` for every missing sample's frame-major index,
    /// in order.
    pub fn for_each_missing(&self, mut each: impl FnMut(usize)) {
        let mut at = 0usize;
        for (k, &run) in self.runs.iter().enumerate() {
            if k % 2 == 1 {
                (at..at + run).for_each(&mut each);
            }
            at += run;
        }
    }

    /// Blanks (sets to the missing value) every sample of frame-major
    /// `positions` that the source did not have.
    ///
    /// # Panics
    /// If `positions` is not `frames × nodes` long: a programming error.
    pub fn blank(&self, positions: &mut [DVec3]) {
        assert_eq!(
            positions.len(),
            self.frames * self.nodes,
            "positions must be frames × nodes"
        );
        self.for_each_missing(|i| positions[i] = MISSING);
    }

    /// Blanks the missing samples of one frame's row.
    pub fn blank_frame(&self, frame: usize, row: &mut [DVec3]) {
        let (start, end) = (frame * self.nodes, (frame + 1) * self.nodes);
        let mut at = 0usize;
        for (k, &run) in self.runs.iter().enumerate() {
            if at >= end {
                break;
            }
            let (lo, hi) = (at.max(start), (at + run).min(end));
            if k % 2 == 1 && lo < hi {
                row[lo - start..hi - start].fill(MISSING);
            }
            at += run;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runs_alternate_from_present() {
        let p = DVec3::ONE;
        let positions = [MISSING, p, p, MISSING, MISSING, p];
        let mask = Presence::of_positions(&positions, 2);
        assert_eq!(mask.runs(), &[0, 1, 2, 2, 1]);
        assert_eq!(mask.missing_count(), 3);
        let mut filled = [p; 6];
        mask.blank(&mut filled);
        for (a, b) in filled.iter().zip(&positions) {
            assert_eq!(is_present(*a), is_present(*b));
        }
        let mut row = [p; 2];
        mask.blank_frame(1, &mut row);
        assert!(is_present(row[0]) && !is_present(row[1]));
    }

    #[test]
    fn a_partly_finite_sample_is_missing() {
        let half = DVec3::new(1.0, f64::NAN, 2.0);
        assert_eq!(Presence::of_positions(&[half], 1).missing_count(), 1);
    }

    #[test]
    fn runs_must_cover_the_samples() {
        assert!(Presence::from_runs(2, 2, vec![1, 2]).is_err());
        assert!(Presence::from_runs(2, 2, vec![]).is_err());
        assert!(Presence::from_runs(2, 2, vec![usize::MAX, 5]).is_err());
        assert!(Presence::from_runs(2, 2, vec![1, 2, 1]).is_ok());
    }
}
