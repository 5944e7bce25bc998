//! Beyond the thesis (its §10.4 and ch. 11 ask for it): a single-pass
//! selection driven by the recovery error itself, and a refinement that
//! moves chosen key frames while the error falls.
//!
//! - [`window`]: the "opening window" of polyline simplification, on the
//!   recovery. From the last key frame a, the segment grows frame by frame
//!   while every frame inside recovers within a tolerance; when frame b
//!   breaks it, b − 1 becomes a key frame. One pass, online: it holds only
//!   the open segment, so it can run while a capture streams, as the
//!   thesis' clusterings can.
//! - [`refine`]: coordinate descent on the total recovery error. Each key
//!   frame in turn moves to the frame between its neighbouring anchors
//!   that makes the two segments around it cheapest; passes repeat until
//!   none moves. The count never changes; the error never rises. It only
//!   looks at a key frame's two segments, so a streaming version would lag
//!   by two segments.
//!
//! Neither measures everything it could: the window measures a frame
//! again only where a bound says it may have passed the tolerance
//! (`LinearWindow`, `SlerpWindow`), and the linear refinement passes a
//! candidate whose cost a floor puts at or past the bar
//! (`LinearAnchors::best`). Both give what measuring everything gives,
//! to the bit (`window_exhaustive`, `refine_exhaustive` and their tests).

use glam::DVec3;

use crate::extract::{FrameKind, Selection};
use crate::measure::frame_error_mm;
use crate::motion::is_present;
use crate::pose::{Poses, reconstruct};
use crate::quat;
use crate::recover::{Anchor, AnchorRef, Recovery, Segment};

/// The most passes [`refine`] makes (each pass moves every key frame at
/// most once; on the fixtures it settles in 2–6).
pub const MAX_PASSES: usize = 12;

/// Total error (mm, summed over frames) of the frames strictly between two
/// anchors; stops and returns +∞ once past `bound`.
fn segment_cost(
    poses: &Poses,
    a: &Anchor,
    b: &Anchor,
    mode: Recovery,
    scratch: &mut Vec<DVec3>,
    bound: f64,
) -> f64 {
    if b.frame <= a.frame + 1 {
        return 0.0;
    }
    let mut seg = Segment::new(poses.rig(), a, b, mode);
    scratch.resize(poses.node_count(), DVec3::ZERO);
    let mut total = 0.0;
    for t in a.frame + 1..b.frame {
        seg.frame_into(t, scratch);
        if let Some(e) = frame_error_mm(poses, t, scratch) {
            total += e;
            if total > bound {
                return f64::INFINITY;
            }
        }
    }
    total
}

/// Whether every frame strictly between key frames `a` and `b` recovers
/// within `tolerance_mm`.
fn segment_within(
    poses: &Poses,
    a: &Anchor,
    b: &Anchor,
    mode: Recovery,
    scratch: &mut Vec<DVec3>,
    tolerance_mm: f64,
) -> bool {
    let mut seg = Segment::new(poses.rig(), a, b, mode);
    scratch.resize(poses.node_count(), DVec3::ZERO);
    for t in a.frame + 1..b.frame {
        seg.frame_into(t, scratch);
        if frame_error_mm(poses, t, scratch).is_some_and(|e| e > tolerance_mm) {
            return false;
        }
    }
    true
}

fn key(poses: &Poses, frame: usize) -> Anchor {
    Anchor {
        frame,
        pose: poses.pose(frame),
    }
}

/// The opening window at a tolerance (mm, per frame): key frames where a
/// segment could grow no further.
#[must_use]
pub fn window(poses: &Poses, mode: Recovery, tolerance_mm: f64) -> Selection {
    window_capped(poses, mode, tolerance_mm, usize::MAX, usize::MAX, None)
        .unwrap_or_else(|_| unreachable!("no cap"))
}

/// [`window`] measuring every frame of the segment at every end, with none
/// of the bounds: what the bounds must not change, for the tests.
#[doc(hidden)]
#[must_use]
pub fn window_exhaustive(poses: &Poses, mode: Recovery, tolerance_mm: f64) -> Selection {
    let frames = Reconstructed::new(poses, mode);
    let check = match mode {
        Recovery::Linear => {
            let mut linear = LinearWindow::new(&frames);
            linear.bounded = false;
            Check::Linear(linear)
        }
        Recovery::Slerp => Check::Plain,
    };
    window_with(poses, mode, tolerance_mm, usize::MAX, usize::MAX, check)
        .unwrap_or_else(|_| unreachable!("no cap"))
}

/// How the window checks a segment.
enum Check<'a> {
    Linear(LinearWindow<'a>),
    Slerp(Box<SlerpWindow<'a>>),
    /// Every frame measured at every end, through a [`Segment`].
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
    positions: Vec<DVec3>,
    nodes: usize,
    /// Per frame, how many of the file's markers it has.
    present: Vec<f64>,
    /// Per frame, the error (mm) of its own pose, reconstructed: a
    /// segment's end recovers as that, so when the end moves on it is the
    /// frame's last measure (−∞ with no marker).
    own_mm: Vec<f64>,
    /// A margin on every bound (mm): 1e-9 of the largest marker coordinate,
    /// plus the largest root coordinate and the bones' summed longest
    /// lengths (which no reconstructed coordinate passes).
    margin_mm: f64,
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
            Recovery::Slerp => Vec::new(),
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

    fn row(&self, f: usize) -> &[DVec3] {
        &self.positions[f * self.nodes..(f + 1) * self.nodes]
    }
}

/// Sets each of `velocity` to the next of `new` and returns Σ|new − old|,
/// the step of a drift (+∞ where not finite: no bound from there on).
fn velocity_step(velocity: &mut [DVec3], new: impl Iterator<Item = DVec3>) -> f64 {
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
fn lerp_into(out: &mut [DVec3], xa: &[DVec3], xb: &[DVec3], u: f64) {
    for ((o, p), q) in out.iter_mut().zip(xa).zip(xb) {
        *o = p.lerp(*q, u);
    }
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
    let mut seg = Segment::new(poses.rig(), &a, &b, mode);
    let mut scratch = vec![DVec3::ZERO; poses.node_count()];
    let mut worst: f64 = 0.0;
    for t in 1..frames - 1 {
        seg.frame_into(t, &mut scratch);
        if let Some(e) = frame_error_mm(poses, t, &scratch) {
            worst = worst.max(e);
        }
    }
    worst.max(1e-6) * 1.001
}

/// Moves key frames (never frame 0 or the last, never a reference frame)
/// while the total recovery error falls. Reference frames stay anchors
/// with their cluster's pose.
#[must_use]
pub fn refine(poses: &Poses, mode: Recovery, selection: &Selection) -> Selection {
    let mut r = Refiner::new(poses, mode, selection);
    while !r.step(poses, usize::MAX) {}
    r.finish()
}

/// [`refine`] measuring every candidate's segments as the slerp path does
/// (a segment set up afresh for each, every frame measured up to the
/// bar), with none of linear recovery's shortcuts: what they must not
/// change, for the tests.
#[doc(hidden)]
#[must_use]
pub fn refine_exhaustive(poses: &Poses, mode: Recovery, selection: &Selection) -> Selection {
    let mut r = Refiner::new(poses, mode, selection);
    r.linear = None;
    while !r.step(poses, usize::MAX) {}
    r.finish()
}

/// [`refine`] a few key frames at a time (pass the same poses each time),
/// so that a UI can spread it over frames with a progress bar.
#[derive(Clone, Debug)]
pub struct Refiner {
    mode: Recovery,
    anchors: Vec<Anchor>,
    movable: Vec<bool>,
    /// Cost of the segment after each anchor, kept current.
    after: Vec<f64>,
    kinds: Vec<FrameKind>,
    centres: Vec<crate::extract::Centre>,
    pass: usize,
    /// The next anchor to try in this pass.
    next: usize,
    moved: bool,
    done: bool,
    /// Linear recovery: positions reconstructed once (see [`LinearAnchors`]).
    linear: Option<LinearAnchors>,
}

/// Under linear recovery a segment's cost interpolates its two anchors'
/// positions, and [`segment_cost`] reconstructed both for every candidate
/// frame a key frame was tried at. Here every frame's own positions (a key
/// frame's, and every candidate's) are reconstructed once, and a reference
/// frame's (its centre's pose at its root) once per refinement: the same
/// positions, interpolated and measured the same way, to the bit.
#[derive(Clone, Debug)]
struct LinearAnchors {
    frames: std::sync::Arc<Reconstructed>,
    /// Per anchor, its positions where they are not its frame's own (a
    /// reference frame's); those anchors never move.
    reference: Vec<Option<Vec<DVec3>>>,
}

impl LinearAnchors {
    fn new(poses: &Poses, anchors: &[Anchor], kinds: &[FrameKind]) -> Self {
        let reference = anchors
            .iter()
            .map(|a| {
                (!matches!(kinds[a.frame], FrameKind::Key { .. })).then(|| {
                    let mut x = vec![DVec3::ZERO; poses.node_count()];
                    poses.reconstruct_into(&a.pose, &mut x);
                    x
                })
            })
            .collect();
        Self {
            frames: std::sync::Arc::new(Reconstructed::new(poses, Recovery::Linear)),
            reference,
        }
    }

    /// Anchor `i`'s positions, at frame `frame`.
    fn anchor(&self, i: usize, frame: usize) -> &[DVec3] {
        self.reference[i]
            .as_deref()
            .unwrap_or_else(|| self.frames.row(frame))
    }

    /// [`segment_cost`] between positions `xa` at frame `a` and `xb` at
    /// frame `b`, with no bound (every frame measured, summed in the same
    /// order), handing `record(t, error)` each frame (−∞ for a frame with
    /// no marker).
    fn cost(
        poses: &Poses,
        (a, xa): (usize, &[DVec3]),
        (b, xb): (usize, &[DVec3]),
        scratch: &mut Vec<DVec3>,
        mut record: impl FnMut(usize, f64),
    ) -> f64 {
        if b <= a + 1 {
            return 0.0;
        }
        scratch.resize(xa.len(), DVec3::ZERO);
        let steps = (b - a) as f64;
        let mut total = 0.0;
        for t in a + 1..b {
            lerp_into(scratch, xa, xb, (t - a) as f64 / steps);
            let error = frame_error_mm(poses, t, scratch);
            record(t, error.unwrap_or(f64::NEG_INFINITY));
            if let Some(e) = error {
                total += e;
            }
        }
        total
    }

    /// The cheapest frame for anchor `i` between its neighbours (see
    /// [`Refiner::try_anchor`]), from `best` (its cost where it is, the
    /// frame, the two segments' costs), every candidate's two segments
    /// measured as [`segment_cost`] measures them, except where a bound
    /// shows the candidate cannot be nearer than the bar.
    ///
    /// The bound: with key frame a before and b after, frame t of the left
    /// segment recovers at x_a + (t − a)·v_q, v_q = (x_q − x_a)/(q − a), for
    /// a candidate q, and of the right one at x_b + (b − t)·w_q,
    /// w_q = (x_q − x_b)/(b − q). From the candidate where a frame was last
    /// measured to this one, its error falls by at most (t − a) (or
    /// (b − t)) times the drift Σ over the steps of Σ_m |v_{q+1} − v_q|
    /// (or of w), divided by its marker count ([`Reconstructed`]). The sum
    /// of those floors, each less a margin far above rounding, is at most
    /// the candidate's cost; where it reaches the bar the candidate is
    /// passed. Frames not measured yet count 0.
    fn best(
        &self,
        poses: &Poses,
        (a, i, b): (usize, usize, usize),
        mut best: (f64, usize, f64, f64),
        scratch: &mut Vec<DVec3>,
    ) -> (f64, usize, f64, f64) {
        let rows = &self.frames;
        let (xa, xb) = (self.anchor(i - 1, a), self.anchor(i + 1, b));
        let here = best.1;
        let mm = poses.mm_per_unit();
        let margin = rows.margin_mm;
        // Per frame strictly between a and b (at t − a − 1): its error in
        // the left and in the right segment when last measured, and the
        // drift then.
        let unmeasured = (f64::NEG_INFINITY, 0.0);
        let mut left_at = vec![unmeasured; b - a - 1];
        let mut right_at = vec![unmeasured; b - a - 1];
        let (mut v, mut w) = (Vec::new(), Vec::new());
        let (mut drift_left, mut drift_right) = (0.0f64, 0.0f64);
        for q in a + 1..b {
            // The velocities at q, and the drifts from q − 1.
            let xq = rows.row(q);
            let (to_a, to_b) = (1.0 / (q - a) as f64, 1.0 / (b - q) as f64);
            let vq = xq.iter().zip(xa).map(|(x, p)| (*x - *p) * to_a);
            let wq = xq.iter().zip(xb).map(|(x, p)| (*x - *p) * to_b);
            if q == a + 1 {
                v.extend(vq);
                w.extend(wq);
            } else {
                drift_left += velocity_step(&mut v, vq);
                drift_right += velocity_step(&mut w, wq);
            }
            if q == here {
                continue;
            }
            // Nearer by more than rounding, so that equal costs keep the key
            // frame where it is.
            let bar = best.0 * (1.0 - 1e-12) - 1e-12;
            let floor = |(error, then): (f64, f64), reach: usize, drift: f64, t: usize| {
                let fall = reach as f64 * (drift - then) * mm / rows.present[t];
                // NaN (an infinite drift, no marker) counts 0.
                (error - fall - margin).max(0.0)
            };
            let mut least = 0.0;
            for t in a + 1..q {
                least += floor(left_at[t - a - 1], t - a, drift_left, t);
            }
            for t in q + 1..b {
                least += floor(right_at[t - a - 1], b - t, drift_right, t);
            }
            if least >= bar {
                continue;
            }
            // Each segment measured in full, so that its errors serve the
            // next candidates' bounds; past its bar it is +∞, as
            // `segment_cost`'s early stop gives (partial sums of errors
            // only grow, so one passes the bar where the whole sum does).
            let left = Self::cost(poses, (a, xa), (q, xq), scratch, |t, e| {
                left_at[t - a - 1] = (e, drift_left);
            });
            if left.is_nan() || left > bar {
                continue;
            }
            let right = Self::cost(poses, (q, xq), (b, xb), scratch, |t, e| {
                right_at[t - a - 1] = (e, drift_right);
            });
            let right = if right > bar - left {
                f64::INFINITY
            } else {
                right
            };
            if left + right < bar {
                best = (left + right, q, left, right);
            }
        }
        best
    }
}

impl Refiner {
    #[must_use]
    pub fn new(poses: &Poses, mode: Recovery, selection: &Selection) -> Self {
        let frames = poses.frame_count();
        let anchors = selection.anchors(poses);
        let movable: Vec<bool> = anchors
            .iter()
            .map(|a| {
                a.frame != 0
                    && a.frame + 1 != frames
                    && matches!(selection.kinds[a.frame], FrameKind::Key { .. })
            })
            .collect();
        let mut scratch = Vec::new();
        let after: Vec<f64> = anchors
            .windows(2)
            .map(|w| segment_cost(poses, &w[0], &w[1], mode, &mut scratch, f64::INFINITY))
            .collect();
        let done = anchors.len() < 3;
        let linear = (mode == Recovery::Linear && !done)
            .then(|| LinearAnchors::new(poses, &anchors, &selection.kinds));
        Self {
            mode,
            anchors,
            movable,
            after,
            kinds: selection.kinds.clone(),
            centres: selection.centres.clone(),
            pass: 0,
            next: 1,
            moved: false,
            done,
            linear,
        }
    }

    /// The share of the anchors tried in this pass (passes after the
    /// first are usually short), 0–1.
    #[must_use]
    pub fn progress(&self) -> f64 {
        if self.done {
            return 1.0;
        }
        let per_pass = self.anchors.len().saturating_sub(2).max(1) as f64;
        let within = (self.next.saturating_sub(1) as f64 / per_pass).min(1.0);
        // Each later pass fills half the rest.
        let base = 1.0 - 0.5f64.powi(self.pass as i32);
        base + (1.0 - base) * 0.5 * within
    }

    /// Passes so far.
    #[must_use]
    pub fn passes(&self) -> usize {
        self.pass
    }

    /// Tries up to `keys` more key frames; returns whether it is done.
    pub fn step(&mut self, poses: &Poses, keys: usize) -> bool {
        let mut scratch = Vec::new();
        let mut tried = 0;
        while !self.done && tried < keys {
            if self.next + 1 >= self.anchors.len() {
                // The end of a pass.
                self.pass += 1;
                if !self.moved || self.pass >= MAX_PASSES {
                    self.done = true;
                    break;
                }
                self.moved = false;
                self.next = 1;
                continue;
            }
            let i = self.next;
            self.next += 1;
            if !self.movable[i] {
                continue;
            }
            tried += 1;
            self.try_anchor(poses, i, &mut scratch);
        }
        self.done
    }

    fn try_anchor(&mut self, poses: &Poses, i: usize, scratch: &mut Vec<DVec3>) {
        let (anchors, after, mode) = (&self.anchors, &self.after, self.mode);
        let (a, b) = (anchors[i - 1].frame, anchors[i + 1].frame);
        let here = anchors[i].frame;
        let mut best = (after[i - 1] + after[i], here, after[i - 1], after[i]);
        if let Some(linear) = &self.linear {
            best = linear.best(poses, (a, i, b), best, scratch);
        } else {
            for q in a + 1..b {
                if q == here {
                    continue;
                }
                let candidate = key(poses, q);
                // Nearer by more than rounding, so that equal costs keep
                // the key frame where it is.
                let bar = best.0 * (1.0 - 1e-12) - 1e-12;
                let left = segment_cost(poses, &anchors[i - 1], &candidate, mode, scratch, bar);
                if !left.is_finite() {
                    continue;
                }
                let right = segment_cost(
                    poses,
                    &candidate,
                    &anchors[i + 1],
                    mode,
                    scratch,
                    bar - left,
                );
                if left + right < bar {
                    best = (left + right, q, left, right);
                }
            }
        }
        if best.1 != here {
            let kind = self.kinds[here];
            self.kinds[here] = FrameKind::Interpolated;
            self.kinds[best.1] = kind;
            self.anchors[i] = key(poses, best.1);
            self.after[i - 1] = best.2;
            self.after[i] = best.3;
            self.moved = true;
        }
    }

    /// The refined selection (as far as it got).
    #[must_use]
    pub fn finish(self) -> Selection {
        Selection {
            kinds: self.kinds,
            centres: self.centres,
        }
    }
}
