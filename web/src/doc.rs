//! A loaded file and what is derived from it once (the poses, the root's
//! curvature and torsion, the bounds, the optimum's tables), and the results
//! shown for it.

use std::sync::{Arc, Mutex};

use glam::{DVec3, Vec3};
use mokey_core::extract::{self, Algorithm};
use mokey_core::pipeline::{self, Outcome, Request};
use mokey_core::pose::Poses;
use mokey_core::{LoadOptions, Loaded, Mode, Motion};

use crate::settings::Settings;
use crate::view::UpAxis;

/// A loaded file and what is derived from it once.
pub struct Doc {
    pub name: String,
    pub loaded: Loaded,
    pub motion: Arc<Motion>,
    pub poses: Arc<Poses>,
    pub mode: Mode,
    /// The root's curvature and torsion per frame, for the low-pass
    /// cut-off in `geometry_hz` (what Cluster 4 uses with it).
    pub kappa: Vec<f64>,
    pub tau: Vec<f64>,
    pub(crate) geometry_hz: Option<f64>,
    pub detected_up: UpAxis,
    pub lo: Vec3,
    pub hi: Vec3,
    pub depth: usize,
    pub mode_warnings: Vec<String>,
    /// The feet and when each stands on the ground, from the source
    /// (shown on the timeline; the contact keys hold their events).
    pub feet: Vec<mokey_core::contact::Foot>,
    pub ground: mokey_core::contact::Ground,
    /// The optimum's and the near-optimum's segment-cost tables, kept
    /// while the knobs move.
    pub(crate) tables: Arc<Mutex<pipeline::Tables>>,
}

impl std::fmt::Debug for Doc {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Doc")
            .field("name", &self.name)
            .finish_non_exhaustive()
    }
}

impl Doc {
    /// Reads a file; the reader's error, naming the file and the place, if
    /// it is not one Mokey can read.
    ///
    /// # Errors
    /// The file does not load.
    pub fn load(name: &str, bytes: &[u8], settings: &Settings) -> Result<Self, String> {
        let loaded = mokey_core::load(name, bytes, None, &LoadOptions::default())
            .map_err(|e| format!("{name}: {e}"))?;
        if loaded.motion.frame_count() == 0 {
            return Err(format!("{name}: the file has no frames"));
        }
        Self::from_loaded(name.to_owned(), loaded, settings)
    }

    pub(crate) fn from_loaded(
        name: String,
        loaded: Loaded,
        settings: &Settings,
    ) -> Result<Self, String> {
        let mode = if loaded.figure.is_some() && settings.skeletal {
            Mode::Skeletal
        } else {
            Mode::Markers
        };
        let (poses, mode, warnings) = loaded
            .poses(Some(mode))
            .map_err(|e| format!("{name}: {e}"))?;
        let motion = &loaded.motion;
        let nodes = motion.marker_count();
        let frames = motion.frame_count();
        let detected_up = UpAxis::detect(motion.positions(), nodes, frames);
        let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        for p in motion.positions().iter().filter(|p| p.is_finite()) {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
        let params = settings.request().params;
        let (kappa, tau) = extract::root_geometry(&poses, &params);
        let s = poses.skeleton();
        let depth = (0..s.len()).map(|i| s.depth(i)).max().unwrap_or(0);
        let (ground, feet) = mokey_core::contact::feet_of(&poses);
        Ok(Self {
            name,
            motion: Arc::new(loaded.motion.clone()),
            poses: Arc::new(poses),
            mode,
            kappa,
            tau,
            geometry_hz: params.smoothing_hz,
            detected_up,
            lo: lo.as_vec3(),
            hi: hi.as_vec3(),
            depth,
            mode_warnings: warnings.iter().map(ToString::to_string).collect(),
            feet,
            ground,
            tables: Arc::new(Mutex::new(pipeline::Tables::default())),
            loaded,
        })
    }

    /// The scene's up axis: the user's, else the detected one.
    #[must_use]
    pub fn up(&self, settings: &Settings) -> UpAxis {
        settings.up.unwrap_or(self.detected_up)
    }

    /// File units per metre (1000 for mm).
    pub(crate) fn units_per_metre(&self) -> f64 {
        1.0 / self.poses.metres_per_unit()
    }
}

/// What the keys are: pose key frames (the pipeline's outcome), or each
/// marker its own key frames.
#[derive(Debug)]
pub enum Keys {
    Pose(Box<Outcome>),
    Channels(Box<ChannelOutcome>),
}

/// What per-channel keys are recovered with: each marker's curve, or a
/// skeleton's joints' and root path's.
#[derive(Debug)]
pub enum ChannelFit {
    Markers(mokey_core::channels::ChannelCurves),
    Joints(Box<mokey_core::channels::JointCurves>),
}

/// Per-channel keys recovered and measured, and their key file.
#[derive(Debug)]
pub struct ChannelOutcome {
    pub fit: ChannelFit,
    /// Every node at every frame (the source's gaps filled by each
    /// marker's curve: what the app draws).
    pub recovered: Vec<DVec3>,
    /// The same with a sample only where the source has one (the TRC
    /// export's default).
    pub as_source: Vec<DVec3>,
    pub measures: mokey_core::measure::Measures,
    /// The key file (`MOKEYKC1` for markers, `MOKEYKJ1` for a skeleton).
    pub file_bytes: Vec<u8>,
}

impl ChannelOutcome {
    /// Channel `c`'s key frames as the timeline's chooser numbers the
    /// channels ([`Self::channel_names`]); none for a marker with no
    /// channel.
    #[must_use]
    pub fn keys_of(&self, c: usize) -> &[usize] {
        match &self.fit {
            ChannelFit::Markers(curves) => curves
                .curves
                .iter()
                .find(|k| k.marker == c)
                .map_or(&[], |k| k.keys.as_slice()),
            ChannelFit::Joints(curves) => curves.keys.keys.get(c).map_or(&[], Vec::as_slice),
        }
    }

    /// The channels the timeline's chooser offers, in its order: every
    /// marker (`names`, the take's), or each joint and the root's path.
    #[must_use]
    pub fn channel_names(&self, names: &[String]) -> Vec<String> {
        match &self.fit {
            ChannelFit::Markers(_) => names.to_vec(),
            ChannelFit::Joints(curves) => {
                let joints = curves.rig.skeleton.names();
                let mut out = joints.to_vec();
                let root = &joints[curves.rig.skeleton.root()];
                out.push(format!("{root} (path)"));
                out
            }
        }
    }

    /// The distinct sets of key times over the channels (as many as the
    /// channels unless some share theirs).
    #[must_use]
    pub fn key_sets(&self) -> usize {
        let mut sets: Vec<&[usize]> = match &self.fit {
            ChannelFit::Markers(c) => c.curves.iter().map(|k| k.keys.as_slice()).collect(),
            ChannelFit::Joints(c) => c.keys.keys.iter().map(Vec::as_slice).collect(),
        };
        sets.sort_unstable();
        sets.dedup();
        sets.len()
    }

    /// Keys over every channel, and the channels.
    #[must_use]
    pub fn counts(&self) -> (usize, usize) {
        match &self.fit {
            ChannelFit::Markers(c) => (c.total_keys(), c.curves.len()),
            ChannelFit::Joints(c) => (c.total_keys(), c.keys.keys.len()),
        }
    }
}

/// A result, with what it was asked and what it cost.
#[derive(Debug)]
pub struct Computed {
    pub request: Request,
    pub mode: Mode,
    /// Each marker its own keys (the settings' `per_channel`).
    pub per_channel: bool,
    /// Their key times shared where that pays (the settings'
    /// `share_keys`).
    pub share_keys: bool,
    pub keys: Keys,
    pub elapsed_ms: f64,
    /// The largest single-marker error (mm): red on the tint scale.
    pub red_mm: f64,
    /// The feet's skating ratio in the source and in the recovery
    /// (`mokey_core::contact`), when the capture has feet on the ground.
    pub skate: Option<(f64, f64)>,
}

impl Computed {
    /// The pose key frames' outcome, if that is what these keys are.
    #[must_use]
    pub fn outcome(&self) -> Option<&Outcome> {
        match &self.keys {
            Keys::Pose(o) => Some(o),
            Keys::Channels(_) => None,
        }
    }

    /// The per-channel keys, if that is what these keys are.
    #[must_use]
    pub fn channels(&self) -> Option<&ChannelOutcome> {
        match &self.keys {
            Keys::Pose(_) => None,
            Keys::Channels(c) => Some(c),
        }
    }

    /// Every node at every frame, recovered.
    #[must_use]
    pub fn recovered(&self) -> &[DVec3] {
        match &self.keys {
            Keys::Pose(o) => &o.recovered,
            Keys::Channels(c) => &c.recovered,
        }
    }

    /// The recovery measured against the source.
    #[must_use]
    pub fn measures(&self) -> &mokey_core::measure::Measures {
        match &self.keys {
            Keys::Pose(o) => &o.measures,
            Keys::Channels(c) => &c.measures,
        }
    }

    /// Bytes of the key file (either kind).
    #[must_use]
    pub fn payload_bytes(&self) -> usize {
        match &self.keys {
            Keys::Pose(o) => o.payload_bytes,
            Keys::Channels(c) => c.file_bytes.len(),
        }
    }
}

/// One point of the rate-distortion plot.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SweepPoint {
    #[serde(with = "algorithm_name")]
    pub algorithm: Algorithm,
    pub rate: f64,
    pub anchors_rate: f64,
    pub mean_error_mm: f64,
    pub max_error_mm: f64,
}

impl SweepPoint {
    /// The point of one outcome.
    #[must_use]
    pub fn of(algorithm: Algorithm, o: &Outcome) -> Self {
        let m = &o.measures;
        Self {
            algorithm,
            rate: m.keyframe_rate,
            anchors_rate: (m.keyframes + m.reference_frames) as f64 / m.frames.max(1) as f64,
            mean_error_mm: m.mean_error_mm,
            max_error_mm: m.max_error_mm,
        }
    }
}

/// An algorithm by its command-line name, in a message.
mod algorithm_name {
    use mokey_core::extract::Algorithm;

    pub fn serialize<S: serde::Serializer>(a: &Algorithm, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(a.as_str())
    }

    pub fn deserialize<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Algorithm, D::Error> {
        let name = <String as serde::Deserialize>::deserialize(d)?;
        Algorithm::from_name(&name)
            .ok_or_else(|| serde::de::Error::custom(format!("no algorithm {name:?}")))
    }
}

impl Doc {
    /// Recomputes κ and τ when the low-pass cut-off has changed since they
    /// were computed (a few milliseconds on a long take), so the plot shows
    /// what Cluster 4 uses.
    pub fn follow_geometry(&mut self, settings: &Settings) {
        let params = settings.request().params;
        if params.smoothing_hz != self.geometry_hz {
            (self.kappa, self.tau) = extract::root_geometry(&self.poses, &params);
            self.geometry_hz = params.smoothing_hz;
        }
    }
}
