//! What every extraction algorithm returns: per frame a key frame, a
//! reference frame or an interpolated one, with the cluster centres.

use glam::DQuat;

use crate::pose::{Pose, Poses};
use crate::recover::Anchor;

/// The extraction algorithms.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Algorithm {
    /// Conventional online dynamic clustering (thesis fig. 15).
    Cluster1,
    /// Temporal: join only the latest cluster (fig. 16).
    Cluster2,
    /// Temporal with memory: earlier clusters give reference frames (fig. 17).
    Cluster3,
    /// With the root's curvature and torsion (fig. 18).
    Cluster4,
    /// Evenly spaced key frames.
    Uniform,
    /// Largest-error insertion (Lim & Thalmann 2001).
    Simplify,
    /// The selection of a given count with the least total error.
    Optimal,
    /// The product's default: the optimum on a coarser grid of frames,
    /// then every key frame moved by an exact banded optimum, coarse to
    /// fine ([`SegmentCosts::near_optimal`](super::SegmentCosts::near_optimal)); on the experiment motions at
    /// 2–10 % within 1.0 % of the optimum's error with linear recovery and
    /// 1.8 % with slerp, from a table a fraction of the optimum's cost.
    NearOptimal,
    /// Single pass on the recovery error: a segment grows while every
    /// frame in it recovers within a tolerance ([`crate::window::window`]).
    Window,
    /// The thesis' sequential C-means for an offline count (§7.1.2):
    /// each cluster's member nearest its mean ([`super::cmeans`]).
    CMeans,
}

impl Algorithm {
    pub const ALL: [Self; 10] = [
        Self::Cluster1,
        Self::Cluster2,
        Self::Cluster3,
        Self::Cluster4,
        Self::Uniform,
        Self::Simplify,
        Self::Optimal,
        Self::NearOptimal,
        Self::Window,
        Self::CMeans,
    ];

    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Cluster1 => "cluster1",
            Self::Cluster2 => "cluster2",
            Self::Cluster3 => "cluster3",
            Self::Cluster4 => "cluster4",
            Self::Uniform => "uniform",
            Self::Simplify => "simplify",
            Self::Optimal => "optimal",
            Self::NearOptimal => "near-optimal",
            Self::Window => "window",
            Self::CMeans => "cmeans",
        }
    }

    #[must_use]
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|a| a.as_str() == name)
    }

    /// Whether it is one of the thesis' clusterings (driven by θ).
    #[must_use]
    pub fn is_clustering(self) -> bool {
        matches!(
            self,
            Self::Cluster1 | Self::Cluster2 | Self::Cluster3 | Self::Cluster4
        )
    }
}

/// What a frame became.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FrameKind {
    /// Stored in full; opened cluster `cluster` (clusterings) or was chosen.
    Key { cluster: Option<usize> },
    /// Stored as its cluster's id and its own root position.
    Reference { cluster: usize },
    /// Recovered by interpolation.
    Interpolated,
}

/// A cluster centre: per node, the normalised mean rotation and the mean
/// length of its members.
#[derive(Clone, Debug, PartialEq)]
pub struct Centre {
    pub rotations: Vec<DQuat>,
    pub lengths: Vec<f64>,
}

/// The result of an extraction.
#[derive(Clone, Debug, PartialEq)]
pub struct Selection {
    pub kinds: Vec<FrameKind>,
    pub centres: Vec<Centre>,
}

impl Selection {
    #[must_use]
    pub fn keyframes(&self) -> Vec<usize> {
        (0..self.kinds.len())
            .filter(|&f| matches!(self.kinds[f], FrameKind::Key { .. }))
            .collect()
    }

    #[must_use]
    pub fn keyframe_count(&self) -> usize {
        self.kinds
            .iter()
            .filter(|k| matches!(k, FrameKind::Key { .. }))
            .count()
    }

    #[must_use]
    pub fn reference_count(&self) -> usize {
        self.kinds
            .iter()
            .filter(|k| matches!(k, FrameKind::Reference { .. }))
            .count()
    }

    /// A selection of plain key frames (the baselines).
    #[must_use]
    pub fn from_keyframes(frames: usize, keys: &[usize]) -> Self {
        let mut kinds = vec![FrameKind::Interpolated; frames];
        for &k in keys {
            kinds[k] = FrameKind::Key { cluster: None };
        }
        Self {
            kinds,
            centres: Vec::new(),
        }
    }

    /// This selection with every frame of `holds` a key frame (the foot
    /// contact events, [`crate::contact::events`]): a held frame that is
    /// not an anchor yet takes the place of the nearest anchor that is
    /// neither the first nor the last frame nor held, so the anchor count
    /// stays; with none left, it is added. A held reference frame becomes
    /// a key frame.
    #[must_use]
    pub fn holding(&self, holds: &[usize]) -> Self {
        let frames = self.kinds.len();
        let mut kinds = self.kinds.clone();
        let held = |f: usize| holds.binary_search(&f).is_ok();
        let mut free: std::collections::BTreeSet<usize> = (1..frames.saturating_sub(1))
            .filter(|&f| kinds[f] != FrameKind::Interpolated && !held(f))
            .collect();
        for &h in holds.iter().filter(|&&h| h < frames) {
            match kinds[h] {
                FrameKind::Key { .. } => continue,
                FrameKind::Reference { .. } => {}
                FrameKind::Interpolated => {
                    let before = free.range(..h).next_back().copied();
                    let after = free.range(h..).next().copied();
                    let nearest = match (before, after) {
                        (Some(b), Some(a)) => Some(if h - b <= a - h { b } else { a }),
                        (b, a) => b.or(a),
                    };
                    if let Some(n) = nearest {
                        free.remove(&n);
                        kinds[n] = FrameKind::Interpolated;
                    }
                }
            }
            kinds[h] = FrameKind::Key { cluster: None };
        }
        Self {
            kinds,
            centres: self.centres.clone(),
        }
    }

    /// The anchors recovery passes through: key frames with their own pose,
    /// reference frames with their centre's pose at their own root.
    #[must_use]
    pub fn anchors(&self, poses: &Poses) -> Vec<Anchor> {
        let mut out = Vec::new();
        for (f, kind) in self.kinds.iter().enumerate() {
            match kind {
                FrameKind::Key { .. } => out.push(Anchor {
                    frame: f,
                    pose: poses.pose(f),
                }),
                FrameKind::Reference { cluster } => {
                    let c = &self.centres[*cluster];
                    out.push(Anchor {
                        frame: f,
                        pose: Pose {
                            root: poses.root_path()[f],
                            rotations: c.rotations.clone(),
                            lengths: c.lengths.clone(),
                        },
                    });
                }
                FrameKind::Interpolated => {}
            }
        }
        out
    }
}
