//! The skeleton tree key frames are chosen on (thesis §6.1, SPEC §2): a root
//! with full freedom and every other node hanging from a parent.
//!
//! It comes from the file when the file has one (the thesis' `Child Parent`
//! TRC extension, §8.1, in the header or a `NAME.trc.hierarchy` sidecar), or
//! it is inferred from the motion so that any TRC works: markers on one rigid
//! segment keep their distance, so a minimum spanning tree on the spread of
//! pairwise distances joins them segment by segment; the root is the marker
//! nearest the pelvis by name, or else the tree's centre.

use std::collections::HashMap;

use crate::diagnostics::{ParseError, Warning};
use crate::motion::Motion;

mod inference;
pub use inference::INFER_MAX_MARKERS;
use inference::infer;
pub(crate) use inference::sample_frames;

/// One `Child Parent` line; `parent` is `None` for `Global` (the root).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct HierarchyEntry {
    pub child: String,
    pub parent: Option<String>,
    /// Where it was written, for error messages.
    pub line: Option<usize>,
}

impl HierarchyEntry {
    #[must_use]
    pub fn new(child: String, parent: &str, line: Option<usize>) -> Self {
        let parent = (!parent.eq_ignore_ascii_case("Global")).then(|| parent.to_owned());
        Self {
            child,
            parent,
            line,
        }
    }
}

/// Where a skeleton came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SkeletonSource {
    /// `Child Parent` lines in the file's header.
    Header,
    /// A `NAME.trc.hierarchy` file beside it.
    Sidecar,
    /// The file's own hierarchy (BVH, HTR).
    File,
    /// Inferred from the motion.
    Inferred,
    /// Built by the user or a program.
    Given,
}

/// A hierarchy that cannot be a tree over the markers.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum SkeletonError {
    #[error("{at}`{name}` is not a marker of this motion")]
    UnknownName { name: String, at: At },
    #[error("{at}`{child}` is given a parent twice")]
    DuplicateChild { child: String, at: At },
    #[error("{at}`{child}` cannot be its own parent")]
    SelfParent { child: String, at: At },
    #[error("several roots (parent `Global`): {}", names.join(", "))]
    SeveralRoots { names: Vec<String> },
    #[error("no root: one marker must have parent `Global`")]
    NoRoot,
    #[error("the hierarchy has a cycle: {}", names.join(" → "))]
    Cycle { names: Vec<String> },
    #[error("markers missing from the hierarchy: {}", names.join(", "))]
    NotInHierarchy { names: Vec<String> },
}

/// "line 7: " or nothing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct At(pub Option<usize>);

impl std::fmt::Display for At {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.0 {
            Some(line) => write!(f, "line {line}: "),
            None => Ok(()),
        }
    }
}

/// A rooted tree over a motion's markers (or a file's joints).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Skeleton {
    names: Vec<String>,
    parents: Vec<Option<usize>>,
    root: usize,
    /// Every node once, each after its parent (breadth first from the root).
    order: Vec<usize>,
    /// Depth of each node: 0 for the root.
    depths: Vec<usize>,
    pub source: SkeletonSource,
}

impl Skeleton {
    /// A skeleton from a parent per node.
    ///
    /// # Errors
    /// No root, several roots, a self-parent or a cycle.
    pub fn from_parents(
        names: Vec<String>,
        parents: Vec<Option<usize>>,
        source: SkeletonSource,
    ) -> Result<Self, SkeletonError> {
        let roots: Vec<usize> = (0..parents.len())
            .filter(|&i| parents[i].is_none())
            .collect();
        let root = match roots[..] {
            [root] => root,
            [] => return Err(SkeletonError::NoRoot),
            _ => {
                return Err(SkeletonError::SeveralRoots {
                    names: roots.iter().map(|&i| names[i].clone()).collect(),
                });
            }
        };
        for (i, p) in parents.iter().enumerate() {
            if *p == Some(i) {
                return Err(SkeletonError::SelfParent {
                    child: names[i].clone(),
                    at: At(None),
                });
            }
        }
        let mut children = vec![Vec::new(); names.len()];
        for (i, p) in parents.iter().enumerate() {
            if let Some(p) = *p {
                children[p].push(i);
            }
        }
        let mut order = Vec::with_capacity(names.len());
        let mut depths = vec![usize::MAX; names.len()];
        depths[root] = 0;
        order.push(root);
        let mut k = 0;
        while k < order.len() {
            let node = order[k];
            for &c in &children[node] {
                depths[c] = depths[node] + 1;
                order.push(c);
            }
            k += 1;
        }
        if order.len() != names.len() {
            // Some node is not reachable from the root: it sits on a cycle
            // or hangs from one.
            let start = (0..names.len())
                .find(|&i| depths[i] == usize::MAX)
                .unwrap_or(0);
            return Err(SkeletonError::Cycle {
                names: cycle_from(start, &parents, &names),
            });
        }
        Ok(Self {
            names,
            parents,
            root,
            order,
            depths,
            source,
        })
    }

    /// A skeleton from `Child Parent` entries, checked against the markers:
    /// every marker exactly once, every parent a marker or `Global`, one root,
    /// no cycle.
    ///
    /// # Errors
    /// The first problem found, with the entry's line where known.
    pub fn from_hierarchy(
        marker_names: &[String],
        entries: &[HierarchyEntry],
        source: SkeletonSource,
    ) -> Result<Self, SkeletonError> {
        let index: HashMap<&str, usize> = marker_names
            .iter()
            .enumerate()
            .map(|(i, n)| (n.as_str(), i))
            .collect();
        let mut parents: Vec<Option<Option<usize>>> = vec![None; marker_names.len()];
        for e in entries {
            let at = At(e.line);
            let &child = index
                .get(e.child.as_str())
                .ok_or_else(|| SkeletonError::UnknownName {
                    name: e.child.clone(),
                    at,
                })?;
            let parent = match &e.parent {
                None => None,
                Some(p) => {
                    Some(
                        *index
                            .get(p.as_str())
                            .ok_or_else(|| SkeletonError::UnknownName {
                                name: p.clone(),
                                at,
                            })?,
                    )
                }
            };
            if parent == Some(child) {
                return Err(SkeletonError::SelfParent {
                    child: e.child.clone(),
                    at,
                });
            }
            if parents[child].is_some() {
                return Err(SkeletonError::DuplicateChild {
                    child: e.child.clone(),
                    at,
                });
            }
            parents[child] = Some(parent);
        }
        let unlisted: Vec<String> = (0..marker_names.len())
            .filter(|&i| parents[i].is_none())
            .map(|i| marker_names[i].clone())
            .collect();
        if !unlisted.is_empty() {
            return Err(SkeletonError::NotInHierarchy { names: unlisted });
        }
        let parents = parents.into_iter().map(Option::unwrap_or_default).collect();
        Self::from_parents(marker_names.to_vec(), parents, source)
    }

    /// Infers a tree from the motion (SPEC §2), with warnings for what had to
    /// be guessed (markers with no data, a root chosen without a name to go by).
    #[must_use]
    pub fn infer(motion: &Motion) -> (Self, Vec<Warning>) {
        infer(motion)
    }

    #[must_use]
    pub fn names(&self) -> &[String] {
        &self.names
    }

    #[must_use]
    pub fn len(&self) -> usize {
        self.names.len()
    }

    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    #[must_use]
    pub fn root(&self) -> usize {
        self.root
    }

    #[must_use]
    pub fn parent(&self, node: usize) -> Option<usize> {
        self.parents[node]
    }

    #[must_use]
    pub fn parents(&self) -> &[Option<usize>] {
        &self.parents
    }

    /// Nodes with each parent before its children.
    #[must_use]
    pub fn order(&self) -> &[usize] {
        &self.order
    }

    /// Tree level of a node: 0 for the root.
    #[must_use]
    pub fn depth(&self, node: usize) -> usize {
        self.depths[node]
    }

    /// The nodes from `node` up to the root, both included.
    #[must_use]
    pub fn path_to_root(&self, node: usize) -> Vec<usize> {
        let mut path = vec![node];
        let mut at = node;
        while let Some(p) = self.parents[at] {
            path.push(p);
            at = p;
        }
        path
    }

    /// The tree as `Child Parent` lines in tree order, root first with parent
    /// `Global`: the thesis' extension, as written in a sidecar file. Names
    /// are separated by a tab so that names with spaces survive.
    #[must_use]
    pub fn to_hierarchy_text(&self) -> String {
        let mut out = String::new();
        for &i in &self.order {
            let parent = self.parents[i].map_or("Global", |p| self.names[p].as_str());
            out.push_str(&self.names[i]);
            out.push('\t');
            out.push_str(parent);
            out.push('\n');
        }
        out
    }
}

fn cycle_from(start: usize, parents: &[Option<usize>], names: &[String]) -> Vec<String> {
    let mut seen = vec![false; parents.len()];
    let mut at = start;
    while !seen[at] {
        seen[at] = true;
        match parents[at] {
            Some(p) => at = p,
            None => break,
        }
    }
    // `at` is now on the cycle; walk it once.
    let first = at;
    let mut cycle = vec![names[first].clone()];
    let mut node = parents[first];
    while let Some(n) = node {
        cycle.push(names[n].clone());
        if n == first {
            break;
        }
        node = parents[n];
    }
    cycle
}

/// Reads a `NAME.trc.hierarchy` sidecar: one `Child Parent` pair a line
/// (tab-separated, or space-separated when the line has no tab), `#`
/// comments and blank lines ignored.
///
/// # Errors
/// A line that is not two names.
pub fn parse_hierarchy(text: &str) -> Result<Vec<HierarchyEntry>, ParseError> {
    let mut entries = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = raw.split('#').next().unwrap_or("").trim_end_matches('\r');
        if line.trim().is_empty() {
            continue;
        }
        let fields: Vec<&str> = if line.contains('\t') {
            line.split('\t')
                .map(str::trim)
                .filter(|f| !f.is_empty())
                .collect()
        } else {
            line.split_whitespace().collect()
        };
        match fields[..] {
            [child, parent] => {
                entries.push(HierarchyEntry::new(child.to_owned(), parent, Some(i + 1)))
            }
            _ => {
                return Err(ParseError::at_line(
                    i + 1,
                    format!(
                        "expected `Child Parent` (two names), found {} fields",
                        fields.len()
                    ),
                ));
            }
        }
    }
    Ok(entries)
}

#[cfg(test)]
mod tests {
    use super::inference::{MIN_COMMON, PROXIMITY_WEIGHT, pair_costs};
    use super::*;
    use crate::motion::{MISSING, Units, is_present};
    use glam::DVec3;

    /// The pair sums as first written: one loop, every branch inside.
    fn pair_sums_plainly(motion: &Motion, frames: &[usize]) -> Vec<(u32, f64, f64, f64)> {
        let n = motion.marker_count();
        let mut out = vec![(0u32, 0.0, 0.0, 0.0); n * n];
        for &f in frames {
            let pose = motion.frame(f);
            for (a, &pa) in pose.iter().enumerate() {
                for (b, &pb) in pose.iter().enumerate().skip(a + 1) {
                    if !is_present(pa) || !is_present(pb) {
                        continue;
                    }
                    let d = pa.distance(pb);
                    let (count, first, sum, sum2) = &mut out[a * n + b];
                    if *count == 0 {
                        *first = d;
                    }
                    *count += 1;
                    let e = d - *first;
                    *sum += e;
                    *sum2 += e * e;
                }
            }
        }
        out
    }

    /// `pair_costs` against the plain sums, bit for bit.
    fn assert_costs_are_the_plain_sums(motion: &Motion, sample: &[usize]) {
        let n = motion.marker_count();
        let sums = pair_sums_plainly(motion, sample);
        let cost = pair_costs(motion, sample);
        for a in 0..n {
            for b in a + 1..n {
                let (count, first, sum, sum2) = sums[a * n + b];
                let expected = if count as usize >= MIN_COMMON.min(sample.len().max(1)) {
                    let c = f64::from(count);
                    let shift = sum / c;
                    let mean = first + shift;
                    let spread = ((sum2 - sum * shift).max(0.0) / c).sqrt();
                    spread + PROXIMITY_WEIGHT * mean
                } else {
                    f64::INFINITY
                };
                assert_eq!(cost[a * n + b].to_bits(), expected.to_bits(), "{a}-{b}");
            }
        }
    }

    #[test]
    fn pair_costs_equal_the_plain_sums_on_a_real_take_with_gaps() {
        // OpenSim's hist_walk1.trc: 442 frames × 22 markers, 60 samples
        // missing, so both the branch-free loop (frames with every marker)
        // and the branchy one run.
        let bytes = include_bytes!("../../../tests/fixtures/opensim-core/hist_walk1.trc");
        let motion = crate::trc::read(bytes, &crate::trc::ReadOptions::default())
            .map(|f| f.motion)
            .unwrap_or_else(|e| panic!("{e}"));
        assert!(motion.missing_count() > 0);
        let sample = sample_frames(motion.frame_count());
        assert_costs_are_the_plain_sums(&motion, &sample);
    }

    #[test]
    fn pair_costs_equal_the_plain_sums_to_the_bit() {
        // Seven markers on wobbling paths, some frames with gaps (the
        // branchy loop) and most without (the branch-free one).
        let (n, frames) = (7, 60);
        let mut positions = Vec::new();
        for f in 0..frames {
            for m in 0..n {
                let t = f as f64 * 0.1 + m as f64;
                let p = DVec3::new(t.sin() * 100.0, (1.3 * t).cos() * 80.0 + m as f64, 0.37 * t);
                positions.push(if (f * 7 + m * 3) % 11 == 0 {
                    MISSING
                } else {
                    p
                });
            }
        }
        let names = (0..n).map(|m| format!("M{m}")).collect();
        let motion = Motion::new(
            names,
            100.0,
            Units::new("mm"),
            (1..=frames as i64).collect(),
            (0..frames).map(|f| f as f64 / 100.0).collect(),
            positions,
        );
        let sample: Vec<usize> = (0..frames).collect();
        assert_costs_are_the_plain_sums(&motion, &sample);
    }
}
