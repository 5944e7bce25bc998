//! The knobs and how the view is shown: what the user set, kept between
//! visits, and the pipeline request it stands for.

use mokey_core::extract::{Algorithm, CentreUpdate, Params};
use mokey_core::measure::Norm;
use mokey_core::pipeline::{self, Request, Target};
use mokey_core::recover::Recovery;
use mokey_core::weights::{self, Weights};
use mokey_core::{Loaded, Mode};

use crate::view::UpAxis;

/// The knobs, and how the view is shown: kept between visits.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct Settings {
    /// An algorithm name (`cluster1` ... `optimal`).
    pub algorithm: String,
    /// Clusterings: aim at θ instead of a rate.
    pub by_threshold: bool,
    pub threshold_deg: f64,
    pub rate: f64,
    pub fixed_eta: bool,
    pub eta: f64,
    pub curvature_weight: f64,
    pub torsion_weight: f64,
    pub level_weights: Vec<f64>,
    pub smoothing: bool,
    pub smoothing_hz: f64,
    /// A recovery name (`linear`, `cubic`, `slerp`).
    pub recovery: String,
    /// Move the key frames while the error falls (not for the optimum).
    pub refine: bool,
    /// The near-optimum and the window: aim at a tolerance (mm) instead of
    /// a rate (the fewest key frames with every frame within it).
    pub by_tolerance: bool,
    pub tolerance_mm: f64,
    /// `worst` (a frame's worst marker) or `mean`.
    pub norm: String,
    /// Key frames at the foot contacts' first and last frames.
    pub contact_keys: bool,
    /// With a max error: the hands and feet held to a fraction of it
    /// (`mokey_core::weights`).
    pub guard_ends: bool,
    /// Rotation formats: the skeletal mode (else markers).
    pub skeletal: bool,
    /// Each marker its own key frames, one budget shared (markers mode,
    /// linear or cubic, at a rate): `mokey_core::channels`.
    pub per_channel: bool,
    /// With per-channel keys: channels that move together share their key
    /// times where that recovers better at the same glTF bytes
    /// (`ChannelTables::shared_for`).
    pub share_keys: bool,
    pub side_by_side: bool,
    /// `None`: detected from the motion.
    pub up: Option<UpAxis>,
    pub speed: f64,
    pub looping: bool,
    pub follow_root: bool,
    /// The exported recovered motion holds every sample, the source's
    /// gaps filled (else a sample only where the source had one).
    pub export_fill_gaps: bool,
}

impl Default for Settings {
    fn default() -> Self {
        let p = Params::default();
        Self {
            algorithm: pipeline::DEFAULT_ALGORITHM.as_str().to_owned(),
            by_threshold: false,
            threshold_deg: p.threshold_deg,
            rate: 0.05,
            fixed_eta: false,
            eta: 0.1,
            curvature_weight: p.curvature_weight,
            torsion_weight: p.torsion_weight,
            level_weights: Vec::new(),
            smoothing: p.smoothing_hz.is_some(),
            smoothing_hz: p.smoothing_hz.unwrap_or(2.0),
            recovery: Recovery::default().as_str().to_owned(),
            refine: false,
            by_tolerance: false,
            tolerance_mm: 2.0,
            norm: Norm::default().as_str().to_owned(),
            contact_keys: false,
            guard_ends: false,
            skeletal: true,
            per_channel: false,
            share_keys: false,
            side_by_side: false,
            up: None,
            speed: 1.0,
            looping: true,
            follow_root: false,
            export_fill_gaps: false,
        }
    }
}

impl Settings {
    #[must_use]
    pub fn algorithm(&self) -> Algorithm {
        Algorithm::from_name(&self.algorithm).unwrap_or(pipeline::DEFAULT_ALGORITHM)
    }

    #[must_use]
    pub fn recovery(&self) -> Recovery {
        Recovery::from_name(&self.recovery).unwrap_or_default()
    }

    /// The mode these settings give a file: skeletal when asked and the
    /// file has rotations.
    #[must_use]
    pub fn mode_for(&self, loaded: &Loaded) -> Mode {
        if loaded.figure.is_some() && self.skeletal {
            Mode::Skeletal
        } else {
            Mode::Markers
        }
    }

    /// Whether these settings ask for shared key times on a document in
    /// `mode` (per-channel keys, and sharing asked).
    #[must_use]
    pub fn share_keys_in(&self, mode: Mode) -> bool {
        self.per_channel_in(mode) && self.share_keys
    }

    /// Whether these settings ask for per-channel keys on a document in
    /// `mode`: asked, and a recovery that moves a channel on its own (a
    /// marker's position: linear or cubic; a skeleton's rotations: slerp
    /// or cubic). The algorithm and the target other than the rate then
    /// do not apply.
    #[must_use]
    pub fn per_channel_in(&self, mode: Mode) -> bool {
        self.per_channel && self.recovery() != Self::per_channel_excludes(mode)
    }

    /// The recovery per-channel keys in `mode` cannot use: slerp on
    /// markers (a marker alone has no tree), linear on a skeleton (its
    /// channels are rotations).
    #[must_use]
    pub fn per_channel_excludes(mode: Mode) -> Recovery {
        match mode {
            Mode::Markers => Recovery::Slerp,
            Mode::Skeletal => Recovery::Linear,
        }
    }

    /// The request these settings make.
    #[must_use]
    pub fn request(&self) -> Request {
        let algorithm = self.algorithm();
        let tolerance = self.by_tolerance && Self::takes_tolerance(algorithm);
        let target = if self.by_threshold && algorithm.is_clustering() {
            Target::Threshold(self.threshold_deg)
        } else if tolerance {
            Target::MaxError {
                mm: self.tolerance_mm,
                norm: Norm::from_name(&self.norm).unwrap_or_default(),
            }
        } else {
            Target::Rate(self.rate)
        };
        let params = Params {
            threshold_deg: self.threshold_deg,
            curvature_weight: self.curvature_weight,
            torsion_weight: self.torsion_weight,
            centre: if self.fixed_eta {
                CentreUpdate::LearningRate(self.eta)
            } else {
                CentreUpdate::Mean
            },
            level_weights: self.level_weights.clone(),
            smoothing_hz: self.smoothing.then_some(self.smoothing_hz),
            ..Params::default()
        };
        Request {
            algorithm,
            target,
            params,
            recovery: self.recovery(),
            refine: self.refine && algorithm != Algorithm::Optimal && !tolerance,
            contact_keys: self.contact_keys,
            weights: if tolerance && self.guard_ends {
                Weights {
                    items: vec![(weights::Item::Ends, weights::ENDS_WEIGHT)],
                }
            } else {
                Weights::default()
            },
        }
    }

    /// Whether the app offers a tolerance for `algorithm`: the single pass
    /// (near-optimal, window) answers as the knob moves; the exact minimum
    /// (`mokey extract --algorithm optimal --max-error`) can take minutes.
    #[must_use]
    pub fn takes_tolerance(algorithm: Algorithm) -> bool {
        matches!(algorithm, Algorithm::NearOptimal | Algorithm::Window)
    }
}
