//! Takes compared by their key poses (thesis §7.1.4): Cluster 1 ignores
//! time, so a cyclic take collapses to one cycle's poses, and two takes can
//! be compared by those few poses instead of their thousands of frames.
//!
//! - **A take's key poses** ([`key_poses`]): Cluster 1 at [`THETA_DEG`]
//!   with each centre held at its key frame (the pseudo-code's update
//!   μ ← normalise(μ + η·x) with η = 0). A frame then joins a cluster only
//!   within θ of the cluster's key frame, so a cycle repeated adds no key
//!   pose: three walks in a row index to the key poses of one. Each key
//!   pose is kept as its named positions in metres, +Y up (a Z-up capture
//!   is turned, as the glTF export turns it), the samples the file lacked
//!   blank (NaN), with the take's bones (the tree's parent–child pairs).
//! - **Two poses' distance** ([`pose_distance`]): over the bones the takes
//!   share — a bone of either take whose two ends both takes name, names
//!   compared without case, subject prefix (`Derrick:`) and punctuation
//!   (`R.ASIS` is `RASIS`), and whose ends both poses have — the mean angle
//!   between the bones' directions after the one turn about the vertical
//!   that best aligns them (the way the subject faces does not count, nor
//!   where the subject stands, nor how tall the subject is). Fewer than
//!   [`MIN_SHARED_BONES`] shared bones: not comparable.
//! - **Two takes' distance** ([`compare`]): the symmetric mean of
//!   nearest-pose distances — each key pose of one take to its nearest in
//!   the other, averaged, both ways, the two means averaged. Order and
//!   repetition do not count.
//! - **The frame-by-frame baseline** ([`dtw`]): dynamic time warping of the
//!   takes' frames sampled at [`DTW_HZ`] ([`sampled_frames`]), the same pose
//!   distance, the warping path's mean.

use glam::{DQuat, DVec3};

use crate::axes::Up;
use crate::extract::{Algorithm, CentreUpdate, Params, cluster};
use crate::pose::Poses;

/// The clustering threshold of an index's key poses (degrees): about a
/// dozen key poses for a walking cycle, one or two for a still stand.
pub const THETA_DEG: f64 = 8.0;

/// The frame rate the baseline's frames are sampled at.
pub const DTW_HZ: f64 = 10.0;

/// Two poses with fewer shared bones than this are not compared.
pub const MIN_SHARED_BONES: usize = 3;

/// Bones shorter than this (metres) have no direction worth comparing (a
/// joint at its parent's place) and are skipped.
const MIN_BONE_M: f64 = 1e-3;

/// Some of a take's poses, as named positions.
#[derive(Clone, Debug, PartialEq)]
pub struct TakePoses {
    /// Node names, as the file has them.
    pub names: Vec<String>,
    /// The take's bones: (parent, child) node indices.
    pub bones: Vec<[usize; 2]>,
    /// The source frame of each pose.
    pub frames: Vec<usize>,
    /// Pose-major, node-minor; metres, +Y up; NaN where the file lacked
    /// the sample.
    pub positions: Vec<DVec3>,
    /// Frames in the take.
    pub frame_count: usize,
    pub rate_hz: f64,
    /// Whether the take was +Z up and turned.
    pub turned_from_z_up: bool,
}

impl TakePoses {
    #[must_use]
    pub fn pose_count(&self) -> usize {
        self.frames.len()
    }

    /// The positions of pose `i`.
    #[must_use]
    pub fn pose(&self, i: usize) -> &[DVec3] {
        let n = self.names.len();
        &self.positions[i * n..(i + 1) * n]
    }
}

/// A take's key poses: Cluster 1 at [`THETA_DEG`], centres held.
#[must_use]
pub fn key_poses(poses: &Poses) -> TakePoses {
    key_poses_at(poses, THETA_DEG)
}

/// [`key_poses`] at another threshold (degrees).
#[must_use]
pub fn key_poses_at(poses: &Poses, theta_deg: f64) -> TakePoses {
    let params = Params {
        threshold_deg: theta_deg,
        centre: CentreUpdate::LearningRate(0.0),
        ..Params::default()
    };
    let frames = if poses.frame_count() == 0 {
        Vec::new()
    } else {
        cluster(poses, Algorithm::Cluster1, &params).keyframes()
    };
    take_at(poses, frames)
}

/// The take's frames every 1/`hz` seconds (all of them below that rate):
/// what the baseline compares.
#[must_use]
pub fn sampled_frames(poses: &Poses, hz: f64) -> TakePoses {
    let step = (poses.rate_hz() / hz).round().max(1.0) as usize;
    take_at(poses, (0..poses.frame_count()).step_by(step).collect())
}

fn take_at(poses: &Poses, frames: Vec<usize>) -> TakePoses {
    let skeleton = poses.skeleton();
    let n = skeleton.len();
    let up = Up::detect(poses.originals(), n, poses.frame_count());
    let metres = poses.metres_per_unit();
    let turn = |p: DVec3| {
        let m = p * metres;
        match up {
            Up::Y => m,
            Up::Z => DVec3::new(m.x, m.z, -m.y),
        }
    };
    let mut positions = Vec::with_capacity(frames.len() * n);
    for &f in &frames {
        positions.extend(poses.original(f).iter().map(|&p| turn(p)));
    }
    let bones = (0..n)
        .filter_map(|c| skeleton.parent(c).map(|p| [p, c]))
        .collect();
    TakePoses {
        names: skeleton.names().to_vec(),
        bones,
        frames,
        positions,
        frame_count: poses.frame_count(),
        rate_hz: poses.rate_hz(),
        turned_from_z_up: up == Up::Z,
    }
}

/// The name two takes are matched by: without a subject prefix, case and
/// anything but letters and digits.
#[must_use]
pub fn match_key(name: &str) -> String {
    let bare = name.rsplit(':').next().unwrap_or(name);
    bare.chars()
        .filter(char::is_ascii_alphanumeric)
        .map(|c| c.to_ascii_lowercase())
        .collect()
}

/// The bones two takes share: each as (a's two nodes, b's two nodes).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Pairing {
    pub bones: Vec<([usize; 2], [usize; 2])>,
}

impl Pairing {
    /// The bones of either take whose two ends both take name (a name two
    /// nodes of one take share matches nothing).
    #[must_use]
    pub fn of(a: &TakePoses, b: &TakePoses) -> Self {
        let ka = keys(&a.names);
        let kb = keys(&b.names);
        let mut bones: Vec<([usize; 2], [usize; 2])> = Vec::new();
        let mut seen = std::collections::HashSet::new();
        let mut add = |pa: [usize; 2], pb: [usize; 2]| {
            let key = (pa[0].min(pa[1]), pa[0].max(pa[1]));
            if seen.insert(key) {
                bones.push((pa, pb));
            }
        };
        for &[p, c] in &a.bones {
            if let (Some(bp), Some(bc)) = (find(&kb, &ka[p]), find(&kb, &ka[c])) {
                add([p, c], [bp, bc]);
            }
        }
        for &[p, c] in &b.bones {
            if let (Some(ap), Some(ac)) = (find(&ka, &kb[p]), find(&ka, &kb[c])) {
                add([ap, ac], [p, c]);
            }
        }
        Self { bones }
    }

    #[must_use]
    pub fn len(&self) -> usize {
        self.bones.len()
    }

    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.bones.is_empty()
    }
}

fn keys(names: &[String]) -> Vec<String> {
    let keys: Vec<String> = names.iter().map(|n| match_key(n)).collect();
    // A key two nodes share is ambiguous: blanked, it matches nothing.
    let mut count = std::collections::HashMap::<&str, usize>::new();
    for k in &keys {
        *count.entry(k.as_str()).or_default() += 1;
    }
    keys.iter()
        .map(|k| {
            if count[k.as_str()] > 1 {
                String::new()
            } else {
                k.clone()
            }
        })
        .collect()
}

fn find(keys: &[String], key: &str) -> Option<usize> {
    if key.is_empty() {
        return None;
    }
    keys.iter().position(|k| k == key)
}

/// The mean angle (degrees) between two poses' shared bones after the best
/// turn about the vertical; `None` with fewer than [`MIN_SHARED_BONES`]
/// bones both poses have.
#[must_use]
pub fn pose_distance(a: &[DVec3], b: &[DVec3], pairing: &Pairing) -> Option<f64> {
    let mut pairs: Vec<(DVec3, DVec3)> = Vec::with_capacity(pairing.len());
    for &([ap, ac], [bp, bc]) in &pairing.bones {
        let u = a[ac] - a[ap];
        let v = b[bc] - b[bp];
        if u.length() < MIN_BONE_M || v.length() < MIN_BONE_M {
            continue;
        }
        // A missing end (NaN) has no direction either.
        if let (Some(u), Some(v)) = (u.try_normalize(), v.try_normalize()) {
            pairs.push((u, v));
        }
    }
    if pairs.len() < MIN_SHARED_BONES {
        return None;
    }
    // The turn φ about +Y that maximises Σ u·R(φ)v: with
    // R(φ)v = (vx cos φ + vz sin φ, vy, −vx sin φ + vz cos φ), the sum is
    // C cos φ + S sin φ + const, largest at φ = atan2(S, C).
    let (c, s) = pairs.iter().fold((0.0, 0.0), |(c, s), (u, v)| {
        (c + u.x * v.x + u.z * v.z, s + u.x * v.z - u.z * v.x)
    });
    let turn = DQuat::from_rotation_y(s.atan2(c));
    let total: f64 = pairs
        .iter()
        .map(|(u, v)| {
            let w = turn * *v;
            u.cross(w).length().atan2(u.dot(w)).to_degrees()
        })
        .sum();
    Some(total / pairs.len() as f64)
}

/// How two takes compare.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Comparison {
    /// Degrees; `None` when the takes share too few bones (or no pose of
    /// one has enough of them present with a pose of the other).
    pub distance_deg: Option<f64>,
    /// The bones the takes share by name.
    pub shared_bones: usize,
}

/// The symmetric mean of nearest-pose distances between two takes' poses.
#[must_use]
pub fn compare(a: &TakePoses, b: &TakePoses) -> Comparison {
    let pairing = Pairing::of(a, b);
    let shared_bones = pairing.len();
    if shared_bones < MIN_SHARED_BONES || a.pose_count() == 0 || b.pose_count() == 0 {
        return Comparison {
            distance_deg: None,
            shared_bones,
        };
    }
    let (na, nb) = (a.pose_count(), b.pose_count());
    let d: Vec<Option<f64>> = (0..na)
        .flat_map(|i| (0..nb).map(move |j| (i, j)))
        .map(|(i, j)| pose_distance(a.pose(i), b.pose(j), &pairing))
        .collect();
    let nearest_mean = |rows: usize, cols: usize, at: &dyn Fn(usize, usize) -> Option<f64>| {
        let nearest: Vec<f64> = (0..rows)
            .filter_map(|i| (0..cols).filter_map(|j| at(i, j)).min_by(f64::total_cmp))
            .collect();
        (!nearest.is_empty()).then(|| nearest.iter().sum::<f64>() / nearest.len() as f64)
    };
    let ab = nearest_mean(na, nb, &|i, j| d[i * nb + j]);
    let ba = nearest_mean(nb, na, &|j, i| d[i * nb + j]);
    Comparison {
        distance_deg: ab.zip(ba).map(|(x, y)| (x + y) / 2.0),
        shared_bones,
    }
}

/// Dynamic time warping of two takes' poses in order: the least mean pose
/// distance along a path from both first poses to both last ones, each
/// step advancing one take or both. A pose pair that cannot be compared
/// costs 180°, the largest angle.
#[must_use]
pub fn dtw(a: &TakePoses, b: &TakePoses) -> Comparison {
    let pairing = Pairing::of(a, b);
    let shared_bones = pairing.len();
    let (na, nb) = (a.pose_count(), b.pose_count());
    if shared_bones < MIN_SHARED_BONES || na == 0 || nb == 0 {
        return Comparison {
            distance_deg: None,
            shared_bones,
        };
    }
    // Per cell: the path's total cost and its length in steps.
    let mut total = vec![(f64::INFINITY, 0_usize); na * nb];
    for i in 0..na {
        for j in 0..nb {
            let cost = pose_distance(a.pose(i), b.pose(j), &pairing).unwrap_or(180.0);
            let best = if i == 0 && j == 0 {
                (0.0, 0)
            } else {
                let mut best = (f64::INFINITY, 0);
                let mut consider = |k: usize| {
                    let (t, l) = total[k];
                    if t < best.0 {
                        best = (t, l);
                    }
                };
                if i > 0 && j > 0 {
                    consider((i - 1) * nb + j - 1);
                }
                if i > 0 {
                    consider((i - 1) * nb + j);
                }
                if j > 0 {
                    consider(i * nb + j - 1);
                }
                best
            };
            total[i * nb + j] = (best.0 + cost, best.1 + 1);
        }
    }
    let (t, l) = total[na * nb - 1];
    Comparison {
        distance_deg: Some(t / l as f64),
        shared_bones,
    }
}

/// The takes of `index` ranked against `query` by `measure` ([`compare`]
/// or [`dtw`]): nearest first, the ones it cannot compare last, each with
/// its position in `index`.
#[must_use]
pub fn rank<'a>(
    query: &TakePoses,
    index: impl IntoIterator<Item = &'a TakePoses>,
    measure: fn(&TakePoses, &TakePoses) -> Comparison,
) -> Vec<(usize, Comparison)> {
    let mut out: Vec<(usize, Comparison)> = index
        .into_iter()
        .enumerate()
        .map(|(i, take)| (i, measure(query, take)))
        .collect();
    out.sort_by(|(i, x), (j, y)| match (x.distance_deg, y.distance_deg) {
        (Some(a), Some(b)) => a.total_cmp(&b).then(i.cmp(j)),
        (Some(_), None) => std::cmp::Ordering::Less,
        (None, Some(_)) => std::cmp::Ordering::Greater,
        (None, None) => y.shared_bones.cmp(&x.shared_bones).then(i.cmp(j)),
    });
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn take(names: &[&str], bones: &[[usize; 2]], poses: &[Vec<DVec3>]) -> TakePoses {
        TakePoses {
            names: names.iter().map(|s| (*s).to_owned()).collect(),
            bones: bones.to_vec(),
            frames: (0..poses.len()).collect(),
            positions: poses.concat(),
            frame_count: poses.len(),
            rate_hz: 100.0,
            turned_from_z_up: false,
        }
    }

    fn star(angle: f64) -> Vec<DVec3> {
        vec![
            DVec3::ZERO,
            DVec3::Y,
            DVec3::new(angle.cos(), 0.0, angle.sin()),
            DVec3::new(0.0, -1.0, 0.5),
        ]
    }

    #[test]
    fn names_match_without_case_prefix_or_punctuation() {
        assert_eq!(match_key("Derrick:R.ASIS"), "rasis");
        assert_eq!(match_key("r_asis"), "rasis");
        let a = take(
            &["Root", "L.Knee", "R.Knee", "Head"],
            &[[0, 1], [0, 2], [0, 3]],
            &[star(0.0)],
        );
        let b = take(
            &["s:ROOT", "LKnee", "R_KNEE", "Toe"],
            &[[0, 1], [0, 2], [0, 3]],
            &[star(0.0)],
        );
        assert_eq!(Pairing::of(&a, &b).len(), 2);
    }

    #[test]
    fn a_turn_about_the_vertical_and_a_change_of_size_do_not_count() {
        let names = ["root", "a", "b", "c"];
        let bones = [[0, 1], [0, 2], [0, 3]];
        let a = take(&names, &bones, &[star(0.3)]);
        let turned: Vec<DVec3> = star(0.3)
            .iter()
            .map(|&p| DQuat::from_rotation_y(1.1) * p * 1.7 + DVec3::X)
            .collect();
        let b = take(&names, &bones, &[turned]);
        let d = compare(&a, &b).distance_deg.unwrap();
        assert!(d < 1e-6, "{d}");
        // A bone that really moved does count.
        let c = take(&names, &bones, &[star(1.3)]);
        let d = compare(&a, &c).distance_deg.unwrap();
        assert!(d > 5.0, "{d}");
    }

    #[test]
    fn order_and_repetition_do_not_count_but_time_warping_sees_order() {
        let names = ["root", "a", "b", "c"];
        let bones = [[0, 1], [0, 2], [0, 3]];
        let mut tilt = star(0.0);
        tilt[1] = DVec3::new(0.6, 0.8, 0.0);
        let once = take(&names, &bones, &[star(0.0), tilt.clone()]);
        let thrice = take(
            &names,
            &bones,
            &[
                tilt.clone(),
                star(0.0),
                tilt.clone(),
                star(0.0),
                tilt.clone(),
                star(0.0),
            ],
        );
        assert!(compare(&once, &thrice).distance_deg.unwrap() < 1e-9);
        assert!(dtw(&once, &thrice).distance_deg.unwrap() > 1.0);
    }

    #[test]
    fn too_few_shared_bones_are_not_comparable_and_rank_last() {
        let a = take(
            &["root", "a", "b", "c"],
            &[[0, 1], [0, 2], [0, 3]],
            &[star(0.0)],
        );
        let b = take(
            &["root", "a", "x", "y"],
            &[[0, 1], [0, 2], [0, 3]],
            &[star(0.0)],
        );
        let c = take(
            &["root", "a", "b", "c"],
            &[[0, 1], [0, 2], [0, 3]],
            &[star(0.5)],
        );
        assert_eq!(compare(&a, &b).distance_deg, None);
        let ranked = rank(&a, &[b, c], compare);
        assert_eq!(ranked[0].0, 1);
        assert_eq!(ranked[1].1.distance_deg, None);
    }
}
