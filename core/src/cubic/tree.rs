//! Cubic recovery on a skeletal rig, by glTF's rule for a node tree: each
//! joint's local rotation is a Hermite curve on its quaternion's four
//! components, normalised; the root's path a Hermite curve; the bone
//! lengths linear. The end anchor's rotation is first put on the start's
//! side (q_b → −q_b when q_a·q_b < 0), as glTF's players need consecutive
//! keys, and the offsets are fitted, as for positions, to the source's
//! frames between the anchors: each frame's rotation on the side of the
//! chord's point at its u, and its root position.

use glam::{DQuat, DVec3, DVec4};

use super::{Normal, Tangents, Turn, f32_round, weights};
use crate::anchor::AnchorRef;
use crate::motion::is_present;
use crate::pose::Poses;
use crate::quat;

fn vec4(q: DQuat) -> DVec4 {
    DVec4::new(q.x, q.y, q.z, q.w)
}

/// One segment of a skeletal rig's cubic recovery.
#[derive(Clone, Debug)]
pub struct TreeCurve {
    /// Per node: the start's rotation and the end's, on its side.
    qa: Vec<DVec4>,
    qb: Vec<DVec4>,
    turns: Vec<Turn>,
    ra: DVec3,
    rb: DVec3,
    root: Tangents,
    la: Vec<f64>,
    lb: Vec<f64>,
}

impl TreeCurve {
    /// The segment from `a` to `b` with the root's tangents `root` and one
    /// turn per node (missing ones are the line).
    #[must_use]
    pub fn new(a: AnchorRef<'_>, b: AnchorRef<'_>, root: Tangents, turns: &[Turn]) -> Self {
        let (qa, qb) = ends(a, b);
        let mut turns = turns.to_vec();
        turns.resize(qa.len(), [DVec4::ZERO; 2]);
        Self {
            qa,
            qb,
            turns,
            ra: a.root,
            rb: b.root,
            root,
            la: a.lengths.to_vec(),
            lb: b.lengths.to_vec(),
        }
    }

    /// The pose at `u` (0 at the start, 1 at the end): the rotations and
    /// lengths into the slices, the root returned.
    pub fn pose_at(&self, u: f64, rotations: &mut [DQuat], lengths: &mut [f64]) -> DVec3 {
        let (w0, w1) = weights(u);
        for (i, (q, l)) in rotations.iter_mut().zip(lengths.iter_mut()).enumerate() {
            *q = rotation_at(self.qa[i], self.qb[i], &self.turns[i], u);
            *l = self.la[i] + u * (self.lb[i] - self.la[i]);
        }
        self.ra.lerp(self.rb, u) + self.root[0] * w0 + self.root[1] * w1
    }
}

/// A joint's rotation at `u` on a segment from `qa` to `qb` (4-vectors,
/// `qb` on `qa`'s side) with the turn `d`: Hermite on the components, then
/// normalised, glTF's rule.
#[inline]
#[must_use]
pub(crate) fn rotation_at(qa: DVec4, qb: DVec4, d: &Turn, u: f64) -> DQuat {
    let (w0, w1) = weights(u);
    let v = qa.lerp(qb, u) + d[0] * w0 + d[1] * w1;
    quat::normalize_or(DQuat::from_vec4(v), DQuat::from_vec4(qa))
}

/// A segment's two rotations as 4-vectors, the end on the start's side.
#[inline]
#[must_use]
pub(crate) fn rotation_ends(qa: DQuat, qb: DQuat) -> (DVec4, DVec4) {
    let (qa, qb) = (vec4(qa), vec4(qb));
    (qa, if qa.dot(qb) < 0.0 { -qb } else { qb })
}

/// One joint's turn on the segment from frame `a` to frame `b`, fitted to
/// its rotations `q` strictly between (each on the side of the chord's
/// point at its u), as [`fit_into`] fits every joint's.
#[must_use]
pub(crate) fn fit_turn(q: &[DQuat], a: usize, b: usize) -> Turn {
    let (qa, qb) = rotation_ends(q[a], q[b]);
    let mut normal = Normal::<DVec4>::default();
    let inv = 1.0 / (b - a) as f64;
    for (t, q) in q.iter().enumerate().take(b).skip(a + 1) {
        let u = (t - a) as f64 * inv;
        let (w0, w1) = weights(u);
        let chord = qa.lerp(qb, u);
        let q = vec4(*q);
        normal.add_weighted(w0, w1, if q.dot(chord) < 0.0 { -q } else { q } - chord);
    }
    normal.solve()
}

/// Per node, the two ends' rotations as 4-vectors, the end on the start's
/// side.
fn ends(a: AnchorRef<'_>, b: AnchorRef<'_>) -> (Vec<DVec4>, Vec<DVec4>) {
    a.rotations
        .iter()
        .zip(b.rotations)
        .map(|(&qa, &qb)| rotation_ends(qa, qb))
        .unzip()
}

/// Fits the root's tangents and every joint's turn on the segment from
/// `a` to `b` to the source's frames strictly between (a frame the source
/// has no sample of at all is not fitted to).
pub(crate) fn fit_into(
    poses: &Poses,
    a: &AnchorRef<'_>,
    b: &AnchorRef<'_>,
    root: &mut Tangents,
    turns: &mut [Turn],
) {
    let (qa, qb) = ends(*a, *b);
    let mut path = Normal::<DVec3>::default();
    let mut normals = vec![Normal::<DVec4>::default(); qa.len()];
    if b.frame > a.frame + 1 {
        let inv = 1.0 / (b.frame - a.frame) as f64;
        for t in a.frame + 1..b.frame {
            if !poses.original(t).iter().any(|o| is_present(*o)) {
                continue;
            }
            let u = (t - a.frame) as f64 * inv;
            let (w0, w1) = weights(u);
            path.add_weighted(w0, w1, poses.root_path()[t] - a.root.lerp(b.root, u));
            for (i, q) in poses.rotations(t).iter().enumerate().take(normals.len()) {
                let chord = qa[i].lerp(qb[i], u);
                let q = vec4(*q);
                let q = if q.dot(chord) < 0.0 { -q } else { q };
                normals[i].add_weighted(w0, w1, q - chord);
            }
        }
    }
    *root = path.solve();
    for (t, n) in turns.iter_mut().zip(&normals) {
        *t = n.solve();
    }
}

/// Rounds every component to f32 (what the file stores).
#[must_use]
pub(crate) fn round4(v: DVec4) -> DVec4 {
    f32_round(v.truncate()).extend(f32_round(DVec3::new(v.w, 0.0, 0.0)).x)
}
