//! Exact segment costs ([`Evaluator`]): the total recovery error (mm) of
//! the frames strictly between two key frames, for every recovery.
//!
//! On positions (linear, and cubic on markers) the frames' samples and
//! anchors are laid out in blocks of markers ([`super::lanes`]): a frame's
//! error, and the cubic fit's sums, run a block's markers side by side.

use glam::DVec3;

use super::lanes::{Block, Columns, LANES, Mask, masked, sub};
use super::moments::Moments;
use crate::cubic::weights;
use crate::extract::baseline::segment_errors;
use crate::pose::Poses;
use crate::recover::Recovery;

/// Exact segment costs: linear recovery summed straight from every frame's
/// reconstructed positions and the file's samples, with only the chord
/// set up per segment; cubic on markers from the tangents' least-squares
/// fit (read off [`Moments`]) and one error pass; slerp, and cubic on a
/// skeletal rig, through the tree ([`segment_errors`]).
#[derive(Clone, Debug)]
pub(super) struct Evaluator {
    mode: Recovery,
    /// Cubic on a skeletal rig: the tree's curves, through the walk.
    tree: bool,
    /// Blocks of markers per frame.
    blocks: usize,
    /// On positions: every frame's anchor positions, reconstructed once
    /// (0 in the padding of the last block).
    anchor: Columns,
    /// On positions: the file's samples (0 where missing), and whether
    /// each is there.
    sample: Columns,
    present: Vec<Mask>,
    /// Per frame, how many samples it has.
    counts: Vec<u32>,
}

/// What a segment's cost is worked in, kept from one segment to the next.
#[derive(Debug, Default)]
pub(super) struct Scratch {
    points: Vec<DVec3>,
    /// Per block: the chord x_b − x_a, and the tangents' offsets.
    delta: Columns,
    out: Columns,
    into: Columns,
    /// The cubic fit's sums over the frames from `a + 1` up to (not
    /// including) `through`, for `moments_of = (a, through)`.
    moments: Moments,
    moments_of: Option<(usize, usize)>,
}

impl Evaluator {
    pub(super) fn new(poses: &Poses, mode: Recovery) -> Self {
        let frames = poses.frame_count();
        let markers = poses.node_count();
        let blocks = markers.div_ceil(LANES);
        let tree = mode == Recovery::Cubic && poses.rig().local;
        let mut eval = Self {
            mode,
            tree,
            blocks,
            anchor: Columns::default(),
            sample: Columns::default(),
            present: Vec::new(),
            counts: Vec::new(),
        };
        if mode.on_positions() && !tree {
            let width = blocks * LANES;
            eval.anchor = Columns::zeroed(frames * blocks);
            eval.sample = Columns::zeroed(frames * blocks);
            eval.present = vec![[0; LANES]; frames * blocks];
            eval.counts = vec![0; frames];
            let mut anchor = vec![DVec3::ZERO; markers];
            for f in 0..frames {
                poses.reconstruct_frame(f, &mut anchor);
                for (m, (o, x)) in poses.original(f).iter().zip(&anchor).enumerate() {
                    let at = f * width + m;
                    eval.anchor.set(at, *x);
                    if crate::motion::is_present(*o) {
                        eval.sample.set(at, *o);
                        eval.present[at / LANES][at % LANES] = u64::MAX;
                        eval.counts[f] += 1;
                    }
                }
            }
        }
        eval
    }

    /// The total error of the frames strictly between `a` and `b`.
    pub(super) fn cost(&self, poses: &Poses, a: usize, b: usize, scratch: &mut Scratch) -> f64 {
        if b <= a + 1 {
            return 0.0;
        }
        match self.mode {
            Recovery::Linear => {
                self.chord(a, b, scratch);
                self.error_pass::<false>(poses, a, b, scratch)
            }
            Recovery::Cubic if !self.tree => {
                self.chord(a, b, scratch);
                self.fit(a, b, scratch);
                self.error_pass::<true>(poses, a, b, scratch)
            }
            Recovery::Slerp | Recovery::Cubic => {
                let mut total = 0.0;
                segment_errors(poses, a, b, self.mode, &mut scratch.points, |_, e| {
                    total += e;
                });
                total
            }
        }
    }

    /// `s.delta` = x_b − x_a, per marker.
    fn chord(&self, a: usize, b: usize, s: &mut Scratch) {
        let (pa, pb) = (
            self.anchor.slices(self.row(a)),
            self.anchor.slices(self.row(b)),
        );
        let d = &mut s.delta;
        for ((out, p), q) in [&mut d.x, &mut d.y, &mut d.z].into_iter().zip(pa).zip(pb) {
            out.clear();
            out.extend(q.iter().zip(p).map(|(q, p)| sub(q, p)));
        }
    }

    /// The cubic segment's tangents, fitted to the samples inside from
    /// their [`Moments`] after `a` (summed once per anchor: the next `b`
    /// of a row adds only its new frames), into `s.out` and `s.into`.
    fn fit(&self, a: usize, b: usize, s: &mut Scratch) {
        self.moments_to(a, b, s);
        let inv = 1.0 / (b - a) as f64;
        if s.out.x.len() != self.blocks {
            // Every block's offsets are set below (the padding's to 0).
            s.out.reset(self.blocks);
            s.into.reset(self.blocks);
        }
        for k in 0..self.blocks {
            let delta = [&s.delta.x[k], &s.delta.y[k], &s.delta.z[k]];
            let [[ox, oy, oz], [ix, iy, iz]] = s.moments.tangents(k, delta, inv);
            (s.out.x[k], s.out.y[k], s.out.z[k]) = (ox, oy, oz);
            (s.into.x[k], s.into.y[k], s.into.z[k]) = (ix, iy, iz);
        }
    }

    /// Brings `s.moments` to the samples strictly between `a` and `b`:
    /// on from where they are when they are `a`'s up to an earlier frame,
    /// else summed again from `a`. Either way each sum is added in frame
    /// order, so a segment's moments do not depend on what came before.
    fn moments_to(&self, a: usize, b: usize, s: &mut Scratch) {
        let from = match s.moments_of {
            Some((anchor, through)) if anchor == a && through <= b => through,
            _ => {
                s.moments.reset(self.blocks);
                a + 1
            }
        };
        let x = self.anchor.slices(self.row(a));
        for t in from..b {
            let rt = self.row(t);
            let powers = Moments::powers((t - a) as f64);
            s.moments.add(
                &powers,
                &self.present[rt.clone()],
                self.sample.slices(rt),
                x,
            );
        }
        s.moments_of = Some((a, b));
    }

    /// Frame `f`'s blocks.
    fn row(&self, f: usize) -> std::ops::Range<usize> {
        f * self.blocks..(f + 1) * self.blocks
    }

    /// The error of every frame strictly between `a` and `b` against the
    /// line from x_a along `s.delta`, plus (`CUBIC`) the tangents'
    /// offsets in `s.out` and `s.into`: per frame, the mean distance of
    /// its samples, in mm.
    fn error_pass<const CUBIC: bool>(&self, poses: &Poses, a: usize, b: usize, s: &Scratch) -> f64 {
        let mm = poses.mm_per_unit();
        let inv = 1.0 / (b - a) as f64;
        let ra = self.row(a);
        let (ax, ay, az) = (
            &self.anchor.x[ra.clone()],
            &self.anchor.y[ra.clone()],
            &self.anchor.z[ra],
        );
        let n = self.blocks;
        let (ax, ay, az) = (&ax[..n], &ay[..n], &az[..n]);
        let (dx, dy, dz) = (&s.delta.x[..n], &s.delta.y[..n], &s.delta.z[..n]);
        // Linear recovery has no tangents.
        let pick = |v| lanes::<CUBIC>(v, n);
        let (ox, oy, oz) = (pick(&s.out.x), pick(&s.out.y), pick(&s.out.z));
        let (ix, iy, iz) = (pick(&s.into.x), pick(&s.into.y), pick(&s.into.z));
        let mut total = 0.0;
        for t in a + 1..b {
            let count = self.counts[t];
            if count == 0 {
                continue;
            }
            let u = (t - a) as f64 * inv;
            let (w0, w1) = weights(u);
            let rt = self.row(t);
            let (sx, sy, sz) = (
                &self.sample.x[rt.clone()],
                &self.sample.y[rt.clone()],
                &self.sample.z[rt.clone()],
            );
            let (sx, sy, sz) = (&sx[..n], &sy[..n], &sz[..n]);
            let present = &self.present[rt][..n];
            let mut sum = [0.0; LANES];
            for k in 0..n {
                // A block with no sample (markers out of view together).
                if present[k] == [0; LANES] {
                    continue;
                }
                for l in 0..LANES {
                    let (mut px, mut py, mut pz) = (
                        ax[k][l] + dx[k][l] * u,
                        ay[k][l] + dy[k][l] * u,
                        az[k][l] + dz[k][l] * u,
                    );
                    if CUBIC {
                        px = px + ox[k][l] * w0 + ix[k][l] * w1;
                        py = py + oy[k][l] * w0 + iy[k][l] * w1;
                        pz = pz + oz[k][l] * w0 + iz[k][l] * w1;
                    }
                    let (rx, ry, rz) = (sx[k][l] - px, sy[k][l] - py, sz[k][l] - pz);
                    let e = (rx * rx + ry * ry + rz * rz).sqrt();
                    sum[l] += masked(e, present[k][l]);
                }
            }
            let sum = sum.iter().sum::<f64>();
            total += sum / f64::from(count) * mm;
        }
        total
    }
}

/// The first `n` blocks of a cubic segment's offsets; none for linear.
fn lanes<const CUBIC: bool>(v: &[Block], n: usize) -> &[Block] {
    if CUBIC { &v[..n] } else { &[] }
}
