//! Measures of a recovery (thesis §10.2, SPEC §9), with where the worst
//! error happened (as ACL's `track_error` does).

use glam::DVec3;

use crate::motion::is_present;
use crate::pose::Poses;

/// Error of one recovered frame: the mean over the markers the file has in
/// that frame of the distance to the original, in mm; `None` if the file has
/// no marker in that frame.
#[must_use]
#[inline]
pub fn frame_error_mm(poses: &Poses, frame: usize, recovered: &[DVec3]) -> Option<f64> {
    frame_error_with(poses, frame, recovered, |_, _| {})
}

/// How a frame's error is taken from its markers' distances.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Norm {
    /// The worst marker (or joint) of the frame: what production key
    /// reducers bound (ozz, gltfpack, Unity, Unreal).
    #[default]
    Worst,
    /// The mean over the frame's markers (the thesis' frame error).
    Mean,
}

impl Norm {
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Worst => "worst",
            Self::Mean => "mean",
        }
    }

    #[must_use]
    pub fn from_name(name: &str) -> Option<Self> {
        [Self::Worst, Self::Mean]
            .into_iter()
            .find(|n| n.as_str() == name)
    }
}

/// A recovered frame's error under `norm` (mm); `None` if the file has no
/// marker in that frame.
#[must_use]
#[inline]
pub fn frame_error_norm(
    poses: &Poses,
    frame: usize,
    recovered: &[DVec3],
    norm: Norm,
) -> Option<f64> {
    match norm {
        Norm::Mean => frame_error_mm(poses, frame, recovered),
        Norm::Worst => {
            let mut worst = f64::NEG_INFINITY;
            frame_error_with(poses, frame, recovered, |_, d| worst = worst.max(d))?;
            Some(worst * poses.mm_per_unit())
        }
    }
}

/// A frame's error as a tolerance reads it: under `norm`, each marker's
/// (or joint's) distance multiplied by its weight (`weights`, per node;
/// empty: every weight 1). Under the worst norm a weight w holds its
/// marker to the tolerance / w; 0 leaves it out; the mean is the weighted
/// mean.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameNorm<'a> {
    pub norm: Norm,
    pub weights: &'a [f64],
}

impl<'a> FrameNorm<'a> {
    /// Every weight 1.
    #[must_use]
    pub const fn plain(norm: Norm) -> Self {
        Self { norm, weights: &[] }
    }

    /// The recovered frame's error (mm); `None` if the file has no marker
    /// in that frame (or, for the mean, none with a weight).
    #[must_use]
    #[inline]
    pub fn error(&self, poses: &Poses, frame: usize, recovered: &[DVec3]) -> Option<f64> {
        if self.weights.is_empty() {
            return frame_error_norm(poses, frame, recovered, self.norm);
        }
        let (mut worst, mut sum, mut total) = (f64::NEG_INFINITY, 0.0, 0.0);
        frame_error_with(poses, frame, recovered, |m, d| {
            let w = self.weights.get(m).copied().unwrap_or(1.0);
            worst = worst.max(w * d);
            sum += w * d;
            total += w;
        })?;
        let mm = poses.mm_per_unit();
        match self.norm {
            Norm::Worst => Some(worst * mm),
            Norm::Mean => (total > 0.0).then(|| sum / total * mm),
        }
    }
}

/// [`frame_error_mm`], handing `each` every sample's marker and distance
/// (file units) on the way, so callers need not take them again.
#[inline]
fn frame_error_with(
    poses: &Poses,
    frame: usize,
    recovered: &[DVec3],
    mut each: impl FnMut(usize, f64),
) -> Option<f64> {
    let original = poses.original(frame);
    let mut sum = 0.0;
    let mut count = 0usize;
    for (m, (o, r)) in original.iter().zip(recovered).enumerate() {
        if is_present(*o) {
            let d = o.distance(*r);
            each(m, d);
            sum += d;
            count += 1;
        }
    }
    (count > 0).then(|| sum / count as f64 * poses.mm_per_unit())
}

/// The worst single sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WorstSample {
    pub frame: usize,
    pub marker: usize,
    pub error_mm: f64,
}

/// How good a recovery is.
#[derive(Clone, Debug, PartialEq)]
pub struct Measures {
    pub frames: usize,
    pub keyframes: usize,
    pub reference_frames: usize,
    /// Key frames / frames.
    pub keyframe_rate: f64,
    /// Mean of per-frame errors (frames with no marker left out), mm;
    /// NaN when no sample could be measured (see [`Measures::measured`]).
    pub mean_error_mm: f64,
    /// The largest per-frame error, mm, and its frame; NaN when nothing
    /// was measured.
    pub max_error_mm: f64,
    pub max_error_frame: usize,
    /// The single (frame, marker) sample furthest from the original.
    pub worst: Option<WorstSample>,
    /// Per-frame error, mm; NaN where the file has no marker.
    pub per_frame_mm: Vec<f64>,
    /// Frames with no marker at all, left out of the means.
    pub frames_without_markers: usize,
    /// Sum of per-frame errors, mm (what the optimum minimises).
    pub total_error_mm: f64,
    /// (frame, marker) samples measured: those the source has.
    pub measured_samples: usize,
    /// Per marker: the mean distance over the samples the source has, mm;
    /// NaN for a marker the source never has.
    pub per_marker_mm: Vec<f64>,
    /// Per marker: how many of its samples were measured.
    pub per_marker_samples: Vec<usize>,
}

impl Measures {
    /// Whether any sample was measured; when none was (a take with no
    /// position at all), the mean and max are NaN, never 0.
    #[must_use]
    pub fn measured(&self) -> bool {
        self.measured_samples > 0
    }

    /// The mean error, `None` when nothing was measured.
    #[must_use]
    pub fn mean_error(&self) -> Option<f64> {
        self.measured().then_some(self.mean_error_mm)
    }
}

/// Measures a recovered motion against the file.
#[must_use]
pub fn measure(
    poses: &Poses,
    recovered: &[DVec3],
    keyframes: usize,
    reference_frames: usize,
) -> Measures {
    let n = poses.node_count();
    let mut tally = Tally::new(poses);
    for f in 0..poses.frame_count() {
        tally.push(f, &recovered[f * n..(f + 1) * n]);
    }
    tally.finish(keyframes, reference_frames)
}

/// [`measure`] a frame at a time, as recovery writes them (frames in
/// order, from the first): the same sums in the same order.
#[derive(Debug)]
pub struct Tally<'a> {
    poses: &'a Poses,
    per_frame: Vec<f64>,
    total: f64,
    counted: usize,
    max: f64,
    max_frame: usize,
    worst: Option<WorstSample>,
    /// Per marker: the sum of distances (file units).
    marker_sums: Vec<f64>,
}

impl<'a> Tally<'a> {
    #[must_use]
    pub fn new(poses: &'a Poses) -> Self {
        Self {
            poses,
            per_frame: Vec::with_capacity(poses.frame_count()),
            total: 0.0,
            counted: 0,
            max: 0.0,
            max_frame: 0,
            worst: None,
            marker_sums: vec![0.0; poses.node_count()],
        }
    }

    /// Frame `f`'s recovered positions (its first `node_count` values);
    /// `f` is the number of frames pushed so far.
    ///
    /// # Panics
    /// If frames come out of order.
    pub fn push(&mut self, f: usize, recovered: &[DVec3]) {
        assert_eq!(f, self.per_frame.len(), "frames are measured in order");
        let unit = self.poses.mm_per_unit();
        // frame_error_with's sum, in the same order, with each marker's own
        // sum and the worst sample taken on the way.
        let mut sum = 0.0;
        let mut count = 0usize;
        let original = self.poses.original(f);
        let n = original.len();
        // Equal lengths, so the indexing below needs no checks.
        let (recovered, sums) = (&recovered[..n], &mut self.marker_sums[..n]);
        for m in 0..n {
            let o = original[m];
            if is_present(o) {
                let d = o.distance(recovered[m]);
                sum += d;
                count += 1;
                sums[m] += d;
                let d = d * unit;
                if self.worst.is_none_or(|w| d > w.error_mm) {
                    self.worst = Some(WorstSample {
                        frame: f,
                        marker: m,
                        error_mm: d,
                    });
                }
            }
        }
        let e = (count > 0).then(|| sum / count as f64 * unit);
        match e {
            Some(e) => {
                self.total += e;
                self.counted += 1;
                if e > self.max {
                    self.max = e;
                    self.max_frame = f;
                }
                self.per_frame.push(e);
            }
            None => self.per_frame.push(f64::NAN),
        }
    }

    /// The measures of the frames pushed, with the selection's counts.
    ///
    /// # Panics
    /// If not every frame was pushed.
    #[must_use]
    pub fn finish(self, keyframes: usize, reference_frames: usize) -> Measures {
        let frames = self.poses.frame_count();
        assert_eq!(self.per_frame.len(), frames, "every frame is measured");
        let unit = self.poses.mm_per_unit();
        // Each marker is measured wherever the file has it.
        let per_marker_samples: Vec<usize> = self
            .poses
            .missing_per_node()
            .iter()
            .map(|m| frames - m)
            .collect();
        let per_marker_mm = self
            .marker_sums
            .iter()
            .zip(&per_marker_samples)
            .map(
                |(&s, &n)| {
                    if n > 0 { s / n as f64 * unit } else { f64::NAN }
                },
            )
            .collect();
        let measured_samples = per_marker_samples.iter().sum();
        Measures {
            frames,
            keyframes,
            reference_frames,
            keyframe_rate: keyframes as f64 / frames.max(1) as f64,
            mean_error_mm: if self.counted > 0 {
                self.total / self.counted as f64
            } else {
                f64::NAN
            },
            max_error_mm: if self.counted > 0 { self.max } else { f64::NAN },
            max_error_frame: self.max_frame,
            worst: self.worst,
            per_frame_mm: self.per_frame,
            frames_without_markers: frames - self.counted,
            total_error_mm: self.total,
            measured_samples,
            per_marker_mm,
            per_marker_samples,
        }
    }
}
