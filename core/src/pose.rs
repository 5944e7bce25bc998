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
use crate::quat;
use crate::skeleton::Skeleton;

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
    /// The gap-filled positions (frame-major, marker-minor): the file's
    /// own, shared, when it has no gap.
    filled: Arc<Vec<DVec3>>,
    /// The file's positions: what errors are measured against.
    original: Arc<Vec<DVec3>>,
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
        let filled = fill_gaps(motion, skeleton);
        let mut reference = vec![DVec3::ZERO; n];
        // Frame-major, in memory order: a bone sample is valid where the
        // file has both its ends.
        let present: Vec<bool> = motion.positions().iter().map(|p| is_present(*p)).collect();
        let mut valid = vec![false; frames * n];
        for (valid, present) in valid
            .chunks_exact_mut(n.max(1))
            .zip(present.chunks_exact(n.max(1)))
        {
            for node in 0..n {
                valid[node] = present[node] && skeleton.parent(node).is_none_or(|p| present[p]);
            }
        }
        for node in 0..n {
            if let Some(parent) = skeleton.parent(node) {
                // First frame with a real, non-degenerate bone; else any
                // non-degenerate one; else no direction (length 0 always).
                let bone = |f: usize| filled[f * n + node] - filled[f * n + parent];
                let pick = (0..frames)
                    .find(|&f| valid[f * n + node] && bone(f).length() > MIN_BONE)
                    .or_else(|| (0..frames).find(|&f| bone(f).length() > MIN_BONE));
                reference[node] = pick
                    .and_then(|f| bone(f).try_normalize())
                    .unwrap_or(DVec3::X);
            }
        }
        let mut rotations = Vec::with_capacity(frames * n);
        let mut lengths = Vec::with_capacity(frames * n);
        let mut root_positions = Vec::with_capacity(frames);
        let root = skeleton.root();
        for f in 0..frames {
            root_positions.push(filled[f * n + root]);
            for node in 0..n {
                let Some(parent) = skeleton.parent(node) else {
                    rotations.push(DQuat::IDENTITY);
                    lengths.push(0.0);
                    continue;
                };
                let b = filled[f * n + node] - filled[f * n + parent];
                let l = b.length();
                lengths.push(l);
                rotations.push(if l > MIN_BONE {
                    canonical(quat::swing_to(reference[node], b, l))
                } else if f > 0 {
                    rotations[(f - 1) * n + node]
                } else {
                    DQuat::IDENTITY
                });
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
            filled,
            original: motion.shared_positions(),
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
            filled: motion.shared_positions(),
            original: motion.shared_positions(),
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

    /// Gap-filled positions of a frame (what a full recovery gives back).
    #[must_use]
    pub fn filled(&self, frame: usize) -> &[DVec3] {
        frame_row(&self.filled, frame, self.node_count())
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
        for f in 0..self.frames {
            self.reconstruct_into(&self.pose(f), &mut all[f * n..(f + 1) * n]);
        }
        all
    }
}

/// Frame `frame` of frame-major, node-minor data.
#[inline]
fn frame_row<T>(data: &[T], frame: usize, nodes: usize) -> &[T] {
    &data[frame * nodes..(frame + 1) * nodes]
}

/// `x_root = p`, `x_i = x_π(i) + l_i · q_i b̂_i`, parents first; in the
/// skeletal mode `x_i = x_π(i) + l_i · W_π(i) b̂_i` with `W_i = W_π(i) q_i`.
pub(crate) fn reconstruct(
    rig: &Rig,
    root: DVec3,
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
                    out[node] = root;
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
    for &node in skeleton.order() {
        out[node] = match skeleton.parent(node) {
            None => root,
            Some(p) => out[p] + lengths[node] * (rotations[node] * reference[node]),
        };
    }
}

/// q with w ≥ 0: one of the two quaternions of a rotation, fixed, so that
/// stored and recomputed values agree to the bit.
#[must_use]
#[inline]
pub fn canonical(q: DQuat) -> DQuat {
    if q.w < 0.0 { -q } else { q }
}

/// Each marker's gaps filled in time: linear between its own samples, held
/// before the first and after the last. A marker with no sample at all sits
/// on its parent (or at the origin if it is the root).
fn fill_gaps(motion: &Motion, skeleton: &Skeleton) -> Arc<Vec<DVec3>> {
    if motion.missing_count() == 0 {
        return motion.shared_positions();
    }
    let n = motion.marker_count();
    let frames = motion.frame_count();
    let mut out = motion.positions().to_vec();
    // Frame-major, so the pass over the motion reads it in memory order; only
    // the gaps themselves are written across frames.
    let mut last: Vec<Option<usize>> = vec![None; n];
    for f in 0..frames {
        for m in 0..n {
            if !is_present(out[f * n + m]) {
                continue;
            }
            match last[m] {
                None => {
                    for g in 0..f {
                        out[g * n + m] = out[f * n + m];
                    }
                }
                Some(l) if f > l + 1 => {
                    let (a, b) = (out[l * n + m], out[f * n + m]);
                    for g in l + 1..f {
                        let u = (g - l) as f64 / (f - l) as f64;
                        out[g * n + m] = a.lerp(b, u);
                    }
                }
                Some(_) => {}
            }
            last[m] = Some(f);
        }
    }
    let mut empty = Vec::new();
    for m in 0..n {
        match last[m] {
            Some(l) => {
                for g in l + 1..frames {
                    out[g * n + m] = out[l * n + m];
                }
            }
            None => empty.push(m),
        }
    }
    // Markers never seen: on their parent, parents first.
    for &node in skeleton.order() {
        if !empty.contains(&node) {
            continue;
        }
        for f in 0..frames {
            out[f * n + node] = skeleton
                .parent(node)
                .map_or(DVec3::ZERO, |p| out[f * n + p]);
        }
    }
    Arc::new(out)
}
