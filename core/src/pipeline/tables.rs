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
    /// The longest segment, in frames.
    pub bound: usize,
    /// The grid's spacing: 1 for the optimum, more for the near-optimum
    /// on a long take.
    pub stride: usize,
}

impl TableNeed {
    /// A builder for it, to advance a few rows at a time.
    #[must_use]
    pub fn builder(&self, poses: &Poses) -> extract::CostsBuilder {
        extract::CostsBuilder::with_stride(poses, self.recovery, self.bound, self.stride)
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
        TableNeed {
            recovery: self.recovery,
            bound: self.table.bound(),
            stride: self.table.stride(),
        }
        .serves(need)
    }
}

impl TableNeed {
    /// Whether a table built for `self` serves `need`: the same recovery
    /// and grid, and for the optimum (stride 1) a bound at least as long
    /// (the dynamic programme uses the count's own bound, so the answer is
    /// the same); for the near-optimum exactly its bound, so that its
    /// answer does not depend on what ran before.
    #[must_use]
    pub fn serves(&self, need: &TableNeed) -> bool {
        self.recovery == need.recovery
            && self.stride == need.stride
            && if need.stride == 1 {
                self.bound >= need.bound
            } else {
                self.bound == need.bound
            }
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
    })
}
