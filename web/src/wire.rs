//! What the app and the engine say to each other. On the desktop and in
//! the tests the messages pass as values; to a Web Worker as JSON (the
//! file's bytes beside it, transferred), every f64 exact.

use glam::{DQuat, DVec3};
use mokey_core::extract::{Centre, FrameKind, Selection};
use mokey_core::similar::TakePoses;

use crate::doc::SweepPoint;
use crate::settings::Settings;

/// The app to the engine.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub enum ToEngine {
    /// A file to work on (it replaces the one before); the app has read it
    /// already, so it reads here.
    Open {
        name: String,
        settings: Settings,
        /// Beside the JSON, not in it.
        #[serde(skip)]
        bytes: Vec<u8>,
    },
    /// The selection these settings ask for (supersedes an earlier ask).
    Ask { id: u64, settings: Settings },
    /// The rate-distortion sweep for these settings' recovery and mode.
    Sweep { id: u64, settings: Settings },
    /// A take for "Similar takes": read it and find its key poses (the
    /// open file stays).
    Index {
        name: String,
        /// Beside the JSON, not in it.
        #[serde(skip)]
        bytes: Vec<u8>,
    },
}

/// The engine to the app.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum FromEngine {
    /// The work under way (empty when idle), and the sweep's share done.
    Progress { bars: Vec<Bar>, sweep: Option<f32> },
    /// The selection asked for by `id`, with its θ (clusterings), whether
    /// it is refined already, and how long the engine took.
    Selected {
        id: u64,
        selection: WireSelection,
        theta: Option<f64>,
        refined: bool,
        elapsed_ms: f64,
    },
    /// The per-channel keys asked for by `id`: per channel its marker and
    /// its key frames.
    Channels {
        id: u64,
        markers: Vec<usize>,
        keys: Vec<Vec<usize>>,
        elapsed_ms: f64,
    },
    /// The request `id` cannot be run.
    Failed { id: u64, message: String },
    /// The sweep asked for by `id`.
    Swept { id: u64, points: Vec<SweepPoint> },
    /// A take's key poses, or why it cannot be read.
    Indexed {
        name: String,
        take: Result<WireTake, String>,
    },
}

/// A take's key poses ([`TakePoses`]); a sample the file lacked is `None`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WireTake {
    names: Vec<String>,
    bones: Vec<[usize; 2]>,
    frames: Vec<usize>,
    positions: Vec<Option<[f64; 3]>>,
    frame_count: usize,
    rate_hz: f64,
    turned_from_z_up: bool,
}

impl From<&TakePoses> for WireTake {
    fn from(t: &TakePoses) -> Self {
        Self {
            names: t.names.clone(),
            bones: t.bones.clone(),
            frames: t.frames.clone(),
            positions: t
                .positions
                .iter()
                .map(|p| p.is_finite().then(|| p.to_array()))
                .collect(),
            frame_count: t.frame_count,
            rate_hz: t.rate_hz,
            turned_from_z_up: t.turned_from_z_up,
        }
    }
}

impl WireTake {
    /// The key poses back, or what is wrong with the message.
    ///
    /// # Errors
    /// Positions that are not poses × names, or a bone naming no node.
    pub fn take(&self) -> Result<TakePoses, String> {
        let n = self.names.len();
        if self.positions.len() != self.frames.len() * n {
            return Err(format!(
                "{} positions for {} poses of {n} nodes",
                self.positions.len(),
                self.frames.len()
            ));
        }
        if let Some(b) = self.bones.iter().position(|b| b.iter().any(|&i| i >= n)) {
            return Err(format!("bone {b} names a node past {n}"));
        }
        Ok(TakePoses {
            names: self.names.clone(),
            bones: self.bones.clone(),
            frames: self.frames.clone(),
            positions: self
                .positions
                .iter()
                .map(|p| p.map_or(DVec3::NAN, DVec3::from_array))
                .collect(),
            frame_count: self.frame_count,
            rate_hz: self.rate_hz,
            turned_from_z_up: self.turned_from_z_up,
        })
    }
}

/// A progress bar.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Bar {
    pub text: String,
    pub fraction: f32,
}

/// A [`Selection`] in few bytes: a letter per frame (`K` a key frame of a
/// cluster, `k` one of no cluster, `R` a reference frame, `.`
/// interpolated), the clusters of the `K` and `R` frames in order, and
/// the centres.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WireSelection {
    kinds: String,
    clusters: Vec<usize>,
    centres: Vec<(Vec<[f64; 4]>, Vec<f64>)>,
}

impl From<&Selection> for WireSelection {
    fn from(s: &Selection) -> Self {
        let mut kinds = String::with_capacity(s.kinds.len());
        let mut clusters = Vec::new();
        for kind in &s.kinds {
            match *kind {
                FrameKind::Key { cluster: Some(c) } => {
                    kinds.push('K');
                    clusters.push(c);
                }
                FrameKind::Key { cluster: None } => kinds.push('k'),
                FrameKind::Reference { cluster } => {
                    kinds.push('R');
                    clusters.push(cluster);
                }
                FrameKind::Interpolated => kinds.push('.'),
            }
        }
        let centres = s
            .centres
            .iter()
            .map(|c| {
                let rotations = c.rotations.iter().map(|q| q.to_array()).collect();
                (rotations, c.lengths.clone())
            })
            .collect();
        Self {
            kinds,
            clusters,
            centres,
        }
    }
}

impl WireSelection {
    /// The selection back, or what is wrong with the message.
    ///
    /// # Errors
    /// A letter that names no kind, or fewer clusters than letters need.
    pub fn selection(&self) -> Result<Selection, String> {
        let mut clusters = self.clusters.iter().copied();
        let mut next = |frame: usize| {
            clusters
                .next()
                .ok_or_else(|| format!("frame {frame}: no cluster in the message"))
        };
        let mut kinds = Vec::with_capacity(self.kinds.len());
        for (frame, letter) in self.kinds.chars().enumerate() {
            kinds.push(match letter {
                'K' => FrameKind::Key {
                    cluster: Some(next(frame)?),
                },
                'k' => FrameKind::Key { cluster: None },
                'R' => FrameKind::Reference {
                    cluster: next(frame)?,
                },
                '.' => FrameKind::Interpolated,
                other => return Err(format!("frame {frame}: no frame kind {other:?}")),
            });
        }
        let centres = self
            .centres
            .iter()
            .map(|(rotations, lengths)| Centre {
                rotations: rotations.iter().map(|q| DQuat::from_array(*q)).collect(),
                lengths: lengths.clone(),
            })
            .collect();
        Ok(Selection { kinds, centres })
    }
}

/// A message's JSON (what goes to and from a worker).
///
/// # Panics
/// Never: the messages are plain data.
#[must_use]
pub fn to_json<T: serde::Serialize>(message: &T) -> String {
    serde_json::to_string(message).expect("plain data serialises")
}

/// A message from its JSON.
///
/// # Errors
/// Not a message of this kind (a page and a worker of different builds).
pub fn from_json<T: serde::de::DeserializeOwned>(json: &str) -> Result<T, String> {
    serde_json::from_str(json).map_err(|e| format!("a message the app cannot read: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_selection_goes_and_comes_back_exactly() {
        let q = DQuat::from_xyzw(0.1, -0.2, 0.3, 0.9) * (1.0 / 0.95_f64.sqrt());
        let selection = Selection {
            kinds: vec![
                FrameKind::Key { cluster: Some(0) },
                FrameKind::Interpolated,
                FrameKind::Reference { cluster: 0 },
                FrameKind::Key { cluster: None },
            ],
            centres: vec![Centre {
                rotations: vec![q, DQuat::IDENTITY],
                lengths: vec![0.1 + 0.2, 1.0 / 3.0],
            }],
        };
        let message = FromEngine::Selected {
            id: 7,
            selection: WireSelection::from(&selection),
            theta: Some(0.1 + 0.7),
            refined: false,
            elapsed_ms: 1.5,
        };
        let back: FromEngine = from_json(&to_json(&message)).unwrap();
        assert_eq!(back, message);
        let FromEngine::Selected { selection: s, .. } = back else {
            panic!("not a selection")
        };
        assert_eq!(s.selection().unwrap(), selection);
    }

    #[test]
    fn key_poses_go_and_come_back_exactly_with_the_missing_samples() {
        let take = TakePoses {
            names: vec!["a".to_owned(), "b".to_owned()],
            bones: vec![[0, 1]],
            frames: vec![0, 5],
            positions: vec![
                DVec3::new(0.1, 0.2, 1.0 / 3.0),
                DVec3::NAN,
                DVec3::ZERO,
                DVec3::new(-0.0, 1e-300, 7.0),
            ],
            frame_count: 9,
            rate_hz: 120.0,
            turned_from_z_up: true,
        };
        let message = FromEngine::Indexed {
            name: "t.trc".to_owned(),
            take: Ok(WireTake::from(&take)),
        };
        let back: FromEngine = from_json(&to_json(&message)).unwrap();
        let FromEngine::Indexed { take: Ok(wire), .. } = back else {
            panic!("not key poses")
        };
        let got = wire.take().unwrap();
        assert!(got.positions[1].is_nan());
        assert_eq!(got.positions[0], take.positions[0]);
        assert_eq!(
            got.positions[3].to_array().map(f64::to_bits),
            take.positions[3].to_array().map(f64::to_bits)
        );
        assert_eq!(
            (got.names, got.bones, got.frames),
            (take.names, take.bones, take.frames)
        );
    }

    #[test]
    fn a_broken_selection_is_refused_with_its_frame() {
        let wire = WireSelection {
            kinds: "K.x".to_owned(),
            clusters: vec![0],
            centres: Vec::new(),
        };
        assert_eq!(wire.selection().unwrap_err(), "frame 2: no frame kind 'x'");
        let wire = WireSelection {
            kinds: ".R".to_owned(),
            clusters: Vec::new(),
            centres: Vec::new(),
        };
        assert_eq!(
            wire.selection().unwrap_err(),
            "frame 1: no cluster in the message"
        );
    }
}
