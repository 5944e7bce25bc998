//! "Similar takes": other captures the user brings (a folder on the
//! desktop, several files dropped or picked on the web), each read by the
//! engine into its key poses, and the open file's takes ranked against
//! them as `mokey similar` ranks an index (`mokey_core::similar`).

use std::sync::Arc;

use mokey_core::pose::Poses;
use mokey_core::similar::{self, Comparison, TakePoses};

/// A take brought in.
#[derive(Debug)]
pub struct LibraryTake {
    pub name: String,
    pub take: TakePoses,
}

/// The takes brought in, those that could not be read, and the open
/// file's ranking against them (kept until either changes).
#[derive(Debug, Default)]
pub struct Library {
    pub takes: Vec<LibraryTake>,
    /// Files that could not be read, with why.
    pub failed: Vec<(String, String)>,
    /// Files sent to the engine and not yet back.
    pub pending: usize,
    /// The open file's key poses, for the poses they came from.
    query: Option<(Arc<Poses>, TakePoses)>,
    /// The ranking, for the takes there were then.
    ranked: Option<(usize, Vec<(usize, Comparison)>)>,
}

impl Library {
    /// A take the engine has read (or could not).
    pub fn add(&mut self, name: String, take: Result<TakePoses, String>) {
        self.pending = self.pending.saturating_sub(1);
        match take {
            Ok(take) => self.takes.push(LibraryTake { name, take }),
            Err(e) => self.failed.push((name, e)),
        }
        self.ranked = None;
    }

    pub fn clear(&mut self) {
        self.takes.clear();
        self.failed.clear();
        self.ranked = None;
    }

    /// The open file's key poses against the takes: nearest first, those
    /// sharing too few bones by name last.
    pub fn ranking(&mut self, poses: &Arc<Poses>) -> &[(usize, Comparison)] {
        if !self
            .query
            .as_ref()
            .is_some_and(|(p, _)| Arc::ptr_eq(p, poses))
        {
            self.query = Some((Arc::clone(poses), similar::key_poses(poses)));
            self.ranked = None;
        }
        let n = self.takes.len();
        if self.ranked.as_ref().is_none_or(|(k, _)| *k != n) {
            let ranked = self.query.as_ref().map_or_else(Vec::new, |(_, q)| {
                similar::rank(q, self.takes.iter().map(|t| &t.take), similar::compare)
            });
            self.ranked = Some((n, ranked));
        }
        self.ranked.as_ref().map_or(&[], |(_, r)| r.as_slice())
    }

    /// The open file's key-pose count, once ranked.
    #[must_use]
    pub fn query_poses(&self) -> Option<usize> {
        self.query.as_ref().map(|(_, q)| q.pose_count())
    }
}
