//! The clusterings' knobs (SPEC §5, §7) and the root geometry Cluster 4
//! weighs in (thesis ch. 4–5).

use glam::DVec3;

use crate::geometry::{self, Guards};
use crate::pose::Poses;

/// How the centre follows its members (SPEC §5).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CentreUpdate {
    /// The normalised mean of the members' (sign-aligned) rotations.
    Mean,
    /// The pseudo-code literally: μ ← normalise(μ + η·x).
    LearningRate(f64),
}

/// The knobs of the clusterings.
#[derive(Clone, Debug, PartialEq)]
pub struct Params {
    /// θ, degrees (a weighted mean angle).
    pub threshold_deg: f64,
    /// A, weight of the root's curvature (1/m) in Cluster 4.
    pub curvature_weight: f64,
    /// B, weight of |torsion| (1/m) in Cluster 4.
    pub torsion_weight: f64,
    pub centre: CentreUpdate,
    /// Weight per tree level (index 0 = depth 1); missing levels weigh 1.
    pub level_weights: Vec<f64>,
    /// Zero-lag low-pass cutoff (Hz) of the root path before differencing;
    /// `None` differences the raw path.
    pub smoothing_hz: Option<f64>,
    pub guards: Guards,
    /// The thesis' online threshold adjustment toward a target count
    /// (§7.1.2) instead of the θ search: Cluster 1 only.
    pub adapt: Option<Adapt>,
}

/// One of the thesis' two threshold adjustment algorithms (§7.1.2), with
/// the seed of its random draws ([`super::cluster::adaptive`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Adapt {
    pub scheme: AdaptScheme,
    pub seed: u64,
}

/// Adjustment algorithm 1 or 2.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AdaptScheme {
    /// Far above θ: a key frame, θ grows; above θ: a key frame with
    /// probability (keys still wanted) / (frames left); below: θ shrinks.
    One,
    /// A key frame with probability 1 / (1 + e^−(x − θ)); θ shrinks when
    /// the count falls behind the target's pace, grows past the target.
    Two,
}

impl AdaptScheme {
    #[must_use]
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "1" => Some(Self::One),
            "2" => Some(Self::Two),
            _ => None,
        }
    }

    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::One => "1",
            Self::Two => "2",
        }
    }
}

impl Default for Params {
    fn default() -> Self {
        Self {
            threshold_deg: 10.0,
            curvature_weight: 5.0,
            torsion_weight: 3.0,
            centre: CentreUpdate::Mean,
            level_weights: Vec::new(),
            smoothing_hz: Some(2.0),
            guards: Guards::default(),
            adapt: None,
        }
    }
}

/// The root path's curvature and torsion (1/m), per frame, after the
/// optional low-pass.
///
/// Where the low-pass filters, the first and last frames' values are 0: the
/// filter's odd reflection makes each end of the path an inflection
/// (r″ → 0), where κ drops and τ = (r′ × r″)·r‴ / |r′ × r″|² swells
/// (−7 552 1/m on walk_free_01's last frame, beside ±40 inside). Both ends
/// are key frames in every algorithm, so no selection reads them; the
/// app's κ and τ plot does.
#[must_use]
pub fn root_geometry(poses: &Poses, params: &Params) -> (Vec<f64>, Vec<f64>) {
    let scale = poses.metres_per_unit();
    let path: Vec<DVec3> = poses.root_path().iter().map(|p| *p * scale).collect();
    let filtered = params
        .smoothing_hz
        .is_some_and(|hz| geometry::lowpass_filters(path.len(), poses.rate_hz(), hz));
    let path = match params.smoothing_hz {
        Some(hz) if filtered => geometry::lowpass_zero_lag(&path, poses.rate_hz(), hz),
        _ => path,
    };
    let (mut kappa, mut tau) =
        geometry::curvature_torsion(&path, 1.0 / poses.rate_hz(), params.guards);
    if filtered {
        for end in [0, path.len().saturating_sub(1)] {
            if let (Some(k), Some(t)) = (kappa.get_mut(end), tau.get_mut(end)) {
                (*k, *t) = (0.0, 0.0);
            }
        }
    }
    (kappa, tau)
}

/// Per-node weights α, from the level weights. Marker mode: node i's
/// rotation is the bone from its parent, at level depth(i) (the root has
/// none: 0). Skeletal mode: joint i's rotation turns the bones of level
/// depth(i) + 1 below it (the root's turns the whole body), and a joint
/// with no children turns nothing (0).
pub(super) fn node_weights(poses: &Poses, params: &Params) -> Vec<f64> {
    let s = poses.skeleton();
    let local = poses.rig().local;
    let mut has_children = vec![false; s.len()];
    for i in 0..s.len() {
        if let Some(p) = s.parent(i) {
            has_children[p] = true;
        }
    }
    let level = |l: usize| params.level_weights.get(l).copied().unwrap_or(1.0).max(0.0);
    (0..s.len())
        .map(|i| match (local, s.depth(i)) {
            (true, d) if has_children[i] => level(d),
            (true, _) | (false, 0) => 0.0,
            (false, d) => level(d - 1),
        })
        .collect()
}
