//! The segment-cost tables the optimum and the near-optimum keep between
//! runs on one pose sequence, and which one a request needs.

use super::Request;
use crate::extract::{self, Algorithm};
use crate::pose::Poses;
use crate::recover::Recovery;

/// A segment-cost table of the optimum or the near-optimum, kept between
/// runs on one pose sequence: it does not depend on the count, so a slider
/// over the rate re-runs only the dynamic programme.
#[derive(Clone, Debug)]
pub struct CachedTable {
    pub(super) recovery: Recovery,
    pub(super) table: extract::SegmentCosts,
}

/// The segment-cost table a request needs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TableNeed {
    pub recovery: Recovery,
    /// The longest segment, in frames: for the near-optimum the bound of
    /// [`extract::NEAR_FLOOR_RATE`]'s count, so that one table serves
    /// every rate from there up (the app's slider).
    pub bound: usize,
    /// The grid's spacing: 1 for the optimum, more for the near-optimum
    /// on a long take (chosen for `bound`).
    pub stride: usize,
    /// The shortest bound that answers this request's count: the count's
    /// own ([`extract::default_bound`]), the longest segment its dynamic
    /// programme takes. A table on the same grid with at least this bound
    /// gives the same answer.
    pub least: usize,
}

impl TableNeed {
    /// A builder for it, to advance a few rows at a time.
    #[must_use]
    pub fn builder(&self, poses: &Poses) -> extract::CostsBuilder {
        extract::CostsBuilder::with_stride(poses, self.recovery, self.bound, self.stride)
    }

    /// The table that answers this request alone: the same grid, the
    /// count's own bound ([`Self::least`]). A run from nothing builds this
    /// one, (least / bound)² of the work at 5 % (a sixth); the app builds
    /// the whole table after it answers, for the next rates.
    #[must_use]
    pub fn first(&self) -> TableNeed {
        TableNeed {
            bound: self.least,
            ..*self
        }
    }

    /// The whole table as a need of its own: served only by a table with
    /// all of [`Self::bound`] (what the app builds after a first answer).
    #[must_use]
    pub fn whole(&self) -> TableNeed {
        TableNeed {
            least: self.bound,
            ..*self
        }
    }
}

impl CachedTable {
    /// A table computed elsewhere (by a [`extract::CostsBuilder`], a few
    /// rows per UI frame) for `recovery`.
    #[must_use]
    pub fn new(recovery: Recovery, table: extract::SegmentCosts) -> Self {
        Self { recovery, table }
    }

    /// Whether it serves `need` ([`TableNeed::serves`]).
    #[must_use]
    pub fn fits(&self, need: &TableNeed) -> bool {
        let bound = self.table.bound();
        TableNeed {
            recovery: self.recovery,
            bound,
            stride: self.table.stride(),
            least: bound,
        }
        .serves(need)
    }
}

impl TableNeed {
    /// Whether a table built for `self` serves `need`: the same recovery
    /// and grid, and a bound at least the count's own (`need.least`). The
    /// dynamic programme takes segments up to the count's own bound
    /// whatever the table holds, and the near-optimum's passes use exact
    /// costs, so the answer does not depend on which table served it
    /// (`tests/tests/optimum.rs`).
    #[must_use]
    pub fn serves(&self, need: &TableNeed) -> bool {
        self.recovery == need.recovery && self.stride == need.stride && self.bound >= need.least
    }
}

/// The segment-cost tables of one pose sequence, one per recovery and
/// kind (the optimum's every-frame table, the near-optimum's grid), so
/// that switching the recovery or the algorithm back does not recompute.
#[derive(Clone, Debug, Default)]
pub struct Tables {
    slots: [Option<CachedTable>; 6],
}

impl Tables {
    fn index(request: &Request) -> usize {
        let recovery = match request.recovery {
            Recovery::Linear => 0,
            Recovery::Slerp => 1,
            Recovery::Cubic => 2,
        };
        recovery * 2 + usize::from(request.algorithm == Algorithm::Optimal)
    }

    /// The slot [`super::run_cached`] reads and fills for `request`.
    pub fn slot(&mut self, request: &Request) -> &mut Option<CachedTable> {
        &mut self.slots[Self::index(request)]
    }

    /// Whether a table is kept that serves `need` for `request`.
    #[must_use]
    pub fn fits(&self, request: &Request, need: &TableNeed) -> bool {
        self.slots[Self::index(request)]
            .as_ref()
            .is_some_and(|c| c.fits(need))
    }

    /// Keeps `table` (computed elsewhere, for `request`).
    pub fn insert(&mut self, request: &Request, table: CachedTable) {
        self.slots[Self::index(request)] = Some(table);
    }
}

/// The segment-cost table a request needs when it asks for the optimum or
/// the near-optimum by count or rate; `None` otherwise.
#[must_use]
pub fn table_need(request: &Request, poses: &Poses) -> Option<TableNeed> {
    let frames = poses.frame_count();
    let count = request.target.count(frames)?;
    let (bound, stride) = match request.algorithm {
        Algorithm::Optimal => (extract::default_bound(frames, count), 1),
        Algorithm::NearOptimal => {
            let tree = poses.rig().local;
            extract::near_table(frames, poses.node_count(), request.recovery, tree, count)
        }
        _ => return None,
    };
    Some(TableNeed {
        recovery: request.recovery,
        bound,
        stride,
        least: extract::default_bound(frames, count).min(bound),
    })
}
