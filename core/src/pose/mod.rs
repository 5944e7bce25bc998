//! The pose sequence key frames are chosen on (thesis §6.4, §9.2; SPEC §3).
//!
//! For marker data, frame t is the root position `p(t)` and, for every other
//! node i with parent π(i), the bone `b_i(t) = x_i(t) − x_π(i)(t)` stored as
//! the smallest rotation `q_i(t)` taking its reference direction to `b_i(t)`
//! and its length `l_i(t)`. Reconstruction in tree order:
//! `x_root = p`, `x_i = x_π(i) + l_i · q_i b̂_i`.
//!
//! Gaps: each marker's missing samples are first filled in time (linear
//! between its own samples, held at the ends), so every bone has a value in
//! every frame and a frame given in full reconstructs exactly where the file
//! had positions. Which bone samples were real is kept (`valid`): frame
//! distances skip the filled ones, and errors are measured only on the
//! positions the file had.

use std::sync::Arc;

use glam::{DQuat, DVec3};

use crate::articulated::Articulated;
use crate::motion::{Motion, is_present};
use crate::presence::Presence;
use crate::quat;
use crate::skeleton::Skeleton;

mod gaps;

/// Bones shorter than this (in file units) have no direction; their
/// rotation is held from the previous frame.
const MIN_BONE: f64 = 1e-9;

/// One frame in the tree representation.
#[derive(Clone, Debug, PartialEq)]
pub struct Pose {
    /// The root's position (file units).
    pub root: DVec3,
    /// Per node; the root's entry is the identity.
    pub rotations: Vec<DQuat>,
    /// Per node; the root's entry is 0.
    pub lengths: Vec<f64>,
}

/// What turns a pose into positions: the tree and each bone's reference
/// direction. A key-frame file carries it, so recovery needs nothing else.
#[derive(Clone, Debug, PartialEq)]
pub struct Rig {
    pub skeleton: Skeleton,
    /// Unit reference direction per node (zero for the root).
    pub reference: Vec<DVec3>,
    /// The skeletal mode (SPEC §3, for BVH and HTR): rotations are each
    /// joint's local rotation, the root's included, composed down the tree,
    /// and a bone is its length along its rest direction in the parent's
    /// frame. Otherwise (marker data) each rotation is the swing of the bone
    /// from its reference direction, in the world.
    pub local: bool,
}

impl Rig {
    /// Positions from a pose, in tree order (SPEC §3), into `out`.
    pub fn reconstruct_into(&self, pose: &Pose, out: &mut [DVec3]) {
        reconstruct(self, pose.root, &pose.rotations, &pose.lengths, out);
    }

    #[must_use]
    pub fn node_count(&self) -> usize {
        self.skeleton.len()
    }
}

/// A motion in the tree representation, with what is needed to measure it.
#[derive(Clone, Debug)]
pub struct Poses {
    rig: Rig,
    frames: usize,
    root_positions: Vec<DVec3>,
    /// Frame-major, node-minor.
    rotations: Vec<DQuat>,
    lengths: Vec<f64>,
    /// Whether a bone sample had both ends in the file (frame-major).
    valid: Vec<bool>,
    /// The file's positions: what errors are measured against.
    original: Arc<Vec<DVec3>>,
    /// Samples of each node the file lacks (counted once, by the reader).
    missing_per_node: Vec<usize>,
    mm_per_unit: f64,
    rate_hz: f64,
    metres_per_unit: f64,
}

impl Poses {
    /// The tree representation of a marker motion on its skeleton.
    ///
    /// # Panics
    /// If the skeleton is not over the motion's markers (a programming error:
    /// loaders build them together).
    #[must_use]
    pub fn from_markers(motion: &Motion, skeleton: &Skeleton) -> Self {
        let n = motion.marker_count();
        assert_eq!(
            skeleton.len(),
            n,
            "the skeleton must be over the motion's markers"
        );
        let frames = motion.frame_count();
        let positions = motion.positions();
        let parent_of: Vec<Option<usize>> = (0..n).map(|node| skeleton.parent(node)).collect();
        // A bone sample is valid where the file has both its ends.
        let valid_at = |f: usize, node: usize| {
            is_present(positions[f * n + node])
                && parent_of[node].is_none_or(|p| is_present(positions[f * n + p]))
        };
        // Each bone's reference direction: its first real, non-degenerate
        // sample (the file's own positions, both ends being there); else
        // its first non-degenerate gap-filled one; else none (length 0
        // always).
        let mut reference = vec![DVec3::ZERO; n];
        let mut unplaced = Vec::new();
        for node in 0..n {
            let Some(parent) = parent_of[node] else {
                continue;
            };
            let bone = |f: usize| positions[f * n + node] - positions[f * n + parent];
            match (0..frames).find(|&f| valid_at(f, node) && bone(f).length() > MIN_BONE) {
                Some(f) => reference[node] = bone(f).try_normalize().unwrap_or(DVec3::X),
                None => unplaced.push((node, parent)),
            }
        }
        if !unplaced.is_empty() {
            let mut filler = GapFiller::new(motion, skeleton);
            let mut row = vec![DVec3::ZERO; n];
            let mut found = vec![false; n];
            for f in 0..frames {
                filler.fill(f, &mut row);
                for &(node, parent) in &unplaced {
                    let b = row[node] - row[parent];
                    if !found[node] && b.length() > MIN_BONE {
                        reference[node] = b.try_normalize().unwrap_or(DVec3::X);
                        found[node] = true;
                    }
                }
                if unplaced.iter().all(|&(node, _)| found[node]) {
                    break;
                }
            }
            for &(node, _) in &unplaced {
                if !found[node] {
                    reference[node] = DVec3::X;
                }
            }
        }
        let root = skeleton.root();
        let mut root_positions = Vec::with_capacity(frames);
        let mut valid = Vec::with_capacity(frames * n);
        let mut filler = GapFiller::new(motion, skeleton);
        let mut filled = vec![DVec3::ZERO; n];
        // The root's own "parent" is itself: a zero bone, overwritten below.
        let parents: Vec<usize> = (0..n).map(|node| parent_of[node].unwrap_or(node)).collect();
        let mut rotations: Vec<DQuat> = Vec::with_capacity(frames * n);
        let mut lengths = Vec::with_capacity(frames * n);
        // The reference directions and each frame's bones as columns
        // (x, y, z apart), so the arithmetic below runs on whole vectors of
        // bones at a time.
        let columns = |v: &[DVec3]| -> [Vec<f64>; 3] {
            [
                v.iter().map(|p| p.x).collect(),
                v.iter().map(|p| p.y).collect(),
                v.iter().map(|p| p.z).collect(),
            ]
        };
        let [ax, ay, az] = columns(&reference);
        let [mut bx, mut by, mut bz] = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
        let mut odd = vec![false; n];
        for f in 0..frames {
            // The frame's positions: the file's own where it has every
            // marker, else with its gaps filled in time.
            let file_row = &positions[f * n..(f + 1) * n];
            let complete = file_row.iter().all(|p| is_present(*p)) && !filler.has_empty();
            let row: &[DVec3] = if complete {
                file_row
            } else {
                filler.fill(f, &mut filled);
                &filled
            };
            root_positions.push(row[root]);
            // Which of its bones are real: both ends in the file.
            if complete {
                valid.resize(valid.len() + n, true);
            } else {
                valid.extend(
                    parents
                        .iter()
                        .zip(file_row)
                        .map(|(&p, x)| is_present(*x) & is_present(file_row[p])),
                );
            }
            for ((((x, y), z), end), &p) in bx
                .iter_mut()
                .zip(by.iter_mut())
                .zip(bz.iter_mut())
                .zip(row)
                .zip(&parents)
            {
                let b = *end - row[p];
                (*x, *y, *z) = (b.x, b.y, b.z);
            }
            let start = f * n;
            rotations.resize(start + n, DQuat::IDENTITY);
            lengths.resize(start + n, 0.0);
            let len = &mut lengths[start..];
            let odd_count = swing_columns(
                [&ax, &ay, &az],
                [&bx, &by, &bz],
                &mut rotations[start..],
                len,
                &mut odd,
            );
            len[root] = 0.0;
            rotations[start + root] = DQuat::IDENTITY;
            // The root's zero bone is always odd; the others rarely, so
            // most frames have none to look for.
            if odd_count > usize::from(odd[root]) {
                for node in (0..n).filter(|&node| odd[node] && node != root) {
                    let b = row[node] - row[parents[node]];
                    let l = lengths[start + node];
                    rotations[start + node] = if l > MIN_BONE {
                        canonical(quat::swing_to(reference[node], b, l))
                    } else if f > 0 {
                        rotations[start - n + node]
                    } else {
                        DQuat::IDENTITY
                    };
                }
            }
        }
        let metres = motion.units.metres_per_unit().unwrap_or(1e-3);
        Self {
            rig: Rig {
                skeleton: skeleton.clone(),
                reference,
                local: false,
            },
            frames,
            root_positions,
            rotations,
            lengths,
            valid,
            original: motion.shared_positions(),
            missing_per_node: motion.missing_per_marker().to_vec(),
            mm_per_unit: metres * 1e3,
            rate_hz: motion.frame_rate_hz,
            metres_per_unit: metres,
        }
    }

    /// The skeletal mode (SPEC §3): a frame is the root's translation and
    /// every joint's local rotation, twist included; each bone keeps its
    /// length per frame along its rest direction. Errors are still measured
    /// in mm on the joint positions of forward kinematics, so the two modes
    /// compare. Exact where no joint translates off its rest direction
    /// ([`Articulated::off_axis_joints`]), as in every BVH with position
    /// channels on the root only.
    ///
    /// # Errors
    /// The figure's parents are not one tree.
    pub fn from_articulated(figure: &Articulated) -> Result<Self, crate::skeleton::SkeletonError> {
        let skeleton = figure.skeleton()?;
        let n = figure.joint_count();
        let frames = figure.frames;
        let root = skeleton.root();
        let reference: Vec<DVec3> = (0..n)
            .map(|i| {
                if i == root {
                    return DVec3::ZERO;
                }
                figure.rest[i]
                    .try_normalize()
                    .or_else(|| {
                        (0..frames).find_map(|f| figure.translations[f * n + i].try_normalize())
                    })
                    .unwrap_or(DVec3::X)
            })
            .collect();
        let mut rotations = Vec::with_capacity(frames * n);
        let mut lengths = Vec::with_capacity(frames * n);
        let mut root_positions = Vec::with_capacity(frames);
        for f in 0..frames {
            let t = figure.frame_translations(f);
            root_positions.push(t[root]);
            for (i, q) in figure.frame_rotations(f).iter().enumerate() {
                rotations.push(canonical(*q));
                lengths.push(if i == root { 0.0 } else { t[i].length() });
            }
        }
        let motion = figure.forward();
        let metres = figure.units.metres_per_unit().unwrap_or(1e-3);
        Ok(Self {
            rig: Rig {
                skeleton,
                reference,
                local: true,
            },
            frames,
            root_positions,
            rotations,
            lengths,
            valid: vec![true; frames * n],
            original: motion.shared_positions(),
            missing_per_node: vec![0; n],
            mm_per_unit: metres * 1e3,
            rate_hz: figure.rate_hz,
            metres_per_unit: metres,
        })
    }

    #[must_use]
    pub fn skeleton(&self) -> &Skeleton {
        &self.rig.skeleton
    }

    #[must_use]
    pub fn rig(&self) -> &Rig {
        &self.rig
    }

    #[must_use]
    pub fn frame_count(&self) -> usize {
        self.frames
    }

    #[must_use]
    pub fn node_count(&self) -> usize {
        self.rig.skeleton.len()
    }

    #[must_use]
    pub fn rate_hz(&self) -> f64 {
        self.rate_hz
    }

    /// Millimetres per file unit (errors are reported in mm).
    #[must_use]
    pub fn mm_per_unit(&self) -> f64 {
        self.mm_per_unit
    }

    #[must_use]
    pub fn metres_per_unit(&self) -> f64 {
        self.metres_per_unit
    }

    /// The root's (filled) path, in file units.
    #[must_use]
    pub fn root_path(&self) -> &[DVec3] {
        &self.root_positions
    }

    /// Rotations of one frame, per node.
    #[must_use]
    pub fn rotations(&self, frame: usize) -> &[DQuat] {
        frame_row(&self.rotations, frame, self.node_count())
    }

    /// Bone lengths of one frame, per node.
    #[must_use]
    pub fn lengths(&self, frame: usize) -> &[f64] {
        frame_row(&self.lengths, frame, self.node_count())
    }

    /// Which bone samples of a frame were real (both ends in the file).
    #[must_use]
    pub fn valid(&self, frame: usize) -> &[bool] {
        frame_row(&self.valid, frame, self.node_count())
    }

    /// Unit reference directions, per node (zero for the root).
    #[must_use]
    pub fn reference(&self) -> &[DVec3] {
        &self.rig.reference
    }

    /// The frame as a [`Pose`].
    #[must_use]
    pub fn pose(&self, frame: usize) -> Pose {
        Pose {
            root: self.root_positions[frame],
            rotations: self.rotations(frame).to_vec(),
            lengths: self.lengths(frame).to_vec(),
        }
    }

    /// Measures (and masks) against `motion`'s positions instead of the
    /// forward kinematics of the figure: the same joints in the same order,
    /// with the samples the file lacked blanked.
    ///
    /// # Panics
    /// If `motion` is not frames × nodes (a programming error).
    pub(crate) fn measure_against(&mut self, motion: &Motion) {
        assert_eq!(
            motion.positions().len(),
            self.frames * self.node_count(),
            "the motion must be the figure's"
        );
        self.original = motion.shared_positions();
        self.missing_per_node = motion.missing_per_marker().to_vec();
    }

    /// The same poses measured as if the file lacked every sample of
    /// `nodes` (what an output that cannot hold them is measured on).
    #[must_use]
    pub(crate) fn without_nodes(&self, nodes: &[usize]) -> Self {
        let mut out = self.clone();
        let n = self.node_count();
        let mut original = self.original.to_vec();
        for row in original.chunks_exact_mut(n.max(1)) {
            for &m in nodes {
                row[m] = crate::motion::MISSING;
            }
        }
        for &m in nodes {
            out.missing_per_node[m] = self.frames;
        }
        out.original = Arc::new(original);
        out
    }

    /// Samples of each node the file lacks.
    #[must_use]
    pub fn missing_per_node(&self) -> &[usize] {
        &self.missing_per_node
    }

    /// Which samples the file has ([`Presence::all`] at once when it lacks
    /// none).
    #[must_use]
    pub fn presence(&self) -> Presence {
        if self.missing_per_node.iter().all(|&m| m == 0) {
            Presence::all(self.frames, self.node_count())
        } else {
            Presence::of_positions(self.originals(), self.node_count())
        }
    }

    /// The file's positions, frame-major; missing ones are NaN.
    #[must_use]
    pub fn originals(&self) -> &[DVec3] {
        &self.original[..self.frames * self.node_count()]
    }

    /// The file's positions of a frame; missing ones are NaN.
    #[must_use]
    pub fn original(&self, frame: usize) -> &[DVec3] {
        frame_row(&self.original, frame, self.node_count())
    }

    /// Positions from a pose, in tree order (SPEC §3), into `out`.
    pub fn reconstruct_into(&self, pose: &Pose, out: &mut [DVec3]) {
        self.rig.reconstruct_into(pose, out);
    }

    /// Every frame's positions reconstructed from its own pose, frame-major
    /// (what linear recovery interpolates between).
    #[must_use]
    pub(crate) fn reconstruct_all(&self) -> Vec<DVec3> {
        let n = self.node_count();
        let mut all = vec![DVec3::ZERO; self.frames * n];
        for (f, out) in all.chunks_exact_mut(n.max(1)).enumerate() {
            self.reconstruct_frame(f, out);
        }
        all
    }

    /// Frame `f`'s positions reconstructed from its own pose, into `out`
    /// (one per node).
    pub(crate) fn reconstruct_frame(&self, f: usize, out: &mut [DVec3]) {
        reconstruct(
            &self.rig,
            self.root_positions[f],
            self.rotations(f),
            self.lengths(f),
            out,
        );
    }
}

/// Frame `frame` of frame-major, node-minor data.
#[inline]
fn frame_row<T>(data: &[T], frame: usize, nodes: usize) -> &[T] {
    &data[frame * nodes..(frame + 1) * nodes]
}

/// `x_root = p`, `x_i = x_π(i) + l_i · q_i b̂_i`, parents first; in the
/// skeletal mode `x_i = x_π(i) + l_i · W_π(i) b̂_i` with `W_i = W_π(i) q_i`.
/// Summed from the root at the origin, then moved to `root`
/// ([`reconstruct_relative`]), so a pose recovered at several roots (a
/// centre at each of its reference frames) is summed down the tree once.
pub(crate) fn reconstruct(
    rig: &Rig,
    root: DVec3,
    rotations: &[DQuat],
    lengths: &[f64],
    out: &mut [DVec3],
) {
    reconstruct_relative(rig, rotations, lengths, out);
    place(out, root);
}

/// [`reconstruct`] with the root at the origin.
pub(crate) fn reconstruct_relative(
    rig: &Rig,
    rotations: &[DQuat],
    lengths: &[f64],
    out: &mut [DVec3],
) {
    let skeleton = &rig.skeleton;
    let reference = &rig.reference;
    if rig.local {
        let mut world = vec![DQuat::IDENTITY; skeleton.len()];
        for &node in skeleton.order() {
            match skeleton.parent(node) {
                None => {
                    out[node] = DVec3::ZERO;
                    world[node] = rotations[node];
                }
                Some(p) => {
                    out[node] = out[p] + lengths[node] * (world[p] * reference[node]);
                    world[node] = world[p] * rotations[node];
                }
            }
        }
        return;
    }
    // Every bone first (they do not depend on one another, so several are
    // in flight at once), then summed down the tree: the same sums as
    // `x_π(i) + l_i · q_i b̂_i` one node after another.
    for (((o, q), l), r) in out.iter_mut().zip(rotations).zip(lengths).zip(reference) {
        *o = *l * (*q * *r);
    }
    for &node in skeleton.order() {
        out[node] = match skeleton.parent(node) {
            None => DVec3::ZERO,
            Some(p) => out[p] + out[node],
        };
    }
}

/// Positions relative to the root, moved to `root`: what [`reconstruct`]
/// gives from [`reconstruct_relative`]'s.
#[inline]
pub(crate) fn place(relative: &mut [DVec3], root: DVec3) {
    for x in relative {
        *x += root;
    }
}

/// q with w ≥ 0: one of the two quaternions of a rotation, fixed, so that
/// stored and recomputed values agree to the bit.
#[must_use]
#[inline]
pub fn canonical(q: DQuat) -> DQuat {
    if q.w < 0.0 { -q } else { q }
}

/// Every bone of a frame by the usual case of [`quat::swing_to`] (the
/// same arithmetic in the same order) with no branch, on columns (x, y, z
/// apart), so the compiler runs it on vectors of bones: from the reference
/// directions `a` to the bones `b`, the unit quaternions into `q` (x, y, z,
/// w) and the lengths into `len`. Where a bone does not fit that case (too
/// short, nearly opposite to its reference, a quaternion too short to
/// normalise) `odd` says so, for the caller to do it again; returns how
/// many are.
#[inline(never)]
fn swing_columns(
    a: [&[f64]; 3],
    b: [&[f64]; 3],
    q: &mut [DQuat],
    len: &mut [f64],
    odd: &mut [bool],
) -> usize {
    let n = len.len();
    // All of length n, so that the loop has no bounds checks.
    let [ax, ay, az] = a.map(|c| &c[..n]);
    let [bx, by, bz] = b.map(|c| &c[..n]);
    let q = &mut q[..n];
    let odd = &mut odd[..n];
    let mut odd_count = 0;
    for i in 0..n {
        let (bx, by, bz) = (bx[i], by[i], bz[i]);
        let (ax, ay, az) = (ax[i], ay[i], az[i]);
        let l = (bx * bx + by * by + bz * bz).sqrt();
        let cos_l = ax * bx + ay * by + az * bz;
        let (cx, cy, cz) = (ay * bz - by * az, az * bx - bz * ax, ax * by - bx * ay);
        let w = l + cos_l;
        let q_len = (cx * cx + cy * cy + cz * cz + w * w).sqrt();
        // Negated comparisons, so that NaN (an infinite position) counts
        // as odd too.
        #[expect(clippy::neg_cmp_op_on_partial_ord, reason = "NaN must fail")]
        let bad = !(l > MIN_BONE)
            | (cos_l < (-1.0 + 1e-6) * l)
            | !((q_len > 1e-12) & (q_len < f64::INFINITY));
        odd[i] = bad;
        odd_count += usize::from(bad);
        len[i] = l;
        let inv = 1.0 / q_len;
        // w > 0 here, so the quaternion is already canonical.
        q[i] = DQuat::from_xyzw(cx * inv, cy * inv, cz * inv, w * inv);
    }
    odd_count
}

#[cfg(test)]
mod tests;
use gaps::GapFiller;
