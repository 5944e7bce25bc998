//! Gaps filled in time for the representation: each marker linear between its
//! own samples, held before the first and after the last, frame by frame
//! without a copy of the motion; and the whole-motion filling the tests
//! compare it with.

use glam::DVec3;

use crate::motion::{Motion, is_present};
use crate::skeleton::Skeleton;

/// Each marker's gaps filled in time, one frame at a time: linear between
/// its own samples, held before the first and after the last; a marker
/// with no sample at all sits on its parent (or at the origin if it is the
/// root). The same values as filling the whole motion at once, without a
/// copy of it: a marker's next sample is looked for when a gap begins.
pub(super) struct GapFiller<'a> {
    pub(super) positions: &'a [DVec3],
    pub(super) n: usize,
    pub(super) frames: usize,
    /// Per marker in a gap: how it is filled, set where the gap begins.
    pub(super) gap: Vec<Gap>,
    /// Per marker: its next sample's frame at or after the current one
    /// (`frames` when it has none), valid while it is at least that frame.
    pub(super) next: Vec<usize>,
    /// Markers with no sample at all, parents first, with their parents.
    pub(super) empty: Vec<(usize, Option<usize>)>,
}

/// How a marker's gap is filled.
#[derive(Clone, Copy, Debug)]
pub(super) enum Gap {
    /// Linear from its sample `a` at frame `l` to its next, `b`, `span`
    /// frames later (frame numbers as f64, exact).
    Between {
        a: DVec3,
        b: DVec3,
        l: f64,
        span: f64,
    },
    /// Held at its last sample (after it) or its first (before it).
    Held(DVec3),
    /// A marker with no sample at all (placed on its parent afterwards).
    Origin,
}

impl<'a> GapFiller<'a> {
    pub(super) fn new(motion: &'a Motion, skeleton: &Skeleton) -> Self {
        let n = motion.marker_count();
        let frames = motion.frame_count();
        let positions = motion.positions();
        let seen: Vec<bool> = (0..n)
            .map(|m| (0..frames).any(|f| is_present(positions[f * n + m])))
            .collect();
        let empty = skeleton
            .order()
            .iter()
            .filter(|&&node| !seen[node])
            .map(|&node| (node, skeleton.parent(node)))
            .collect();
        Self {
            positions,
            n,
            frames,
            gap: vec![Gap::Origin; n],
            next: vec![0; n],
            empty,
        }
    }

    /// Whether some marker has no sample at all (so no frame is complete).
    pub(super) fn has_empty(&self) -> bool {
        !self.empty.is_empty()
    }

    /// Frame `f`'s filled positions into `out`. Frames go in increasing
    /// order, and may be skipped where the file has every marker: a
    /// marker's state changes only when a gap begins (its last sample is
    /// then the frame before, if any).
    pub(super) fn fill(&mut self, f: usize, out: &mut [DVec3]) {
        let n = self.n;
        let row = &self.positions[f * n..(f + 1) * n];
        // The file's row whole, then its gaps over it.
        let out = &mut out[..n];
        out.copy_from_slice(row);
        // Exact: frame numbers are far below 2⁵³.
        let at = f as f64;
        for (m, o) in out.iter_mut().enumerate() {
            if is_present(*o) {
                continue;
            }
            if self.next[m] <= f {
                self.begin_gap(f, m);
            }
            *o = match self.gap[m] {
                Gap::Between { a, b, l, span } => a.lerp(b, (at - l) / span),
                Gap::Held(p) => p,
                Gap::Origin => DVec3::ZERO,
            };
        }
        for &(node, parent) in &self.empty {
            out[node] = parent.map_or(DVec3::ZERO, |p| out[p]);
        }
    }

    /// Marker `m`'s gap beginning at frame `f`: the frame before was a
    /// sample, unless this is the first frame. Out of [`GapFiller::fill`]'s
    /// loop, which runs for every missing sample, while this runs once a
    /// gap.
    #[cold]
    #[inline(never)]
    pub(super) fn begin_gap(&mut self, f: usize, m: usize) {
        let n = self.n;
        self.next[m] = (f + 1..self.frames)
            .find(|&g| is_present(self.positions[g * n + m]))
            .unwrap_or(self.frames);
        let found = (self.next[m] < self.frames).then_some(self.next[m]);
        self.gap[m] = match (f.checked_sub(1), found) {
            (Some(l), Some(r)) => Gap::Between {
                a: self.positions[l * n + m],
                b: self.positions[r * n + m],
                l: l as f64,
                span: (r - l) as f64,
            },
            (Some(l), None) => Gap::Held(self.positions[l * n + m]),
            (None, Some(r)) => Gap::Held(self.positions[r * n + m]),
            (None, None) => Gap::Origin,
        };
    }
}

/// Each marker's gaps filled in time (the whole motion at once; what
/// [`GapFiller`] must give frame by frame): linear between its own samples, held
/// before the first and after the last. A marker with no sample at all sits
/// on its parent (or at the origin if it is the root).
#[cfg(test)]
pub(super) fn fill_gaps(motion: &Motion, skeleton: &Skeleton) -> std::sync::Arc<Vec<DVec3>> {
    if motion.missing_count() == 0 {
        return motion.shared_positions();
    }
    let n = motion.marker_count();
    let frames = motion.frame_count();
    let mut out = motion.positions().to_vec();
    // Frame-major, so the pass over the motion reads it in memory order; only
    // the gaps themselves are written across frames.
    let mut last: Vec<Option<usize>> = vec![None; n];
    for f in 0..frames {
        for m in 0..n {
            if !is_present(out[f * n + m]) {
                continue;
            }
            match last[m] {
                None => {
                    for g in 0..f {
                        out[g * n + m] = out[f * n + m];
                    }
                }
                Some(l) if f > l + 1 => {
                    let (a, b) = (out[l * n + m], out[f * n + m]);
                    for g in l + 1..f {
                        let u = (g - l) as f64 / (f - l) as f64;
                        out[g * n + m] = a.lerp(b, u);
                    }
                }
                Some(_) => {}
            }
            last[m] = Some(f);
        }
    }
    let mut empty = Vec::new();
    for m in 0..n {
        match last[m] {
            Some(l) => {
                for g in l + 1..frames {
                    out[g * n + m] = out[l * n + m];
                }
            }
            None => empty.push(m),
        }
    }
    // Markers never seen: on their parent, parents first.
    for &node in skeleton.order() {
        if !empty.contains(&node) {
            continue;
        }
        for f in 0..frames {
            out[f * n + node] = skeleton
                .parent(node)
                .map_or(DVec3::ZERO, |p| out[f * n + p]);
        }
    }
    std::sync::Arc::new(out)
}
