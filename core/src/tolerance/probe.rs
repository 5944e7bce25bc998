//! Segments from one start checked against a tolerance, fast, for the
//! exact minimum's search ([`super::fewest`]), which asks about every end
//! up to its bound from every start it reaches.
//!
//! On a marker rig under linear or cubic recovery, a segment's frames are
//! each node's line between the anchors' positions plus, for cubic, the
//! two tangent offsets' Hermite terms. The offsets' least-squares sums
//! are polynomials of degree 6 in u = (t − a)/(b − a), so from one start
//! they come from running sums of (t − a)^k over each node's samples
//! (k ≤ 6) and of (t − a)^k·(o_t − x_a) (k ≤ 3), kept as the end moves
//! on: the fit costs one pass over the nodes per end, not one over the
//! segment's frames. A segment fails at its first frame past the
//! tolerance, and the frame that failed the last end from this start
//! (the witness) is tried first: most ends fail there, at the cost of one
//! frame. These approximate the fit the recovery makes (the sums in
//! another order, the offsets rounded to f32 as it rounds them), so an end
//! is turned down only where a frame is past the tolerance by more than
//! [`MARGIN_MM`]; an end that passes is checked again exactly
//! ([`crate::segment::segment_within_norm`]), so what is taken is exactly
//! within the tolerance. Elsewhere (slerp, a skeletal rig's tree) every
//! end is checked exactly.

use glam::DVec3;

use crate::cubic::{Normal, Tangents, at_into};
use crate::measure::FrameNorm;
use crate::motion::is_present;
use crate::pose::Poses;
use crate::recover::Recovery;
use crate::segment::{key, segment_within_norm};

use super::Bound;

/// An end is turned down by the approximate check only past the
/// tolerance by more than this (mm): a micron, far above the
/// approximation's error (rounding of sums of at most a few thousand
/// terms, an offset's f32 rounding going the other way).
pub(super) const MARGIN_MM: f64 = 1e-3;

/// [`Checker::ends`] looks at least this many frames past the farthest
/// end found.
const LOOK_AHEAD_MIN: usize = 4;

/// What every start shares.
pub(super) struct Checker<'a> {
    poses: &'a Poses,
    mode: Recovery,
    tolerance_mm: f64,
    norm: FrameNorm<'a>,
    /// Every frame's reconstructed positions, frame-major, on a marker
    /// rig under linear or cubic recovery (the fast path); else empty.
    rows: Vec<DVec3>,
    nodes: usize,
}

/// The running sums from one start.
pub(super) struct Start {
    a: usize,
    /// Frames a + 1 ..= `upto` are in the sums.
    upto: usize,
    /// Per node: Σ (t − a)^k over its samples, k = 0 … 6.
    powers: Vec<[f64; 7]>,
    /// Per node: Σ (t − a)^k (o_t − x_a), k = 0 … 3.
    moments: Vec<[DVec3; 4]>,
    witness: Option<usize>,
    tangents: Vec<Tangents>,
    scratch: Vec<DVec3>,
}

impl<'a> Checker<'a> {
    pub(super) fn new(poses: &'a Poses, mode: Recovery, bound: &Bound<'a>) -> Self {
        let (tolerance_mm, norm) = (
            bound.mm,
            FrameNorm {
                norm: bound.norm,
                weights: bound.weights,
            },
        );
        let fast = !poses.rig().local && matches!(mode, Recovery::Linear | Recovery::Cubic);
        Self {
            poses,
            mode,
            tolerance_mm,
            norm,
            rows: if fast {
                poses.reconstruct_all()
            } else {
                Vec::new()
            },
            nodes: poses.node_count(),
        }
    }

    fn row(&self, f: usize) -> &[DVec3] {
        &self.rows[f * self.nodes..(f + 1) * self.nodes]
    }

    pub(super) fn start(&self, a: usize) -> Start {
        Start {
            a,
            upto: a,
            powers: vec![[0.0; 7]; self.nodes],
            moments: vec![[DVec3::ZERO; 4]; self.nodes],
            witness: None,
            tangents: vec![[DVec3::ZERO; 2]; self.nodes],
            scratch: vec![DVec3::ZERO; self.nodes],
        }
    }

    /// Whether every frame strictly between `start`'s start and `b`
    /// recovers within the tolerance (the exact answer).
    pub(super) fn within(&self, start: &mut Start, b: usize) -> bool {
        self.screen(start, b) && (self.rows.is_empty() || self.exact(start, b))
    }

    /// [`Self::within`] on the fast path's approximation alone: `false`
    /// only where a frame is past the tolerance by more than
    /// [`MARGIN_MM`] (off the fast path, the exact answer).
    pub(super) fn screen(&self, start: &mut Start, b: usize) -> bool {
        let a = start.a;
        if b <= a + 1 {
            return true;
        }
        if self.rows.is_empty() {
            return self.exact(start, b);
        }
        self.sum_up_to(start, b - 1);
        if self.mode == Recovery::Cubic {
            self.fit(start, b);
        }
        let bar = self.tolerance_mm + MARGIN_MM;
        if let Some(w) = start.witness.filter(|&w| w < b)
            && self.error(start, b, w).is_some_and(|e| e > bar)
        {
            return false;
        }
        for t in a + 1..b {
            if self.error(start, b, t).is_some_and(|e| e > bar) {
                start.witness = Some(t);
                return false;
            }
        }
        true
    }

    /// The exact check of the segment from `start`'s start to `b`.
    pub(super) fn exact(&self, start: &mut Start, b: usize) -> bool {
        let (p, tol, norm) = (self.poses, self.tolerance_mm, self.norm);
        let (a, scratch) = (key(p, start.a), &mut start.scratch);
        segment_within_norm(p, &a, &key(p, b), self.mode, scratch, tol, norm)
    }

    /// The ends from `a` (at most `stop`) that pass [`Self::screen`], in
    /// order, looked for up to twice as far as the farthest found (at
    /// least [`LOOK_AHEAD_MIN`] frames on).
    pub(super) fn ends(&self, a: usize, stop: usize) -> Vec<usize> {
        let mut start = self.start(a);
        let mut out = Vec::new();
        let mut far = a + 1;
        let mut e = a + 1;
        while e <= stop && e <= far + (far - a).max(LOOK_AHEAD_MIN) {
            if self.screen(&mut start, e) {
                out.push(e);
                far = e;
            }
            e += 1;
        }
        out
    }

    /// Frame `t`'s error (mm, under the norm) on the segment from
    /// `start`'s start to `b`, with `start`'s tangents (linear: none).
    fn error(&self, start: &mut Start, b: usize, t: usize) -> Option<f64> {
        let u = (t - start.a) as f64 / (b - start.a) as f64;
        let (xa, xb) = (self.row(start.a), self.row(b));
        if self.mode == Recovery::Cubic {
            at_into(&mut start.scratch, xa, xb, &start.tangents, u);
        } else {
            for ((o, p), q) in start.scratch.iter_mut().zip(xa).zip(xb) {
                *o = p.lerp(*q, u);
            }
        }
        self.norm.error(self.poses, t, &start.scratch)
    }

    /// Puts frames up to `last` into `start`'s sums.
    fn sum_up_to(&self, start: &mut Start, last: usize) {
        let xa = &self.rows[start.a * self.nodes..(start.a + 1) * self.nodes];
        for t in start.upto + 1..=last {
            let k = (t - start.a) as f64;
            let ks = [1.0, k, k * k, k * k * k];
            let original = self.poses.original(t);
            for m in 0..self.nodes {
                let o = original[m];
                if !is_present(o) {
                    continue;
                }
                let p = &mut start.powers[m];
                let mut v = 1.0;
                for s in p.iter_mut() {
                    *s += v;
                    v *= k;
                }
                let r = o - xa[m];
                for (s, kk) in start.moments[m].iter_mut().zip(ks) {
                    *s += r * kk;
                }
            }
        }
        start.upto = start.upto.max(last);
    }

    /// `start`'s tangents for the end `b`, from its sums: with u = k/L,
    /// w₀ = u − 2u² + u³ and w₁ = u³ − u², the normal equations'
    /// Σw₀², Σw₀w₁, Σw₁² and Σwᵢ·(o − x_a − uΔ) are sums of powers of u.
    fn fit(&self, start: &mut Start, b: usize) {
        let inv = 1.0 / (b - start.a) as f64;
        let (xa, xb) = (self.row(start.a), self.row(b));
        for m in 0..self.nodes {
            let s = &start.powers[m];
            let mut u = [0.0; 7];
            let mut scale = 1.0;
            for (uk, sk) in u.iter_mut().zip(s) {
                *uk = sk * scale;
                scale *= inv;
            }
            let mo = &start.moments[m];
            let p = [
                mo[0],
                mo[1] * inv,
                mo[2] * inv * inv,
                mo[3] * inv * inv * inv,
            ];
            let s00 = u[2] - 4.0 * u[3] + 6.0 * u[4] - 4.0 * u[5] + u[6];
            let s01 = -(u[3] - 3.0 * u[4] + 3.0 * u[5] - u[6]);
            let s11 = u[4] - 2.0 * u[5] + u[6];
            let delta = xb[m] - xa[m];
            // Σ w·(o − x_a) − Δ·Σ u·w.
            let r0 = (p[1] - p[2] * 2.0 + p[3]) - delta * (u[2] - 2.0 * u[3] + u[4]);
            let r1 = (p[3] - p[2]) - delta * (u[4] - u[3]);
            let n = Normal::from_sums(s00, s01, s11, r0, r1, s[0] as u32);
            start.tangents[m] = n.solve();
        }
    }
}
