//! Recovery of the full motion from anchors (thesis §7.2, SPEC §8).
//!
//! Anchors are key frames (their own pose) and reference frames (their
//! cluster's centre pose at their own root position). Between two anchors:
//! - **slerp**: the root linear, each rotation by slerp, each length linear;
//! - **linear**: every marker's position linear (the thesis' experiments);
//! - **cubic**: every marker's position on a Hermite segment whose tangents
//!   were fitted to the source between the anchors ([`crate::cubic`]).

use glam::{DQuat, DVec3};

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

pub use crate::anchor::{Anchor, AnchorRef};
use crate::cubic::{Fitted, Tangents, TreeCurve, Turn, at, at_into};
use crate::pose::{Rig, place, reconstruct, reconstruct_relative};
use crate::quat::SlerpArc;

/// How frames between anchors are filled in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Recovery {
    /// Rotations by slerp, root and lengths linear.
    Slerp,
    /// Marker positions linear (the thesis' recovery).
    Linear,
    /// Marker positions on cubic Hermite segments with fitted tangents:
    /// the product's default (`docs/decisions.md`: it wins at the same
    /// payload on all four experiment motions).
    #[default]
    Cubic,
}

impl Recovery {
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Slerp => "slerp",
            Self::Linear => "linear",
            Self::Cubic => "cubic",
        }
    }

    /// Whether it blends marker positions (linear and cubic) rather than
    /// the tree's rotations (slerp).
    #[must_use]
    pub fn on_positions(self) -> bool {
        !matches!(self, Self::Slerp)
    }

    /// From its name (`slerp`, `linear`, `cubic`).
    #[must_use]
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "slerp" => Some(Self::Slerp),
            "linear" => Some(Self::Linear),
            "cubic" => Some(Self::Cubic),
            _ => None,
        }
    }
}

/// Recovers frames strictly between two anchors, calling `each(frame,
/// positions)` for every one. Positions are in file units.
pub struct Segment<'a> {
    rig: &'a Rig,
    a: AnchorRef<'a>,
    b: AnchorRef<'a>,
    mode: Recovery,
    arcs: Vec<SlerpArc>,
    /// Per arc, sin(j·θ/steps) for j = 0..=steps, `steps + 1` apart.
    sines: Vec<f64>,
    xa: Vec<DVec3>,
    xb: Vec<DVec3>,
    /// Cubic on markers: per node, the tangent offsets.
    tangents: Vec<Tangents>,
    /// Cubic on a skeletal rig: the tree's curves.
    tree: Option<TreeCurve>,
    rotations: Vec<DQuat>,
    lengths: Vec<f64>,
}

impl std::fmt::Debug for Segment<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Segment")
            .field("a", &self.a.frame)
            .field("b", &self.b.frame)
            .field("mode", &self.mode)
            .finish_non_exhaustive()
    }
}

impl<'a> Segment<'a> {
    #[must_use]
    pub fn new(rig: &'a Rig, a: &'a Anchor, b: &'a Anchor, mode: Recovery) -> Self {
        Self::between(rig, a.view(), b.view(), mode)
    }

    /// A cubic segment with its tangent offsets ([`Fitted::segment`]): on
    /// a marker rig one per node in `points`; on a skeletal rig the root's
    /// in `points` and one turn per node.
    #[must_use]
    pub fn cubic(
        rig: &'a Rig,
        a: AnchorRef<'a>,
        b: AnchorRef<'a>,
        points: &[Tangents],
        turns: &[Turn],
    ) -> Self {
        let mut seg = Self::positions(rig, a, b, Recovery::Cubic);
        if rig.local {
            let root = points.first().copied().unwrap_or([DVec3::ZERO; 2]);
            seg.tree = Some(TreeCurve::new(a, b, root, turns));
        } else {
            seg.tangents = points.to_vec();
            seg.tangents.resize(rig.node_count(), [DVec3::ZERO; 2]);
        }
        seg
    }

    /// [`Segment::new`] on borrowed anchors.
    ///
    /// # Panics
    /// For [`Recovery::Cubic`], whose segments need their tangents
    /// ([`Segment::cubic`]).
    #[must_use]
    pub fn between(rig: &'a Rig, a: AnchorRef<'a>, b: AnchorRef<'a>, mode: Recovery) -> Self {
        assert!(
            mode != Recovery::Cubic,
            "a cubic segment is made with its tangents (Segment::cubic)"
        );
        Self::positions(rig, a, b, mode)
    }

    fn positions(rig: &'a Rig, a: AnchorRef<'a>, b: AnchorRef<'a>, mode: Recovery) -> Self {
        let n = rig.node_count();
        let mut xa = Vec::new();
        let mut xb = Vec::new();
        let mut arcs = Vec::new();
        let mut sines = Vec::new();
        match mode {
            // A tree's curves are made by `Segment::cubic` (`TreeCurve`).
            Recovery::Cubic if rig.local => {}
            Recovery::Linear | Recovery::Cubic => {
                xa = vec![DVec3::ZERO; n];
                xb = vec![DVec3::ZERO; n];
                reconstruct(rig, a.root, a.rotations, a.lengths, &mut xa);
                reconstruct(rig, b.root, b.rotations, b.lengths, &mut xb);
            }
            Recovery::Slerp => {
                arcs = (0..n)
                    .map(|i| SlerpArc::new(a.rotations[i], b.rotations[i]))
                    .collect();
                // The angles of a segment are j·θ/steps, evenly spaced: a
                // rotation by θ/steps, applied step after step (error
                // growing like j·ε), replaces two sines per bone and frame.
                let steps = (b.frame - a.frame).max(1);
                sines = vec![0.0; n * (steps + 1)];
                for (arc, table) in arcs.iter().zip(sines.chunks_exact_mut(steps + 1)) {
                    let (sin_d, cos_d) = (arc.theta / steps as f64).sin_cos();
                    let (mut s, mut c) = (0.0f64, 1.0f64);
                    for entry in table.iter_mut() {
                        *entry = s;
                        (s, c) = (s * cos_d + c * sin_d, c * cos_d - s * sin_d);
                    }
                }
            }
        }
        Self {
            rig,
            a,
            b,
            mode,
            arcs,
            sines,
            xa,
            xb,
            tangents: Vec::new(),
            tree: None,
            rotations: vec![DQuat::IDENTITY; n],
            lengths: vec![0.0; n],
        }
    }

    /// Positions of frame `t` (between the anchors, or at one of them).
    pub fn frame_into(&mut self, t: usize, out: &mut [DVec3]) {
        let steps = (self.b.frame - self.a.frame).max(1);
        let k = t - self.a.frame;
        let u = k as f64 / steps as f64;
        match self.mode {
            Recovery::Linear => {
                for ((o, p), q) in out.iter_mut().zip(&self.xa).zip(&self.xb) {
                    *o = p.lerp(*q, u);
                }
            }
            Recovery::Cubic => match &self.tree {
                Some(tree) => {
                    let root = tree.pose_at(u, &mut self.rotations, &mut self.lengths);
                    reconstruct(self.rig, root, &self.rotations, &self.lengths, out);
                }
                None => at_into(out, &self.xa, &self.xb, &self.tangents, u),
            },
            Recovery::Slerp => {
                let tables = self.sines.chunks_exact(steps + 1);
                for (i, (arc, sines)) in self.arcs.iter().zip(tables).enumerate() {
                    self.rotations[i] = arc.at_step(k, steps, sines);
                    self.lengths[i] =
                        self.a.lengths[i] + u * (self.b.lengths[i] - self.a.lengths[i]);
                }
                let root = self.a.root.lerp(self.b.root, u);
                reconstruct(self.rig, root, &self.rotations, &self.lengths, out);
            }
        }
    }
}

/// The whole motion recovered from its anchors (sorted by frame, the first
/// at frame 0 and the last at frame `frames − 1`), frame-major positions.
/// `tangents`: for cubic recovery, each segment's tangent offsets
/// ([`crate::cubic::fit`]); empty otherwise.
///
/// # Panics
/// If there are no anchors, or they do not span the motion, or cubic
/// recovery is not given a segment's tangents.
#[must_use]
pub fn recover(
    rig: &Rig,
    frames: usize,
    anchors: &[Anchor],
    mode: Recovery,
    tangents: &Fitted,
) -> Vec<DVec3> {
    let views: Vec<AnchorRef<'_>> = anchors.iter().map(Anchor::view).collect();
    recover_views(rig, frames, &views, mode, tangents)
}

/// [`recover`] on borrowed anchors. Each anchor is reconstructed once, into
/// its own frame; linear and cubic recovery then blend those rows, which is
/// what [`Segment`] gives, to the bit. Frames are written once each, in
/// order.
///
/// # Panics
/// As [`recover`], and if the anchors' frames do not increase.
#[must_use]
pub fn recover_views(
    rig: &Rig,
    frames: usize,
    anchors: &[AnchorRef<'_>],
    mode: Recovery,
    tangents: &Fitted,
) -> Vec<DVec3> {
    recover_views_each(rig, frames, anchors, mode, tangents, |_, _| {})
}

/// [`recover_views`], handing `each(frame, positions)` every frame as soon
/// as it is written, in frame order, while it is still in cache (the
/// measures read it there rather than in a second pass over the motion).
///
/// # Panics
/// As [`recover_views`].
pub fn recover_views_each(
    rig: &Rig,
    frames: usize,
    anchors: &[AnchorRef<'_>],
    mode: Recovery,
    tangents: &Fitted,
    mut each: impl FnMut(usize, &[DVec3]),
) -> Vec<DVec3> {
    let n = rig.node_count();
    assert!(!anchors.is_empty(), "recovery needs anchors");
    assert_eq!(anchors[0].frame, 0, "the first frame is an anchor");
    assert_eq!(
        anchors[anchors.len() - 1].frame,
        frames - 1,
        "the last frame is an anchor"
    );
    assert!(
        anchors.windows(2).all(|w| w[0].frame < w[1].frame),
        "anchors are in frame order, one per frame"
    );
    if mode == Recovery::Cubic {
        assert!(
            tangents.covers(anchors.len(), n, rig.local),
            "cubic recovery takes every segment's tangents"
        );
    }
    // Anchors themselves exactly as their pose says. A pose several
    // anchors share (a centre, at each of its reference frames) is summed
    // down the tree once and moved to each root: what `reconstruct` does
    // for each, to the bit. Per pose: how many anchors use it, and its
    // positions relative to the root once summed.
    let pose_of = |a: &AnchorRef<'_>| (a.rotations.as_ptr(), a.lengths.as_ptr());
    let mut poses: HashMap<PoseKey, (usize, Vec<DVec3>), BuildHasherDefault<AddressHasher>> =
        HashMap::default();
    for a in anchors {
        poses.entry(pose_of(a)).or_default().0 += 1;
    }
    let mut anchor_row = |a: &AnchorRef<'_>, row: &mut [DVec3]| match poses.get_mut(&pose_of(a)) {
        Some((uses, relative)) if *uses > 1 => {
            if relative.is_empty() {
                relative.resize(n, DVec3::ZERO);
                reconstruct_relative(rig, a.rotations, a.lengths, relative);
            }
            row.copy_from_slice(relative);
            place(row, a.root);
        }
        _ => reconstruct(rig, a.root, a.rotations, a.lengths, row),
    };
    let mut out = Vec::with_capacity(frames * n);
    let (mut xa, mut xb) = (vec![DVec3::ZERO; n], vec![DVec3::ZERO; n]);
    let mut between = vec![DVec3::ZERO; n];
    anchor_row(&anchors[0], &mut xa);
    out.extend_from_slice(&xa);
    each(0, &xa);
    for (i, w) in anchors.windows(2).enumerate() {
        let (fa, fb) = (w[0].frame, w[1].frame);
        anchor_row(&w[1], &mut xb);
        match mode {
            Recovery::Linear => {
                let steps = (fb - fa) as f64;
                for t in fa + 1..fb {
                    let u = (t - fa) as f64 / steps;
                    out.extend(xa.iter().zip(&xb).map(|(p, q)| p.lerp(*q, u)));
                    each(t, &out[t * n..]);
                }
            }
            Recovery::Cubic if rig.local => {
                let (points, turns) = tangents.segment(i, n, true);
                let mut seg = Segment::cubic(rig, w[0], w[1], points, turns);
                for t in fa + 1..fb {
                    seg.frame_into(t, &mut between);
                    out.extend_from_slice(&between);
                    each(t, &between);
                }
            }
            Recovery::Cubic => {
                let d = tangents.segment(i, n, false).0;
                let steps = (fb - fa) as f64;
                for t in fa + 1..fb {
                    let u = (t - fa) as f64 / steps;
                    out.extend(
                        xa.iter()
                            .zip(&xb)
                            .zip(d)
                            .map(|((p, q), d)| at(*p, *q, d, u)),
                    );
                    each(t, &out[t * n..]);
                }
            }
            Recovery::Slerp if fb > fa + 1 => {
                let mut seg = Segment::between(rig, w[0], w[1], mode);
                for t in fa + 1..fb {
                    seg.frame_into(t, &mut between);
                    out.extend_from_slice(&between);
                    each(t, &between);
                }
            }
            Recovery::Slerp => {}
        }
        out.extend_from_slice(&xb);
        each(fb, &xb);
        std::mem::swap(&mut xa, &mut xb);
    }
    out
}

/// Where a pose's rotations and lengths are: the same two addresses, the
/// same pose.
type PoseKey = (*const DQuat, *const f64);

/// Hashes [`PoseKey`]s with a multiply per word (after FxHash): the keys
/// are addresses, not input an attacker chooses, and SipHash took 0.5 ms
/// of Cluster 4's 8 ms of recovery and measures on 10 478 frames.
#[derive(Default)]
struct AddressHasher(u64);

impl Hasher for AddressHasher {
    fn write(&mut self, bytes: &[u8]) {
        for b in bytes {
            self.write_u64(u64::from(*b));
        }
    }

    fn write_u64(&mut self, x: u64) {
        self.0 = (self.0.rotate_left(5) ^ x).wrapping_mul(0x517c_c1b7_2722_0a95);
    }

    fn write_usize(&mut self, x: usize) {
        self.write_u64(x as u64);
    }

    fn finish(&self) -> u64 {
        self.0
    }
}
