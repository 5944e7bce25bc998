//! A captured motion: marker trajectories sampled at a fixed rate.
//!
//! Missing samples are kept as missing (all three coordinates NaN), never
//! turned into zeros and never dropped; `is_present` tells them apart.

use std::sync::Arc;

use glam::DVec3;

use crate::diagnostics::{Warning, WarningCode};

/// Length units of the positions, as the file wrote them.
#[derive(Clone, Debug, PartialEq)]
pub struct Units {
    /// The unit as written, trimmed (`mm`, `m`, `cm`, …).
    pub name: String,
}

impl Units {
    #[must_use]
    pub fn new(name: impl Into<String>) -> Self {
        Self { name: name.into() }
    }

    /// Metres per unit, for the units that mocap software writes; `None` for
    /// anything else.
    #[must_use]
    pub fn metres_per_unit(&self) -> Option<f64> {
        match self.name.to_ascii_lowercase().as_str() {
            "mm" | "millimeter" | "millimeters" | "millimetre" | "millimetres" => Some(1e-3),
            "cm" | "centimeter" | "centimeters" | "centimetre" | "centimetres" => Some(1e-2),
            "dm" => Some(1e-1),
            "m" | "meter" | "meters" | "metre" | "metres" => Some(1.0),
            "in" | "inch" | "inches" => Some(0.0254),
            "ft" | "feet" | "foot" => Some(0.3048),
            _ => None,
        }
    }
}

/// The TRC header values that do not follow from the data itself, kept so a
/// file written back says what the original said.
#[derive(Clone, Debug, PartialEq)]
pub struct TrcHeaderInfo {
    /// `PathFileType` version (4 in most files, 3 in old ones).
    pub path_file_type: String,
    /// The file name written on the first line.
    pub source_name: String,
    pub camera_rate_hz: Option<f64>,
    pub orig_data_rate_hz: Option<f64>,
    pub orig_data_start_frame: Option<i64>,
    pub orig_num_frames: Option<i64>,
}

impl Default for TrcHeaderInfo {
    fn default() -> Self {
        Self {
            path_file_type: "4".to_owned(),
            source_name: String::new(),
            camera_rate_hz: None,
            orig_data_rate_hz: None,
            orig_data_start_frame: None,
            orig_num_frames: None,
        }
    }
}

/// Marker positions over time.
///
/// Positions are stored frame-major: `positions[frame * marker_count + marker]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Motion {
    pub marker_names: Vec<String>,
    pub frame_rate_hz: f64,
    pub units: Units,
    /// The frame number column as written (it may start anywhere).
    pub frame_numbers: Vec<i64>,
    /// The time column as written, in seconds.
    pub times_secs: Vec<f64>,
    /// Shared, so that the representation built on the motion keeps the
    /// file's positions (what errors are measured against) without a copy.
    positions: Arc<Vec<DVec3>>,
    /// Missing samples per marker, counted once (the motion is immutable).
    missing_per_marker: Vec<usize>,
    pub trc_header: TrcHeaderInfo,
}

/// The value that stands for a missing sample.
pub const MISSING: DVec3 = DVec3::splat(f64::NAN);

impl Motion {
    /// A motion from its parts.
    ///
    /// # Panics
    /// If `positions.len() != frame_numbers.len() * marker_names.len()` or the
    /// frame and time columns differ in length: that is a programming error.
    #[must_use]
    pub fn new(
        marker_names: Vec<String>,
        frame_rate_hz: f64,
        units: Units,
        frame_numbers: Vec<i64>,
        times_secs: Vec<f64>,
        positions: Vec<DVec3>,
    ) -> Self {
        let markers = marker_names.len();
        let mut missing = vec![0; markers];
        if markers > 0 {
            for frame in positions.chunks_exact(markers) {
                for (count, p) in missing.iter_mut().zip(frame) {
                    *count += usize::from(!is_present(*p));
                }
            }
        }
        Self::counted(
            marker_names,
            frame_rate_hz,
            units,
            frame_numbers,
            times_secs,
            positions,
            missing,
        )
    }

    /// [`Motion::new`] with the missing samples per marker already counted
    /// (by a reader, as it went).
    pub(crate) fn counted(
        marker_names: Vec<String>,
        frame_rate_hz: f64,
        units: Units,
        frame_numbers: Vec<i64>,
        times_secs: Vec<f64>,
        positions: Vec<DVec3>,
        missing_per_marker: Vec<usize>,
    ) -> Self {
        assert_eq!(frame_numbers.len(), times_secs.len(), "frames and times");
        assert_eq!(
            missing_per_marker.len(),
            marker_names.len(),
            "counts per marker"
        );
        assert_eq!(
            positions.len(),
            frame_numbers.len() * marker_names.len(),
            "positions must be frames × markers"
        );
        Self {
            marker_names,
            frame_rate_hz,
            units,
            frame_numbers,
            times_secs,
            positions: Arc::new(positions),
            missing_per_marker,
            trc_header: TrcHeaderInfo::default(),
        }
    }

    /// This motion (names, rate, units, frames, times, TRC header) with
    /// other positions: a recovery, or the same samples with some blanked.
    ///
    /// # Panics
    /// If `positions` is not frames × markers long.
    #[must_use]
    pub fn with_positions(&self, positions: Vec<DVec3>) -> Self {
        let mut m = Self::new(
            self.marker_names.clone(),
            self.frame_rate_hz,
            self.units.clone(),
            self.frame_numbers.clone(),
            self.times_secs.clone(),
            positions,
        );
        m.trc_header = self.trc_header.clone();
        m
    }

    #[must_use]
    pub fn frame_count(&self) -> usize {
        self.frame_numbers.len()
    }

    #[must_use]
    pub fn marker_count(&self) -> usize {
        self.marker_names.len()
    }

    /// All positions of one frame, one per marker; missing ones are NaN.
    #[must_use]
    pub fn frame(&self, frame: usize) -> &[DVec3] {
        let n = self.marker_count();
        &self.positions[frame * n..(frame + 1) * n]
    }

    /// The position of `marker` in `frame`, or `None` where it is missing.
    #[must_use]
    pub fn position(&self, frame: usize, marker: usize) -> Option<DVec3> {
        let p = self.positions[frame * self.marker_count() + marker];
        is_present(p).then_some(p)
    }

    /// Every position, frame-major; missing ones are NaN.
    #[must_use]
    pub fn positions(&self) -> &[DVec3] {
        &self.positions
    }

    /// Every position, shared rather than copied.
    #[must_use]
    pub(crate) fn shared_positions(&self) -> Arc<Vec<DVec3>> {
        Arc::clone(&self.positions)
    }

    /// The number of (frame, marker) samples with no position.
    #[must_use]
    pub fn missing_count(&self) -> usize {
        self.missing_per_marker.iter().sum()
    }

    /// Missing samples of each marker.
    #[must_use]
    pub fn missing_per_marker(&self) -> &[usize] {
        &self.missing_per_marker
    }

    /// The index of a marker by name.
    #[must_use]
    pub fn marker_index(&self, name: &str) -> Option<usize> {
        self.marker_names.iter().position(|n| n == name)
    }
}

/// Whether a stored position is a real sample (not the missing marker): all
/// three coordinates finite. Readers store a sample with any coordinate
/// missing as missing whole, so one NaN never travels alone.
#[must_use]
#[inline]
pub fn is_present(p: DVec3) -> bool {
    // x·0 is 0 (or −0) for a finite x and NaN for NaN or ±∞: one compare
    // for the three, without a branch per coordinate in the hot loops.
    p.x * 0.0 + p.y * 0.0 + p.z * 0.0 == 0.0
}

/// The warnings about gaps every marker reader gives: how many samples have
/// no position and in which markers most, and the markers never seen.
pub(crate) fn missing_warnings(motion: &Motion) -> Vec<Warning> {
    missing_warnings_of(
        &motion.marker_names,
        motion.frame_count(),
        motion.missing_per_marker(),
    )
}

/// [`missing_warnings`] from the counts alone: the names, the frames and the
/// missing samples per marker.
pub(crate) fn missing_warnings_of(
    names: &[String],
    frames: usize,
    per_marker: &[usize],
) -> Vec<Warning> {
    let mut out = Vec::new();
    let markers = names.len();
    if markers == 0 || frames == 0 {
        return out;
    }
    let total: usize = per_marker.iter().sum();
    if total == 0 {
        return out;
    }
    let empty: Vec<&str> = per_marker
        .iter()
        .enumerate()
        .filter(|(_, c)| **c == frames)
        .map(|(m, _)| names[m].as_str())
        .collect();
    let mut worst: Vec<(usize, usize)> = per_marker
        .iter()
        .copied()
        .enumerate()
        .filter(|(_, c)| *c > 0)
        .collect();
    worst.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
    let listed: Vec<String> = worst
        .iter()
        .take(5)
        .map(|(m, c)| format!("{} {:.1}%", names[*m], 100.0 * *c as f64 / frames as f64))
        .collect();
    out.push(Warning::new(
        WarningCode::MissingSamples,
        format!(
            "{total} of {} samples ({:.1}%) have no position, in {} of {markers} markers; most gaps: {}",
            frames * markers,
            100.0 * total as f64 / (frames * markers) as f64,
            worst.len(),
            listed.join(", ")
        ),
    ));
    if !empty.is_empty() {
        out.push(Warning::new(
            WarningCode::EmptyMarker,
            format!(
                "{} markers have no position in any frame: {}",
                empty.len(),
                empty.join(", ")
            ),
        ));
    }
    out
}
