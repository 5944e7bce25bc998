//! One entry point for every input format: bytes and a file name in, a
//! motion, its skeleton and every warning out. The command line and the app
//! both load through here, so they agree on what a file holds.

use crate::articulated::Articulated;
use crate::diagnostics::{Location, ParseError, Warning};
use crate::motion::Motion;
use crate::skeleton::{Skeleton, SkeletonError, SkeletonSource, parse_hierarchy};
use crate::trc;

/// The formats Mokey reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    Trc,
    Bvh,
    C3d,
    Htr,
}

impl Format {
    /// The format a file name says, by its extension.
    #[must_use]
    pub fn from_name(name: &str) -> Option<Self> {
        let ext = name.rsplit_once('.')?.1.to_ascii_lowercase();
        match ext.as_str() {
            "trc" => Some(Self::Trc),
            "bvh" => Some(Self::Bvh),
            "c3d" => Some(Self::C3d),
            "htr" => Some(Self::Htr),
            _ => None,
        }
    }

    /// The format the content says, for names with no known extension.
    #[must_use]
    pub fn sniff(bytes: &[u8]) -> Option<Self> {
        let head = &bytes[..bytes.len().min(64)];
        let head = head.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(head);
        let starts = |word: &[u8]| {
            head.get(..word.len())
                .is_some_and(|h| h.eq_ignore_ascii_case(word))
        };
        if starts(b"PathFileType") {
            Some(Self::Trc)
        } else if starts(b"HIERARCHY") {
            Some(Self::Bvh)
        } else if bytes[..bytes.len().min(4096)]
            .windows(8)
            .any(|w| w.eq_ignore_ascii_case(b"[header]"))
        {
            // HTR: comment lines may come first.
            Some(Self::Htr)
        } else if bytes.len() >= 512 && bytes[1] == 0x50 && bytes[0] > 0 {
            // The C3D key in the header's first word.
            Some(Self::C3d)
        } else {
            None
        }
    }

    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Trc => "trc",
            Self::Bvh => "bvh",
            Self::C3d => "c3d",
            Self::Htr => "htr",
        }
    }
}

/// What reading a file can choose.
#[derive(Clone, Copy, Debug, Default)]
pub struct LoadOptions {
    pub trc: trc::ReadOptions,
}

/// A file that could not be loaded.
#[derive(Clone, Debug, thiserror::Error)]
pub enum LoadError {
    #[error("{0}")]
    Parse(#[from] ParseError),
    #[error("hierarchy: {0}")]
    Skeleton(#[from] SkeletonError),
    #[error("{sidecar}: {error}")]
    Sidecar { sidecar: String, error: ParseError },
    #[error(
        "not a format Mokey reads (expected a .trc, .c3d, .bvh or .htr file); the file starts {start:?}"
    )]
    UnknownFormat { start: String },
    #[error("the file names no markers")]
    NoMarkers,
    #[error(
        "the skeletal mode needs joint rotations (BVH or HTR); a {format} file has positions only (use the markers mode)"
    )]
    NoRotations { format: &'static str },
}

impl LoadError {
    /// Where the problem is, when it has a place.
    #[must_use]
    pub fn location(&self) -> Option<Location> {
        match self {
            Self::Parse(e) => Some(e.location),
            _ => None,
        }
    }
}

/// A loaded motion with its tree.
#[derive(Clone, Debug)]
pub struct Loaded {
    pub format: Format,
    /// Marker or joint positions (for BVH and HTR, by forward kinematics).
    pub motion: Motion,
    pub skeleton: Skeleton,
    /// For rotation formats (BVH, HTR): the joints' local translations and
    /// rotations, for the skeletal mode; `motion` is its forward kinematics.
    pub figure: Option<Articulated>,
    pub warnings: Vec<Warning>,
}

/// Loads a file from its bytes. `sidecar` is the text of `NAME.hierarchy`
/// (for a TRC, `walk.trc.hierarchy`) when the caller found one; its tree wins
/// over one in the header.
///
/// # Errors
/// The reader's error with its place, or a hierarchy that is not a tree over
/// the markers.
pub fn load(
    file_name: &str,
    bytes: &[u8],
    sidecar: Option<(&str, &str)>,
    options: &LoadOptions,
) -> Result<Loaded, LoadError> {
    let format = Format::from_name(file_name)
        .or_else(|| Format::sniff(bytes))
        .ok_or_else(|| LoadError::UnknownFormat {
            start: String::from_utf8_lossy(&bytes[..bytes.len().min(24)]).into_owned(),
        })?;
    match format {
        Format::Trc => from_trc(trc::read(bytes, &options.trc)?, sidecar),
        Format::Bvh => {
            let file = crate::bvh::read(bytes)?;
            let skeleton = file.skeleton()?;
            Ok(Loaded {
                format,
                motion: file.to_motion(),
                skeleton,
                figure: Some(file.articulated()),
                warnings: file.warnings,
            })
        }
        Format::Htr => {
            let file = crate::htr::read(bytes)?;
            let figure = file.articulated();
            Ok(Loaded {
                format,
                motion: file.positions(&figure),
                skeleton: figure.skeleton()?,
                figure: Some(figure),
                warnings: file.warnings,
            })
        }
        Format::C3d => {
            let options = crate::c3d::ReadOptions {
                zeros_are_missing: options.trc.zeros_are_missing,
            };
            let file = crate::c3d::read(bytes, &options)?;
            from_markers(Format::C3d, file.motion, &[], file.warnings, sidecar)
        }
    }
}

/// Finishes loading a TRC that was read already (for example by feeding a
/// [`trc::Parser`] in chunks): checks it names markers and builds its tree
/// from the sidecar, the header's hierarchy, or the motion.
///
/// # Errors
/// No markers, or a hierarchy that is not a tree over the markers.
pub fn from_trc(file: trc::TrcFile, sidecar: Option<(&str, &str)>) -> Result<Loaded, LoadError> {
    from_markers(
        Format::Trc,
        file.motion,
        &file.hierarchy,
        file.warnings,
        sidecar,
    )
}

/// Marker data with its tree: from the sidecar, else the file's own
/// hierarchy, else inferred from the motion.
fn from_markers(
    format: Format,
    motion: Motion,
    hierarchy: &[crate::skeleton::HierarchyEntry],
    mut warnings: Vec<Warning>,
    sidecar: Option<(&str, &str)>,
) -> Result<Loaded, LoadError> {
    if motion.marker_count() == 0 {
        return Err(LoadError::NoMarkers);
    }
    let skeleton = if let Some((sidecar_name, text)) = sidecar {
        let entries = parse_hierarchy(text).map_err(|error| LoadError::Sidecar {
            sidecar: sidecar_name.to_owned(),
            error,
        })?;
        if !hierarchy.is_empty() {
            warnings.push(Warning::new(
                crate::diagnostics::WarningCode::Skeleton,
                format!("both the header and {sidecar_name} give a hierarchy; the sidecar is used"),
            ));
        }
        Skeleton::from_hierarchy(&motion.marker_names, &entries, SkeletonSource::Sidecar)?
    } else if !hierarchy.is_empty() {
        Skeleton::from_hierarchy(&motion.marker_names, hierarchy, SkeletonSource::Header)?
    } else {
        let (skeleton, more) = Skeleton::infer(&motion);
        warnings.extend(more);
        skeleton
    };
    Ok(Loaded {
        format,
        motion,
        skeleton,
        figure: None,
        warnings,
    })
}

/// What `mokey info` reports of a file: its counts, its tree and every
/// warning.
#[derive(Clone, Debug)]
pub struct Info {
    pub format: Format,
    pub frames: usize,
    pub markers: usize,
    pub frame_rate_hz: f64,
    pub units: crate::motion::Units,
    /// Samples with no position.
    pub missing: usize,
    pub skeleton: Skeleton,
    pub warnings: Vec<Warning>,
}

impl Info {
    /// The info of a loaded file.
    #[must_use]
    pub fn of(loaded: &Loaded) -> Self {
        let m = &loaded.motion;
        Self {
            format: loaded.format,
            frames: m.frame_count(),
            markers: m.marker_count(),
            frame_rate_hz: m.frame_rate_hz,
            units: m.units.clone(),
            missing: m.missing_count(),
            skeleton: loaded.skeleton.clone(),
            warnings: loaded.warnings.clone(),
        }
    }

    /// The info of a TRC from its [summary](trc::TrcSummary) and the lines
    /// of its [sampled rows](trc::TrcSummary::sampled_rows) (each from the
    /// row's offset on): the same as [`Info::of`] the file loaded whole,
    /// without holding its positions.
    ///
    /// # Errors
    /// As [`from_trc`], or `lines` that are not the sampled rows.
    pub fn of_summary(
        summary: trc::TrcSummary,
        lines: &[&[u8]],
        sidecar: Option<(&str, &str)>,
    ) -> Result<Self, LoadError> {
        let sampled = summary.sampled_motion(lines)?;
        let loaded = from_markers(
            Format::Trc,
            sampled,
            &summary.hierarchy,
            summary.warnings,
            sidecar,
        )?;
        Ok(Self {
            format: Format::Trc,
            frames: summary.frame_numbers.len(),
            markers: summary.marker_names.len(),
            frame_rate_hz: summary.frame_rate_hz,
            missing: summary.missing_per_marker.iter().sum(),
            units: summary.units,
            skeleton: loaded.skeleton,
            warnings: loaded.warnings,
        })
    }
}

/// What a frame is made of for extraction and recovery (SPEC §3).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// The root position and each bone's swing and length, from positions.
    Markers,
    /// The root translation and each joint's local rotation (BVH, HTR).
    Skeletal,
}

impl Mode {
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Markers => "markers",
            Self::Skeletal => "skeletal",
        }
    }

    #[must_use]
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "markers" => Some(Self::Markers),
            "skeletal" => Some(Self::Skeletal),
            _ => None,
        }
    }
}

impl Loaded {
    /// The mode used when none is asked for: skeletal for rotation data,
    /// markers otherwise.
    #[must_use]
    pub fn default_mode(&self) -> Mode {
        if self.figure.is_some() {
            Mode::Skeletal
        } else {
            Mode::Markers
        }
    }

    /// The pose sequence in `mode` (or the default), and any warning that
    /// the mode has about this file.
    ///
    /// # Errors
    /// The skeletal mode asked of marker data, which has no rotations.
    pub fn poses(
        &self,
        mode: Option<Mode>,
    ) -> Result<(crate::pose::Poses, Mode, Vec<Warning>), LoadError> {
        let mode = mode.unwrap_or_else(|| self.default_mode());
        match (mode, &self.figure) {
            (Mode::Markers, _) => Ok((
                crate::pose::Poses::from_markers(&self.motion, &self.skeleton),
                mode,
                Vec::new(),
            )),
            (Mode::Skeletal, Some(figure)) => {
                let mut poses = crate::pose::Poses::from_articulated(figure)?;
                // Where the file had no data (HTR's no-data mark), the
                // measures and the outputs follow the file, not the held
                // values the representation uses.
                if self.motion.missing_count() > 0 {
                    poses.measure_against(&self.motion);
                }
                let off = figure.off_axis_joints();
                let warnings = if off.is_empty() {
                    Vec::new()
                } else {
                    let names: Vec<&str> = off.iter().map(|&i| figure.names[i].as_str()).collect();
                    vec![Warning::new(
                        crate::diagnostics::WarningCode::Skeleton,
                        format!(
                            "{} joints translate off their rest direction ({}); the skeletal mode keeps their length, not their direction, so even all frames as key frames leave an error",
                            off.len(),
                            names.join(", ")
                        ),
                    )]
                };
                Ok((poses, mode, warnings))
            }
            (Mode::Skeletal, None) => Err(LoadError::NoRotations {
                format: self.format.as_str(),
            }),
        }
    }
}
