//! The error of a segment under a recovery, which every method measures:
//! the one walk over its frames (`walk_segment`), the cost of the frames
//! strictly between two anchors (summed, cut short past a bound), whether
//! they all recover within a tolerance, and, for linear recovery, every
//! frame's own pose reconstructed once, with the per-frame quantities the
//! bounded checks need (`Reconstructed`).

use glam::DVec3;

use crate::measure::{FrameNorm, Norm, frame_error_mm};
use crate::motion::is_present;
use crate::pose::{Poses, reconstruct};
use crate::recover::{Anchor, Recovery, Segment};

/// The one walk over a segment: each frame strictly between anchors `a`
/// and `b`, recovered under `mode`, and its error (mm) handed to
/// `each(frame, error)`, which says whether to go on (frames with no
/// marker are skipped). Every method that measures a segment as recovered
/// goes through here (the optimum's slerp costs, simplify, the refiner, the
/// window's plain check, its ceiling): the place a new recovery plugs in.
/// Whether it went to the end.
pub(crate) fn walk_segment(
    poses: &Poses,
    a: &Anchor,
    b: &Anchor,
    mode: Recovery,
    scratch: &mut Vec<DVec3>,
    each: impl FnMut(usize, f64) -> bool,
) -> bool {
    walk_segment_norm(
        poses,
        a,
        b,
        mode,
        scratch,
        FrameNorm::plain(Norm::Mean),
        each,
    )
}

/// [`walk_segment`] with each frame's error under `norm`.
pub(crate) fn walk_segment_norm(
    poses: &Poses,
    a: &Anchor,
    b: &Anchor,
    mode: Recovery,
    scratch: &mut Vec<DVec3>,
    norm: FrameNorm<'_>,
    mut each: impl FnMut(usize, f64) -> bool,
) -> bool {
    if b.frame <= a.frame + 1 {
        return true;
    }
    let mut seg = if mode == Recovery::Cubic {
        fitted(poses, a, b)
    } else {
        Segment::new(poses.rig(), a, b, mode)
    };
    scratch.resize(poses.node_count(), DVec3::ZERO);
    for t in a.frame + 1..b.frame {
        seg.frame_into(t, scratch);
        if let Some(e) = norm.error(poses, t, scratch)
            && !each(t, e)
        {
            return false;
        }
    }
    true
}

/// The cubic segment between two anchors, its tangents fitted to the
/// source's frames between them.
fn fitted<'a>(poses: &'a Poses, a: &'a Anchor, b: &'a Anchor) -> Segment<'a> {
    let fitted = crate::cubic::fit(poses, &[a.view(), b.view()]);
    let (points, turns) = fitted.segment(0, poses.node_count(), poses.rig().local);
    Segment::cubic(poses.rig(), a.view(), b.view(), points, turns)
}

/// Total error (mm, summed over frames) of the frames strictly between two
/// anchors; stops and returns +∞ once past `bound`.
pub(crate) fn segment_cost(
    poses: &Poses,
    a: &Anchor,
    b: &Anchor,
    mode: Recovery,
    scratch: &mut Vec<DVec3>,
    bound: f64,
) -> f64 {
    let mut total = 0.0;
    let complete = walk_segment(poses, a, b, mode, scratch, |_, e| {
        total += e;
        total <= bound
    });
    if complete { total } else { f64::INFINITY }
}

/// Whether every frame strictly between key frames `a` and `b` recovers
/// within `tolerance_mm` (each frame's mean error).
pub(crate) fn segment_within(
    poses: &Poses,
    a: &Anchor,
    b: &Anchor,
    mode: Recovery,
    scratch: &mut Vec<DVec3>,
    tolerance_mm: f64,
) -> bool {
    segment_within_norm(
        poses,
        a,
        b,
        mode,
        scratch,
        tolerance_mm,
        FrameNorm::plain(Norm::Mean),
    )
}

/// [`segment_within`] with each frame's error under `norm`.
pub(crate) fn segment_within_norm(
    poses: &Poses,
    a: &Anchor,
    b: &Anchor,
    mode: Recovery,
    scratch: &mut Vec<DVec3>,
    tolerance_mm: f64,
    norm: FrameNorm<'_>,
) -> bool {
    // A frame fails only where its error is above the tolerance (a NaN
    // error does not fail it).
    walk_segment_norm(poses, a, b, mode, scratch, norm, |_, e| {
        e.partial_cmp(&tolerance_mm) != Some(std::cmp::Ordering::Greater)
    })
}

pub(crate) fn key(poses: &Poses, frame: usize) -> Anchor {
    Anchor {
        frame,
        pose: poses.pose(frame),
    }
}

/// What the window's bounded checks need, made once for every run of a
/// tolerance search: each frame's marker count, the margin, and under
/// linear recovery, which interpolates positions, every frame's own
/// positions reconstructed ([`LinearWindow`]; [`SlerpWindow`] for slerp).
///
/// The bound: between key frame a and end e, frame t recovers node m at
/// x_a + (t − a)·v_e with v_e = (x_e − x_a)/(e − a), the segment's mean
/// velocity. Moving the end from e0 to e moves it by (t − a)·|v_e − v_e0|,
/// and a frame's error (the mean distance to the file's markers it has)
/// by at most the sum of those over the nodes divided by how many markers
/// the frame has. The sum over nodes of |v_e − v_e0| is at most the
/// "drift", the sum over each move of the end of Σ_m |v_{e+1} − v_e|. So
/// a frame is at most its last measure plus (t − a)·(drift since)/count;
/// where that, with a margin far above rounding, stays within the
/// tolerance, the frame is not measured. A frame that was the end before
/// counts as measured there, at its own pose's error: an end recovers as
/// itself. The answer is the exhaustive check's, whose every measured
/// frame is measured the same way. On 10 478 frames at 5 % the window's
/// tolerance search (164 runs) took 8.8 s measuring every frame at every
/// end, 1.1 s so, and 0.64 s with the ends counted as measured
/// (`docs/benchmarks.md`).
pub(crate) struct Reconstructed {
    /// Linear recovery: every frame's reconstructed positions, frame-major
    /// (empty for slerp).
    pub(crate) positions: Vec<DVec3>,
    pub(crate) nodes: usize,
    /// Per frame, how many of the file's markers it has.
    pub(crate) present: Vec<f64>,
    /// Per frame, the error (mm) of its own pose, reconstructed: a
    /// segment's end recovers as that, so when the end moves on it is the
    /// frame's last measure (−∞ with no marker).
    pub(crate) own_mm: Vec<f64>,
    /// A margin on every bound (mm): 1e-9 of the largest marker coordinate,
    /// plus the largest root coordinate and the bones' summed longest
    /// lengths (which no reconstructed coordinate passes).
    pub(crate) margin_mm: f64,
}

impl std::fmt::Debug for Reconstructed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Reconstructed")
            .field("positions", &self.positions.len())
            .field("nodes", &self.nodes)
            .field("margin_mm", &self.margin_mm)
            .finish()
    }
}

impl Reconstructed {
    pub(crate) fn new(poses: &Poses, mode: Recovery) -> Self {
        let frames = poses.frame_count();
        let largest = |points: &mut dyn Iterator<Item = &DVec3>| {
            points
                .filter(|p| p.is_finite())
                .fold(0.0f64, |m, p| m.max(p.abs().max_element()))
        };
        let markers = largest(&mut (0..frames).flat_map(|f| poses.original(f)));
        let roots = largest(&mut poses.root_path().iter());
        let reach: f64 = (0..poses.node_count())
            .map(|i| {
                (0..frames)
                    .map(|f| poses.lengths(f)[i].abs())
                    .filter(|l| l.is_finite())
                    .fold(0.0, f64::max)
            })
            .sum();
        let present = (0..frames)
            .map(|f| poses.original(f).iter().filter(|p| is_present(**p)).count() as f64)
            .collect();
        let nodes = poses.node_count();
        let positions = match mode {
            Recovery::Linear => poses.reconstruct_all(),
            Recovery::Slerp | Recovery::Cubic => Vec::new(),
        };
        let mut row = vec![DVec3::ZERO; nodes];
        let own_mm = (0..frames)
            .map(|f| {
                let x = if positions.is_empty() {
                    let (root, q, l) = (poses.root_path()[f], poses.rotations(f), poses.lengths(f));
                    reconstruct(poses.rig(), root, q, l, &mut row);
                    &row[..]
                } else {
                    &positions[f * nodes..(f + 1) * nodes]
                };
                frame_error_mm(poses, f, x).unwrap_or(f64::NEG_INFINITY)
            })
            .collect();
        Self {
            positions,
            nodes,
            present,
            own_mm,
            margin_mm: 1e-9 * (1.0 + markers + roots + reach) * poses.mm_per_unit(),
        }
    }

    pub(crate) fn row(&self, f: usize) -> &[DVec3] {
        &self.positions[f * self.nodes..(f + 1) * self.nodes]
    }
}

/// Sets each of `velocity` to the next of `new` and returns Σ|new − old|,
/// the step of a drift (+∞ where not finite: no bound from there on).
pub(crate) fn velocity_step(velocity: &mut [DVec3], new: impl Iterator<Item = DVec3>) -> f64 {
    let mut moved = 0.0;
    for (old, new) in velocity.iter_mut().zip(new) {
        moved += old.distance(new);
        *old = new;
    }
    if moved.is_finite() {
        moved
    } else {
        f64::INFINITY
    }
}

/// `out` = the lerp from `xa` to `xb` at `u`, node by node (linear
/// recovery between two anchors' positions, as [`Segment`] gives it).
pub(crate) fn lerp_into(out: &mut [DVec3], xa: &[DVec3], xb: &[DVec3], u: f64) {
    for ((o, p), q) in out.iter_mut().zip(xa).zip(xb) {
        *o = p.lerp(*q, u);
    }
}
