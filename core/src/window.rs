//! Beyond the thesis (its §10.4 and ch. 11 ask for it): a single-pass
//! selection driven by the recovery error itself.
//!
//! [`window`] is the "opening window" of polyline simplification, on the
//! recovery. From the last key frame a, the segment grows frame by frame
//! while every frame inside recovers within a tolerance; when frame b
//! breaks it, b − 1 becomes a key frame. One pass, online: it holds only
//! the open segment, so it can run while a capture streams, as the
//! thesis' clusterings can.
//!
//! It does not measure everything it could: it measures a frame again only
//! where a bound says it may have passed the tolerance (`LinearWindow`,
//! `SlerpWindow`), and gives what measuring everything gives, to the bit
//! (`window_exhaustive` and its tests).

use glam::DVec3;

use crate::extract::Selection;
use crate::measure::frame_error_mm;
use crate::pose::Poses;
use crate::quat;
use crate::recover::{Anchor, AnchorRef, Recovery, Segment};
use crate::segment::{Reconstructed, key, lerp_into, segment_within, velocity_step, walk_segment};

/// The opening window at a tolerance (mm, per frame): key frames where a
/// segment could grow no further.
#[must_use]
pub fn window(poses: &Poses, mode: Recovery, tolerance_mm: f64) -> Selection {
    window_capped(poses, mode, tolerance_mm, usize::MAX, usize::MAX, None)
        .unwrap_or_else(|_| unreachable!("no cap"))
}

/// [`window`] measuring every frame of the segment at every end, with none
/// of the bounds: what the bounds must not change, for the tests.
#[cfg(any(test, feature = "testing"))]
#[must_use]
pub fn window_exhaustive(poses: &Poses, mode: Recovery, tolerance_mm: f64) -> Selection {
    let frames = Reconstructed::new(poses, mode);
    let check = match mode {
        Recovery::Linear => {
            let mut linear = LinearWindow::new(&frames);
            linear.bounded = false;
            Check::Linear(linear)
        }
        Recovery::Slerp | Recovery::Cubic => Check::Plain,
    };
    window_with(poses, mode, tolerance_mm, usize::MAX, usize::MAX, check)
        .unwrap_or_else(|_| unreachable!("no cap"))
}

/// How the window checks a segment.
enum Check<'a> {
    Linear(LinearWindow<'a>),
    Slerp(Box<SlerpWindow<'a>>),
    /// Every frame measured at every end, through a [`Segment`]: the
    /// oracle's way, and cubic recovery's.
    Plain,
}

/// [`window`] with segments at most `longest` frames (a stream's buffer:
/// a key frame is forced there), or, once more than `cap` key frames are
/// placed, an estimate of the count it was heading for.
pub(crate) fn window_capped(
    poses: &Poses,
    mode: Recovery,
    tolerance_mm: f64,
    cap: usize,
    longest: usize,
    reconstructed: Option<&Reconstructed>,
) -> Result<Selection, usize> {
    let own = reconstructed
        .is_none()
        .then(|| Reconstructed::new(poses, mode));
    let Some(frames) = reconstructed.or(own.as_ref()) else {
        unreachable!("made above")
    };
    let check = match mode {
        Recovery::Linear => Check::Linear(LinearWindow::new(frames)),
        Recovery::Slerp => Check::Slerp(Box::new(SlerpWindow::new(frames))),
        // A cubic segment's tangents change with its end: each end fits
        // and measures the segment again.
        Recovery::Cubic => Check::Plain,
    };
    window_with(poses, mode, tolerance_mm, cap, longest, check)
}

/// [`window_capped`] with its check given.
fn window_with(
    poses: &Poses,
    mode: Recovery,
    tolerance_mm: f64,
    cap: usize,
    longest: usize,
    mut check: Check<'_>,
) -> Result<Selection, usize> {
    let longest = longest.max(2);
    let frames = poses.frame_count();
    if frames <= 2 {
        return Ok(Selection::from_keyframes(
            frames,
            &(0..frames).collect::<Vec<_>>(),
        ));
    }
    let mut keys = vec![0];
    let mut a = key(poses, 0);
    let mut b = 2;
    let mut scratch = Vec::new();
    // Each check bounded from the last (`LinearWindow`, `SlerpWindow`).
    let mut within = |a: &Anchor, b: usize, scratch: &mut Vec<DVec3>| match &mut check {
        Check::Linear(linear) => linear.within(poses, a.frame, b, tolerance_mm),
        Check::Slerp(slerp) => slerp.within(poses, a, b, tolerance_mm),
        Check::Plain => segment_within(poses, a, &key(poses, b), mode, scratch, tolerance_mm),
    };
    while b < frames {
        if b - a.frame <= longest && within(&a, b, &mut scratch) {
            b += 1;
            continue;
        }
        keys.push(b - 1);
        // With the last frame still to come.
        if keys.len() + 1 > cap {
            let pace = (keys.len() + 1) as f64 / b as f64;
            return Err(((pace * frames as f64) as usize).max(cap + 1));
        }
        a = key(poses, b - 1);
        b += 1;
    }
    keys.push(frames - 1);
    Ok(Selection::from_keyframes(frames, &keys))
}

/// What the window's two bounded checks share: the open segment, and per
/// frame inside it its last measure and the drift then. A check adds each
/// move of the end's drift (file units per frame of t − a, summed over the
/// nodes); a frame whose last measure plus (t − a)·(drift since)/(its
/// marker count), and the margin, stays within the tolerance is passed.
#[derive(Default)]
struct Remeasure {
    /// The segment: its start, and the end last checked (none: `MAX`).
    start: usize,
    end: usize,
    drift: f64,
    /// Per interior frame t (at t − start − 1): its error when last
    /// measured (mm; −∞ with no marker) and the drift then.
    last: Vec<(f64, f64)>,
}

impl Remeasure {
    fn new() -> Self {
        Self {
            start: usize::MAX,
            end: usize::MAX,
            ..Self::default()
        }
    }

    /// Whether checking `a`..`b` grows the segment checked last by one.
    fn grows(&self, a: usize, b: usize) -> bool {
        self.start == a && self.end.wrapping_add(1) == b
    }

    /// The end moved by one, with this step's drift (not finite: every
    /// frame is measured from here on). The end it left becomes an interior
    /// frame, last measured there: an end recovers as its own pose, whose
    /// error is `own_mm` (within rounding, which the margin covers).
    fn step(&mut self, drift: f64, own_mm: &[f64]) {
        if self.last.len() + 1 == self.end - self.start {
            self.last.push((own_mm[self.end], self.drift));
        }
        self.drift += if drift.is_finite() {
            drift
        } else {
            f64::INFINITY
        };
    }

    /// A new segment from `a`.
    fn restart(&mut self, a: usize) {
        self.start = a;
        self.drift = 0.0;
        self.last.clear();
    }

    /// Whether every frame strictly between `a` and `b` is within the
    /// tolerance: those the bound leaves there passed (unless not
    /// `bounded`), the others measured by `measure`, in frame order, up to
    /// the first past it.
    #[expect(clippy::too_many_arguments, reason = "one loop, two callers")]
    fn within(
        &mut self,
        (a, b): (usize, usize),
        tolerance_mm: f64,
        margin_mm: f64,
        mm_per_unit: f64,
        present: &[f64],
        bounded: bool,
        mut measure: impl FnMut(usize) -> Option<f64>,
    ) -> bool {
        self.end = b;
        let limit = tolerance_mm - margin_mm;
        for (t, count) in present.iter().enumerate().take(b).skip(a + 1) {
            let i = t - a - 1;
            if let Some(&(error, then)) = self.last.get(i).filter(|_| bounded) {
                // NaN (an infinite drift) measures again.
                let moved = (t - a) as f64 * (self.drift - then) * mm_per_unit / count;
                if error + moved <= limit {
                    continue;
                }
            }
            let error = measure(t);
            let measured = (error.unwrap_or(f64::NEG_INFINITY), self.drift);
            match self.last.get_mut(i) {
                Some(slot) => *slot = measured,
                None => self.last.push(measured),
            }
            if error.is_some_and(|e| e > tolerance_mm) {
                // The segment ends here: the next check starts afresh.
                self.start = usize::MAX;
                return false;
            }
        }
        true
    }
}

/// One run's state of the window's check under linear recovery (see
/// [`Reconstructed`]).
struct LinearWindow<'a> {
    frames: &'a Reconstructed,
    /// Its drift is Σ_m |v_{e+1} − v_e| over the moves of the end.
    state: Remeasure,
    /// Per node, the mean velocity (x_end − x_start)/(end − start).
    velocity: Vec<DVec3>,
    scratch: Vec<DVec3>,
    /// Whether frames the bound leaves within the tolerance are passed
    /// (false: every frame is measured, for the tests).
    bounded: bool,
}

impl<'a> LinearWindow<'a> {
    fn new(frames: &'a Reconstructed) -> Self {
        Self {
            frames,
            state: Remeasure::new(),
            velocity: Vec::new(),
            scratch: Vec::new(),
            bounded: true,
        }
    }

    /// Whether every frame strictly between `a` and `b` recovers within
    /// the tolerance, interpolating the two frames' positions.
    fn within(&mut self, poses: &Poses, a: usize, b: usize, tolerance_mm: f64) -> bool {
        // The segment's mean velocity from a to b, per node; the drift of a
        // segment grown by one frame.
        let rows = self.frames;
        let (xa, xb) = (rows.row(a), rows.row(b));
        let per_frame = 1.0 / (b - a) as f64;
        let velocity = xa.iter().zip(xb).map(|(pa, pb)| (*pb - *pa) * per_frame);
        if self.state.grows(a, b) {
            self.state
                .step(velocity_step(&mut self.velocity, velocity), &rows.own_mm);
        } else {
            self.state.restart(a);
            self.velocity.clear();
            self.velocity.extend(velocity);
        }
        let span = (b - a) as f64;
        let scratch = &mut self.scratch;
        scratch.resize(rows.nodes, DVec3::ZERO);
        self.state.within(
            (a, b),
            tolerance_mm,
            rows.margin_mm,
            poses.mm_per_unit(),
            &rows.present,
            self.bounded,
            |t| {
                lerp_into(scratch, xa, xb, (t - a) as f64 / span);
                frame_error_mm(poses, t, scratch)
            },
        )
    }
}

/// The window's check under slerp recovery: a frame is measured again
/// only when a bound says it may have passed the tolerance, as in
/// [`LinearWindow`], with a bound carried down the tree.
///
/// Between key frame a and end e, frame t recovers each rotation as
/// slerp(q_a, q_e, (t − a)/(e − a)) = q_a·exp((t − a)·Ω_e), with
/// Ω_e = log(q_a⁻¹ q_e)/(e − a) on the short arc, each length as
/// l_a + (t − a)·λ_e and the root as r_a + (t − a)·ρ_e. The exponential
/// map of the unit 3-sphere moves points by no more than its argument
/// (the sphere's curvature is positive), so from one end to the next a
/// rotation turns by at most 2·(t − a)·|ΔΩ|, and turns a direction by no
/// more. Down the tree a node moves by at most its parent's move plus
/// |Δλ| and its length (the longer at either end) times the turn of the
/// rotation that carries its bone: its own swing (marker rigs), or its
/// parent's world rotation, whose turn is at most the sum of the turns
/// above it (skeletal rigs). Summed over the nodes, that is the step's
/// drift, times t − a; the margin, the measures and their order are
/// [`LinearWindow`]'s. A measured frame goes through a [`Segment`] as
/// before (built when the first is needed), so it has the same bits. A
/// step from or to an end with a bone half a turn (within 1e-6 in the
/// quaternions' dot product) from its anchor's is not bounded: there the
/// slerp's arc and the Ω taken here might differ by rounding.
struct SlerpWindow<'a> {
    /// The marker counts and the margin (no positions).
    frames: &'a Reconstructed,
    /// Its drift is the sum over the nodes of their moves' bounds.
    state: Remeasure,
    /// Per node at the current end: Ω and λ; the root's ρ.
    omega: Vec<DVec3>,
    rate: Vec<f64>,
    root_rate: DVec3,
    /// Whether a bone at the current end is half a turn from its anchor's.
    half_turn: bool,
    /// Per node, for the tree pass: |Δλ| then its move; 2|ΔΩ| then (for
    /// skeletal rigs) the turn of its world rotation; its longer length.
    moved: Vec<f64>,
    turned: Vec<f64>,
    longer: Vec<f64>,
    scratch: Vec<DVec3>,
}

impl<'a> SlerpWindow<'a> {
    fn new(frames: &'a Reconstructed) -> Self {
        Self {
            frames,
            state: Remeasure::new(),
            omega: Vec::new(),
            rate: Vec::new(),
            root_rate: DVec3::ZERO,
            half_turn: false,
            moved: Vec::new(),
            turned: Vec::new(),
            longer: Vec::new(),
            scratch: Vec::new(),
        }
    }

    /// Whether every frame strictly between `a` and `b` recovers within
    /// the tolerance under slerp.
    fn within(&mut self, poses: &Poses, a: &Anchor, b: usize, tolerance_mm: f64) -> bool {
        let start = a.frame;
        let per_frame = 1.0 / (b - start) as f64;
        let (qa, qb) = (&a.pose.rotations, poses.rotations(b));
        let (la, lb) = (&a.pose.lengths, poses.lengths(b));
        let omega = qa
            .iter()
            .zip(qb)
            .map(|(qa, qb)| quat::log(qa.conjugate() * *qb) * per_frame);
        let rate = la.iter().zip(lb).map(|(la, lb)| (lb - la) * per_frame);
        let root_rate = (poses.root_path()[b] - a.pose.root) * per_frame;
        // A bone half a turn from its anchor's: which arc the slerp takes
        // and which Ω is taken here could differ by rounding, so a step
        // from or to such an end is not bounded.
        let half_turn = qa.iter().zip(qb).any(|(qa, qb)| qa.dot(*qb).abs() < 1e-6);
        let unbounded = std::mem::replace(&mut self.half_turn, half_turn) || half_turn;
        if self.state.grows(start, b) {
            let rig = poses.rig();
            let n = rig.node_count();
            self.moved.resize(n, 0.0);
            self.turned.resize(n, 0.0);
            self.longer.resize(n, 0.0);
            for (i, (o, r)) in omega.zip(rate).enumerate() {
                self.turned[i] = 2.0 * o.distance(self.omega[i]);
                self.moved[i] = (r - self.rate[i]).abs();
                self.longer[i] = la[i].abs().max(lb[i].abs());
                self.omega[i] = o;
                self.rate[i] = r;
            }
            let root_step = root_rate.distance(self.root_rate);
            self.root_rate = root_rate;
            let mut step = 0.0;
            for &node in rig.skeleton.order() {
                let own_turn = self.turned[node];
                let (moved, turned) = match rig.skeleton.parent(node) {
                    None => (root_step, own_turn),
                    Some(p) => {
                        let carried = if rig.local { self.turned[p] } else { own_turn };
                        let bone = self.moved[node] + self.longer[node] * carried;
                        (
                            self.moved[p] + rig.reference[node].length() * bone,
                            self.turned[p] + own_turn,
                        )
                    }
                };
                self.moved[node] = moved;
                self.turned[node] = turned;
                step += moved;
            }
            self.state.step(
                if unbounded { f64::INFINITY } else { step },
                &self.frames.own_mm,
            );
        } else {
            self.state.restart(start);
            self.omega.clear();
            self.omega.extend(omega);
            self.rate.clear();
            self.rate.extend(rate);
            self.root_rate = root_rate;
        }
        let scratch = &mut self.scratch;
        scratch.resize(poses.node_count(), DVec3::ZERO);
        // The end borrowed from the poses: most ends measure no frame, so
        // none is copied, and the segment is built at the first measured.
        let end = AnchorRef {
            frame: b,
            root: poses.root_path()[b],
            rotations: qb,
            lengths: lb,
        };
        let mut segment: Option<Segment<'_>> = None;
        self.state.within(
            (start, b),
            tolerance_mm,
            self.frames.margin_mm,
            poses.mm_per_unit(),
            &self.frames.present,
            true,
            |t| {
                segment
                    .get_or_insert_with(|| {
                        Segment::between(poses.rig(), a.view(), end, Recovery::Slerp)
                    })
                    .frame_into(t, scratch);
                frame_error_mm(poses, t, scratch)
            },
        )
    }
}

/// The largest per-frame error of recovering the whole motion from its
/// first and last frames: at this tolerance the window keeps two key
/// frames.
#[must_use]
pub fn window_ceiling_mm(poses: &Poses, mode: Recovery) -> f64 {
    let frames = poses.frame_count();
    if frames <= 2 {
        return 1.0;
    }
    let (a, b) = (key(poses, 0), key(poses, frames - 1));
    let mut worst: f64 = 0.0;
    walk_segment(poses, &a, &b, mode, &mut Vec::new(), |_, e| {
        worst = worst.max(e);
        true
    });
    worst.max(1e-6) * 1.001
}
