//! The tree inferred from the markers alone (SPEC §3): pair costs from how
//! rigidly two markers move together and how close they stay, a minimum
//! spanning forest joined into one tree, the root chosen by pelvis names and
//! the tree's centre, and the orientation from it.

use super::{Skeleton, SkeletonSource};
use crate::diagnostics::{Warning, WarningCode};
use crate::motion::{Motion, is_present};

/// At most this many frames, evenly spaced, are looked at by the inference:
/// a long take adds no information about which markers share a segment.
pub(super) const INFER_FRAMES: usize = 1000;

/// A pair needs this many frames with both markers to be judged.
pub(super) const MIN_COMMON: usize = 3;

/// Weight of the mean distance in an edge's cost, beside the spread: breaks
/// ties toward near neighbours when nothing moves (a static trial).
pub(super) const PROXIMITY_WEIGHT: f64 = 0.01;

/// Past this many markers no tree is inferred: the pairwise tables grow as
/// the square (5 × 8 bytes × n²: 40 MB at 1 000 markers), and no marker set
/// on a body is that large — such a file is a point cloud or a lie.
pub const INFER_MAX_MARKERS: usize = 1024;

pub(super) fn infer(motion: &Motion) -> (Skeleton, Vec<Warning>) {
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
pub(super) fn orient_from(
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
pub(super) fn component_of(start: usize, adjacency: &[Vec<usize>]) -> Vec<usize> {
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
pub(super) fn unreachable_tree(n: usize, root: usize, names: &[String]) -> Skeleton {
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
pub(super) fn spread_frames(count: usize, max: usize) -> Vec<usize> {
    if count <= max {
        return (0..count).collect();
    }
    (0..max).map(|k| k * (count - 1) / (max - 1)).collect()
}

/// Cost of joining each pair: the spread (standard deviation over time) of
/// their distance plus a small share of the mean distance. `INFINITY` where
/// the pair has too few frames in common. Row-major upper triangle in a full
/// `n × n` matrix.
pub(super) fn pair_costs(motion: &Motion, frames: &[usize]) -> Vec<f64> {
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
pub(super) fn spanning_forest(n: usize, cost: &[f64]) -> Vec<(usize, usize)> {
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
pub(super) fn pelvis_rank(name: &str) -> Option<u8> {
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
pub(super) fn choose_root(names: &[String], adjacency: &[Vec<usize>]) -> (usize, bool) {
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
pub(super) fn hop_eccentricity(start: usize, adjacency: &[Vec<usize>]) -> usize {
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
