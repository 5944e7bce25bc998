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

use crate::motion::{Motion, is_present};
use crate::report::{ParseError, Warning, WarningCode};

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

/// At most this many frames, evenly spaced, are looked at by the inference:
/// a long take adds no information about which markers share a segment.
const INFER_FRAMES: usize = 1000;
/// A pair needs this many frames with both markers to be judged.
const MIN_COMMON: usize = 3;
/// Weight of the mean distance in an edge's cost, beside the spread: breaks
/// ties toward near neighbours when nothing moves (a static trial).
const PROXIMITY_WEIGHT: f64 = 0.01;
/// Past this many markers no tree is inferred: the pairwise tables grow as
/// the square (5 × 8 bytes × n²: 40 MB at 1 000 markers), and no marker set
/// on a body is that large — such a file is a point cloud or a lie.
pub const INFER_MAX_MARKERS: usize = 1024;

fn infer(motion: &Motion) -> (Skeleton, Vec<Warning>) {
    let n = motion.marker_count();
    let names = motion.marker_names.clone();
    let mut warnings = Vec::new();
    if n == 0 {
        // A tree over nothing: no root to have. Callers check for markers.
        return (
            Skeleton {
                names,
                parents: Vec::new(),
                root: 0,
                order: Vec::new(),
                depths: Vec::new(),
                source: SkeletonSource::Inferred,
            },
            warnings,
        );
    }
    if n > INFER_MAX_MARKERS {
        let root = (0..n)
            .filter_map(|i| pelvis_rank(&names[i]).map(|r| (r, i)))
            .min()
            .map_or(0, |(_, i)| i);
        warnings.push(Warning::new(
            WarningCode::Skeleton,
            format!(
                "{n} markers are more than the {INFER_MAX_MARKERS} a tree is inferred for; every marker hangs from the root `{}` (give a hierarchy sidecar for a real tree)",
                names[root]
            ),
        ));
        return (unreachable_tree(n, root, &names), warnings);
    }
    let frames = sample_frames(motion.frame_count());
    let cost = pair_costs(motion, &frames);
    let edges = spanning_forest(n, &cost);

    let mut adjacency = vec![Vec::new(); n];
    for &(a, b) in &edges {
        adjacency[a].push(b);
        adjacency[b].push(a);
    }
    let (root, by_name) = choose_root(&names, &adjacency);
    if !by_name {
        warnings.push(Warning::new(
            WarningCode::Skeleton,
            format!(
                "no marker is named like a pelvis marker (Root, Pelvis, Sacrum, ASIS, …); the tree's centre `{}` is the root",
                names[root]
            ),
        ));
    }
    // Orient from the root. Other components (markers with too few frames
    // in common with the rest) hang from the root by their own centre.
    let mut parents: Vec<Option<usize>> = vec![None; n];
    let mut visited = vec![false; n];
    orient_from(root, &adjacency, &mut visited, &mut parents);
    let mut attached = Vec::new();
    for start in 0..n {
        if visited[start] {
            continue;
        }
        let component = component_of(start, &adjacency);
        let centre = component
            .iter()
            .copied()
            .min_by_key(|&i| (hop_eccentricity(i, &adjacency), i))
            .unwrap_or(start);
        orient_from(centre, &adjacency, &mut visited, &mut parents);
        parents[centre] = Some(root);
        attached.extend(component.iter().map(|&i| names[i].clone()));
    }
    if !attached.is_empty() {
        warnings.push(Warning::new(
            WarningCode::Skeleton,
            format!(
                "too few frames in common with the other markers to place {}; attached to the root `{}`",
                attached.join(", "),
                names[root]
            ),
        ));
    }
    let skeleton = Skeleton::from_parents(names, parents, SkeletonSource::Inferred)
        .unwrap_or_else(|_| unreachable_tree(n, root, &motion.marker_names));
    (skeleton, warnings)
}

/// Breadth-first from `start`, setting each newly reached node's parent.
fn orient_from(
    start: usize,
    adjacency: &[Vec<usize>],
    visited: &mut [bool],
    parents: &mut [Option<usize>],
) {
    visited[start] = true;
    let mut queue = std::collections::VecDeque::from([start]);
    while let Some(node) = queue.pop_front() {
        for &next in &adjacency[node] {
            if !visited[next] {
                visited[next] = true;
                parents[next] = Some(node);
                queue.push_back(next);
            }
        }
    }
}

/// The nodes connected to `start`, `start` first.
fn component_of(start: usize, adjacency: &[Vec<usize>]) -> Vec<usize> {
    let mut seen = vec![false; adjacency.len()];
    seen[start] = true;
    let mut nodes = vec![start];
    let mut k = 0;
    while k < nodes.len() {
        for &next in &adjacency[nodes[k]] {
            if !seen[next] {
                seen[next] = true;
                nodes.push(next);
            }
        }
        k += 1;
    }
    nodes
}

/// A star on the root: only reached if the forest logic above is wrong,
/// which the tests guard; it keeps the reader panic-free all the same.
fn unreachable_tree(n: usize, root: usize, names: &[String]) -> Skeleton {
    let parents = (0..n).map(|i| (i != root).then_some(root)).collect();
    let order = std::iter::once(root)
        .chain((0..n).filter(|&i| i != root))
        .collect();
    let depths = (0..n).map(|i| usize::from(i != root)).collect();
    Skeleton {
        names: names.to_vec(),
        parents,
        root,
        order,
        depths,
        source: SkeletonSource::Inferred,
    }
}

/// The frames inference looks at in a motion of `count` frames: every
/// frame, or [`INFER_FRAMES`] spread evenly.
pub(crate) fn sample_frames(count: usize) -> Vec<usize> {
    spread_frames(count, INFER_FRAMES)
}

/// Up to `max` frame indices spread evenly over `count` frames.
fn spread_frames(count: usize, max: usize) -> Vec<usize> {
    if count <= max {
        return (0..count).collect();
    }
    (0..max).map(|k| k * (count - 1) / (max - 1)).collect()
}

/// Cost of joining each pair: the spread (standard deviation over time) of
/// their distance plus a small share of the mean distance. `INFINITY` where
/// the pair has too few frames in common. Row-major upper triangle in a full
/// `n × n` matrix.
fn pair_costs(motion: &Motion, frames: &[usize]) -> Vec<f64> {
    let n = motion.marker_count();
    // Mean and variance per pair from sums of the distance less the pair's
    // first distance (shifted sums: no division in the loop, and no loss of
    // precision when the spread is tiny beside the distance).
    let mut count = vec![0u32; n * n];
    let mut first = vec![0.0f64; n * n];
    let mut sum = vec![0.0f64; n * n];
    let mut sum2 = vec![0.0f64; n * n];
    // Each pair's first distance, from the first frame that has both.
    let mut has_first = vec![false; n * n];
    let mut left = n * n.saturating_sub(1) / 2;
    for &f in frames {
        if left == 0 {
            break;
        }
        let pose = motion.frame(f);
        for (a, &pa) in pose.iter().enumerate() {
            if !is_present(pa) {
                continue;
            }
            for (b, &pb) in pose.iter().enumerate().skip(a + 1) {
                let k = a * n + b;
                if !has_first[k] && is_present(pb) {
                    has_first[k] = true;
                    first[k] = pa.distance(pb);
                    left -= 1;
                }
            }
        }
    }
    // The coordinates of a frame apart (x, y, z), so that a frame with
    // every marker runs one loop over pairs without branches; such frames
    // count for every pair at once, after the loop.
    let (mut xs, mut ys, mut zs) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut full_frames = 0u32;
    for &f in frames {
        let pose = motion.frame(f);
        if pose.iter().all(|p| is_present(*p)) {
            full_frames += 1;
            for (m, p) in pose.iter().enumerate() {
                (xs[m], ys[m], zs[m]) = (p.x, p.y, p.z);
            }
            for a in 0..n {
                let row = a * n;
                let (xa, ya, za) = (xs[a], ys[a], zs[a]);
                let span = row + a + 1..row + n;
                let pairs = xs[a + 1..]
                    .iter()
                    .zip(&ys[a + 1..])
                    .zip(&zs[a + 1..])
                    .zip(&first[span.clone()])
                    .zip(&mut sum[span.clone()])
                    .zip(&mut sum2[span]);
                for (((((x, y), z), f0), s), s2) in pairs {
                    // DVec3::distance, term for term.
                    let (dx, dy, dz) = (xa - x, ya - y, za - z);
                    let e = (dx * dx + dy * dy + dz * dz).sqrt() - f0;
                    *s += e;
                    *s2 += e * e;
                }
            }
            continue;
        }
        for (a, &pa) in pose.iter().enumerate() {
            if !is_present(pa) {
                continue;
            }
            let row = a * n;
            for (b, &pb) in pose.iter().enumerate().skip(a + 1) {
                if !is_present(pb) {
                    continue;
                }
                let k = row + b;
                count[k] += 1;
                let e = pa.distance(pb) - first[k];
                sum[k] += e;
                sum2[k] += e * e;
            }
        }
    }
    for a in 0..n {
        for c in &mut count[a * n + a + 1..(a + 1) * n] {
            *c += full_frames;
        }
    }
    let mut mean = vec![0.0f64; n * n];
    let mut m2 = vec![0.0f64; n * n];
    for k in 0..n * n {
        if count[k] > 0 {
            let c = f64::from(count[k]);
            let shift = sum[k] / c;
            mean[k] = first[k] + shift;
            m2[k] = (sum2[k] - sum[k] * shift).max(0.0);
        }
    }
    let mut cost = vec![f64::INFINITY; n * n];
    for a in 0..n {
        for b in a + 1..n {
            let k = a * n + b;
            if count[k] as usize >= MIN_COMMON.min(frames.len().max(1)) && count[k] > 0 {
                let spread = (m2[k] / f64::from(count[k])).sqrt();
                let c = spread + PROXIMITY_WEIGHT * mean[k];
                cost[k] = c;
                cost[b * n + a] = c;
            }
        }
    }
    cost
}

/// Prim's algorithm on the dense cost matrix; where finite edges run out, a
/// new tree is started, so the result is a spanning forest.
fn spanning_forest(n: usize, cost: &[f64]) -> Vec<(usize, usize)> {
    let mut in_tree = vec![false; n];
    let mut best = vec![f64::INFINITY; n];
    let mut from = vec![usize::MAX; n];
    let mut edges = Vec::with_capacity(n.saturating_sub(1));
    for _ in 0..n {
        // Next node: the cheapest link to the tree, or a fresh start.
        let next = (0..n)
            .filter(|&i| !in_tree[i])
            .min_by(|&a, &b| best[a].total_cmp(&best[b]).then(a.cmp(&b)));
        let Some(next) = next else { break };
        in_tree[next] = true;
        if best[next].is_finite() {
            edges.push((from[next], next));
        }
        for j in 0..n {
            if !in_tree[j] && cost[next * n + j] < best[j] {
                best[j] = cost[next * n + j];
                from[j] = next;
            }
        }
    }
    edges
}

/// How strongly a name says "pelvis": lower is better, `None` is no match.
fn pelvis_rank(name: &str) -> Option<u8> {
    // Vicon and Motive prefix labels with the subject: `Derrick:LASI`.
    let name = name.rsplit_once(':').map_or(name, |(_, label)| label);
    let lower: String = name
        .chars()
        .filter(char::is_ascii_alphanumeric)
        .collect::<String>()
        .to_ascii_lowercase();
    let l = lower.as_str();
    if l == "root" {
        return Some(0);
    }
    if l.contains("pelvis") {
        return Some(1);
    }
    if l.contains("sacr") {
        return Some(2);
    }
    if matches!(l, "hip" | "hips" | "midhip" | "hipcenter" | "hipcentre") || l.contains("midhip") {
        return Some(3);
    }
    if l.contains("mid") && (l.contains("asi") || l.contains("psi")) {
        return Some(4);
    }
    // RASI, LASI, R.ASIS, r.ASIS_study, RPSI, L.PSIS … (but not "xpsi…" words).
    let stripped = l.trim_start_matches('v').trim_start_matches(['r', 'l']);
    if stripped.starts_with("asi") || stripped.starts_with("psi") {
        return Some(5);
    }
    if l.starts_with("pel") {
        return Some(6);
    }
    if l.contains("hip") && !l.contains("hjc") {
        return Some(7);
    }
    None
}

/// The root: the best pelvis-like name (the most central of equals), else
/// the centre of the tree; only markers of the largest connected part count,
/// so a virtual marker with no data never becomes the root. Returns whether
/// a name decided it.
fn choose_root(names: &[String], adjacency: &[Vec<usize>]) -> (usize, bool) {
    let n = names.len();
    let mut largest: Vec<usize> = Vec::new();
    let mut seen = vec![false; n];
    for start in 0..n {
        if !seen[start] {
            let component = component_of(start, adjacency);
            for &i in &component {
                seen[i] = true;
            }
            if component.len() > largest.len() {
                largest = component;
            }
        }
    }
    let eccentricity = |i: usize| hop_eccentricity(i, adjacency);
    let ranked = largest
        .iter()
        .filter_map(|&i| pelvis_rank(&names[i]).map(|r| (r, eccentricity(i), i)))
        .min();
    match ranked {
        Some((_, _, i)) => (i, true),
        None => {
            let centre = largest
                .iter()
                .copied()
                .min_by_key(|&i| (eccentricity(i), i))
                .unwrap_or(0);
            (centre, false)
        }
    }
}

/// The largest number of edges from `start` to any node of its component.
fn hop_eccentricity(start: usize, adjacency: &[Vec<usize>]) -> usize {
    let mut depth = vec![usize::MAX; adjacency.len()];
    depth[start] = 0;
    let mut queue = std::collections::VecDeque::from([start]);
    let mut far = 0;
    while let Some(node) = queue.pop_front() {
        far = far.max(depth[node]);
        for &next in &adjacency[node] {
            if depth[next] == usize::MAX {
                depth[next] = depth[node] + 1;
                queue.push_back(next);
            }
        }
    }
    far
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::{MISSING, Units};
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
        let bytes = include_bytes!("../../tests/fixtures/opensim-core/hist_walk1.trc");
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
