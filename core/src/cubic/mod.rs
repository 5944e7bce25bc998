//! Cubic recovery (beyond the thesis): between two anchors every node
//! follows a cubic Hermite segment through the anchors' positions, whose
//! two tangents are fitted by least squares to the source's samples
//! strictly between them.
//!
//! The form is glTF's `CUBICSPLINE` sampler's: each segment has its own
//! out-tangent at its start and in-tangent at its end, so segments are
//! independent and the optimum's dynamic programme over segment costs
//! stays exact. With u = (t − a)/(b − a) the segment's parameter and
//! Δ = x_b − x_a its chord, the tangents are stored as offsets from the
//! chord, `d = m − Δ` (file units per segment), and since Hermite with
//! both tangents Δ is the straight line,
//!
//! ```text
//! x(u) = x_a + u·Δ + h₁₀(u)·d_out + h₁₁(u)·d_in,
//! h₁₀ = u(1 − u)²,  h₁₁ = u²(u − 1).
//! ```
//!
//! The fit minimises Σ_t |o_t − x(u_t)|² over the node's samples o_t
//! inside the segment (a 2 × 2 system per node, the same for x, y and z):
//! no sample, no offset (the line); one sample, the smallest offsets that
//! pass through it. Offsets are rounded to f32, the precision the key-frame
//! file stores, before anything uses them, so the error measured is that
//! of the file. A linear recovery is the cubic one with zero offsets, so
//! the fit's summed squared error is never above the line's.
//!
//! On a skeletal rig (local rotations) the curves are the tree's, as glTF
//! plays a node tree: [`TreeCurve`].

use std::ops::{Add, AddAssign, Div, Mul};

use glam::{DVec3, DVec4};

use crate::anchor::AnchorRef;
use crate::motion::is_present;
use crate::pose::{Poses, reconstruct};

mod tree;
pub use tree::TreeCurve;
pub(crate) use tree::{fit_turn, rotation_at, rotation_ends};

/// A node's tangent offsets on one segment: `[d_out at a, d_in at b]`.
pub type Tangents = [DVec3; 2];

/// A joint's tangent offsets on one segment, on its local rotation's
/// quaternion components (x, y, z, w): `[d_out at a, d_in at b]`.
pub type Turn = [DVec4; 2];

/// A cubic recovery's tangents, segment after segment (f32 values).
///
/// On a marker rig every node's position is a curve: `points` holds one
/// per node per segment and `turns` is empty. On a skeletal rig (local
/// rotations) the tree moves as glTF moves it: each joint's rotation is a
/// curve on its quaternion's components, normalised (`turns`, one per node
/// per segment), the root's path a curve (`points`, one per segment), and
/// the bone lengths linear.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Fitted {
    pub points: Vec<Tangents>,
    pub turns: Vec<Turn>,
}

impl Fitted {
    /// Whether it holds nothing (not a cubic recovery).
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.points.is_empty() && self.turns.is_empty()
    }

    /// Segment `i`'s tangents on a rig of `n` nodes: the points (all nodes,
    /// or the root's) and the turns (none, or all nodes).
    #[must_use]
    pub fn segment(&self, i: usize, n: usize, tree: bool) -> (&[Tangents], &[Turn]) {
        if tree {
            (&self.points[i..=i], &self.turns[i * n..(i + 1) * n])
        } else {
            (&self.points[i * n..(i + 1) * n], &[])
        }
    }

    /// Whether it has every segment's tangents for `anchors` anchors.
    #[must_use]
    pub fn covers(&self, anchors: usize, n: usize, tree: bool) -> bool {
        let segments = anchors.saturating_sub(1);
        if tree {
            self.points.len() == segments && self.turns.len() == segments * n
        } else {
            self.points.len() == segments * n && self.turns.is_empty()
        }
    }
}

/// The two Hermite weights of the tangents at `u`.
#[inline]
#[must_use]
pub fn weights(u: f64) -> (f64, f64) {
    let v = 1.0 - u;
    (u * v * v, u * u * (u - 1.0))
}

/// A node's position at `u` on its segment (every path that recovers a
/// cubic frame computes it so, to the bit).
#[inline]
#[must_use]
pub fn at(xa: DVec3, xb: DVec3, d: &Tangents, u: f64) -> DVec3 {
    let (w0, w1) = weights(u);
    xa.lerp(xb, u) + d[0] * w0 + d[1] * w1
}

/// `out` = every node at `u` on the segment.
#[inline]
pub fn at_into(out: &mut [DVec3], xa: &[DVec3], xb: &[DVec3], d: &[Tangents], u: f64) {
    for (((o, p), q), d) in out.iter_mut().zip(xa).zip(xb).zip(d) {
        *o = at(*p, *q, d, u);
    }
}

/// The normal equations of one node's fit, summed sample by sample, on
/// 3-vectors (positions) or 4-vectors (quaternion components).
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Normal<V = DVec3> {
    s00: f64,
    s01: f64,
    s11: f64,
    r0: V,
    r1: V,
    count: u32,
}

impl<V> Normal<V>
where
    V: Copy + Default + Add<Output = V> + AddAssign + Mul<f64, Output = V> + Div<f64, Output = V>,
{
    /// The normal equations from their sums over `count` samples (as
    /// [`Self::add_weighted`] would have summed them).
    pub(crate) fn from_sums(s00: f64, s01: f64, s11: f64, r0: V, r1: V, count: u32) -> Self {
        Self {
            s00,
            s01,
            s11,
            r0,
            r1,
            count,
        }
    }

    /// Adds a sample's residual `r` from the chord, with the tangents'
    /// weights at its `u`.
    #[inline]
    pub(crate) fn add_weighted(&mut self, w0: f64, w1: f64, r: V) {
        self.s00 += w0 * w0;
        self.s01 += w0 * w1;
        self.s11 += w1 * w1;
        self.r0 += r * w0;
        self.r1 += r * w1;
        self.count += 1;
    }

    /// The least-squares offsets (not rounded).
    fn offsets(&self) -> (V, V) {
        let zero = (V::default(), V::default());
        match self.count {
            0 => zero,
            // One sample: the minimum-norm offsets through it.
            1 => {
                let s = self.s00 + self.s11;
                if s > 0.0 {
                    (self.r0 / s, self.r1 / s)
                } else {
                    zero
                }
            }
            // Two samples at different u make the system regular (the
            // weights' ratio −(1 − u)/u is strictly monotone in u).
            _ => {
                let det = self.s00 * self.s11 - self.s01 * self.s01;
                if det.abs() > 0.0 && det.is_finite() {
                    (
                        (self.r0 * self.s11 + self.r1 * -self.s01) / det,
                        (self.r1 * self.s00 + self.r0 * -self.s01) / det,
                    )
                } else {
                    zero
                }
            }
        }
    }
}

impl Normal<DVec3> {
    /// Adds the sample `o` at `u`, against the chord's point `line`.
    #[inline]
    pub(crate) fn add(&mut self, u: f64, line: DVec3, o: DVec3) {
        let (w0, w1) = weights(u);
        self.add_weighted(w0, w1, o - line);
    }

    /// The least-squares offsets, rounded to f32.
    #[must_use]
    pub(crate) fn solve(&self) -> Tangents {
        let (d0, d1) = self.offsets();
        [f32_round(d0), f32_round(d1)]
    }
}

impl Normal<DVec4> {
    /// The least-squares offsets, rounded to f32.
    #[must_use]
    pub(crate) fn solve(&self) -> Turn {
        let (d0, d1) = self.offsets();
        [tree::round4(d0), tree::round4(d1)]
    }
}

/// `v` rounded to f32, component by component (non-finite offsets, which
/// a fit to finite samples does not give, become 0: the line).
#[inline]
#[must_use]
pub fn f32_round(v: DVec3) -> DVec3 {
    DVec3::new(f32_round_one(v.x), f32_round_one(v.y), f32_round_one(v.z))
}

/// One component as [`f32_round`] rounds it.
#[inline]
#[must_use]
pub(crate) fn f32_round_one(x: f64) -> f64 {
    let y = x as f32;
    if y.is_finite() { f64::from(y) } else { 0.0 }
}

/// Fits every node's offsets on the segment from frame `a` (positions
/// `xa`) to frame `b` (`xb`) to the source's samples strictly between,
/// into `out` (one per node). A node the source has no marker for (an
/// inferred joint) keeps the line.
pub(crate) fn fit_into(
    poses: &Poses,
    a: usize,
    b: usize,
    xa: &[DVec3],
    xb: &[DVec3],
    normals: &mut Vec<Normal>,
    out: &mut [Tangents],
) {
    normals.clear();
    normals.resize(xa.len(), Normal::default());
    if b > a + 1 {
        let inv = 1.0 / (b - a) as f64;
        for t in a + 1..b {
            let u = (t - a) as f64 * inv;
            for (m, o) in poses.original(t).iter().enumerate() {
                if m < normals.len() && is_present(*o) {
                    normals[m].add(u, xa[m].lerp(xb[m], u), *o);
                }
            }
        }
    }
    for (d, n) in out.iter_mut().zip(normals.iter()) {
        *d = n.solve();
    }
}

/// Every segment's tangents between consecutive `anchors`, fitted to the
/// source between them: what [`crate::recover::recover_views`] takes for
/// cubic recovery. On a marker rig, each node's position between the
/// anchors' reconstructed positions; on a skeletal rig, each joint's
/// rotation and the root's path ([`TreeCurve`]).
#[must_use]
pub fn fit(poses: &Poses, anchors: &[AnchorRef<'_>]) -> Fitted {
    let rig = poses.rig();
    let n = rig.node_count();
    let segments = anchors.len().saturating_sub(1);
    if rig.local {
        let mut fitted = Fitted {
            points: vec![[DVec3::ZERO; 2]; segments],
            turns: vec![[DVec4::ZERO; 2]; segments * n],
        };
        for (i, w) in anchors.windows(2).enumerate() {
            let (root, turns) = (&mut fitted.points[i], &mut fitted.turns[i * n..(i + 1) * n]);
            tree::fit_into(poses, &w[0], &w[1], root, turns);
        }
        return fitted;
    }
    let mut tangents = vec![[DVec3::ZERO; 2]; segments * n];
    let (mut xa, mut xb) = (vec![DVec3::ZERO; n], vec![DVec3::ZERO; n]);
    let mut normals = Vec::new();
    if let Some(first) = anchors.first() {
        reconstruct(rig, first.root, first.rotations, first.lengths, &mut xa);
    }
    for (w, out) in anchors.windows(2).zip(tangents.chunks_exact_mut(n.max(1))) {
        let b = &w[1];
        reconstruct(rig, b.root, b.rotations, b.lengths, &mut xb);
        fit_into(poses, w[0].frame, b.frame, &xa, &xb, &mut normals, out);
        std::mem::swap(&mut xa, &mut xb);
    }
    Fitted {
        points: tangents,
        turns: Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_offsets_are_the_line_and_the_ends_are_the_anchors() {
        let (a, b) = (DVec3::new(1.0, -2.0, 3.0), DVec3::new(4.0, 0.5, -1.0));
        let zero = [DVec3::ZERO; 2];
        for k in 0..=10 {
            let u = f64::from(k) / 10.0;
            assert!((at(a, b, &zero, u) - a.lerp(b, u)).length() < 1e-12);
        }
        let d = [DVec3::new(3.0, 1.0, -2.0), DVec3::new(-1.0, 5.0, 0.25)];
        assert_eq!(at(a, b, &d, 0.0), a);
        assert!((at(a, b, &d, 1.0) - b).length() < 1e-12);
    }

    #[test]
    fn a_cubic_through_the_anchors_is_fitted_exactly() {
        // Samples on a Hermite curve with known offsets: the fit finds them.
        let (a, b) = (DVec3::new(0.0, 1.0, 2.0), DVec3::new(10.0, -3.0, 5.0));
        let d = [DVec3::new(2.0, -1.0, 4.0), DVec3::new(-3.0, 0.5, 1.0)];
        let mut n = Normal::<DVec3>::default();
        for k in 1..12 {
            let u = f64::from(k) / 12.0;
            n.add(u, a.lerp(b, u), at(a, b, &d, u));
        }
        let got = n.solve();
        assert!((got[0] - d[0]).length() < 1e-5, "{got:?}");
        assert!((got[1] - d[1]).length() < 1e-5, "{got:?}");
    }

    #[test]
    fn one_sample_is_passed_through_and_none_keeps_the_line() {
        let (a, b) = (DVec3::ZERO, DVec3::X);
        let o = DVec3::new(0.3, 0.7, -0.2);
        let mut n = Normal::<DVec3>::default();
        n.add(0.25, a.lerp(b, 0.25), o);
        let d = n.solve();
        assert!((at(a, b, &d, 0.25) - o).length() < 1e-6);
        assert_eq!(Normal::<DVec3>::default().solve(), [DVec3::ZERO; 2]);
    }
}
