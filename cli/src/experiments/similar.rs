//! Takes compared by their key poses (thesis §7.1.4, issue 28): every
//! fixture with a motion label (`tests/fixtures/labels.tsv`, assigned from
//! the provenance) is a query against all the others, leave-one-out; is
//! its nearest take of the same motion? By key poses (`mokey similar`, at
//! several θ) and by the frame-by-frame baseline (dynamic time warping of
//! the frames at 10 Hz), with the time each takes.

use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

use anyhow::{Context as _, Result};
use mokey_core::similar::{self, Comparison, TakePoses};

use crate::plot;

/// The thresholds the key poses are tried at; [`similar::THETA_DEG`] is
/// the index's.
const THETAS: [f64; 5] = [2.0, 4.0, 8.0, 16.0, 32.0];

/// One labelled take.
struct Labelled {
    file: String,
    label: String,
    /// The recording it shares with another file, if any.
    recording: Option<String>,
    frames: usize,
    /// Key poses per θ of [`THETAS`].
    keys: Vec<TakePoses>,
    /// Seconds to find them, per θ.
    key_seconds: Vec<f64>,
    /// The frames at [`similar::DTW_HZ`].
    sampled: TakePoses,
}

/// One leave-one-out run of a measure.
pub(super) struct Run {
    pub(super) name: String,
    /// The mean pose count of a take.
    pub(super) mean_poses: f64,
    /// Queries whose nearest comparable take has their label.
    pub(super) correct: usize,
    /// Queries with a take of their label they can be compared with.
    pub(super) answerable: usize,
    /// Queries with any take they can be compared with.
    pub(super) comparable: usize,
    /// Milliseconds for one query against all the other takes.
    pub(super) ms_per_query: f64,
    /// Per query: the nearest take's index and the distance.
    nearest: Vec<Option<(usize, f64)>>,
}

/// The experiment's results.
pub(super) struct Retrieval {
    takes: Vec<Labelled>,
    /// One per θ, then the baseline.
    pub(super) runs: Vec<Run>,
    /// Seconds to index every take at [`similar::THETA_DEG`].
    index_seconds: f64,
}

pub(super) fn measure(fixtures: &Path) -> Result<Retrieval> {
    let list = fixtures.join("labels.tsv");
    let text = std::fs::read_to_string(&list)
        .with_context(|| format!("{}: cannot read", list.display()))?;
    let mut takes = Vec::new();
    for (n, line) in text.lines().enumerate() {
        if line.starts_with('#') || line.trim().is_empty() {
            continue;
        }
        let fields: Vec<&str> = line.split('\t').collect();
        let [file, label, recording, ..] = fields[..] else {
            anyhow::bail!(
                "{}: line {}: expected file, label, recording",
                list.display(),
                n + 1
            );
        };
        takes.push(labelled(fixtures, file, label, recording)?);
    }
    let at = THETAS
        .iter()
        .position(|&t| t == similar::THETA_DEG)
        .context("the index's θ is among the report's")?;
    let index_seconds = takes.iter().map(|t| t.key_seconds[at]).sum();
    let mut runs = Vec::new();
    for (k, theta) in THETAS.iter().enumerate() {
        let poses: Vec<&TakePoses> = takes.iter().map(|t| &t.keys[k]).collect();
        runs.push(leave_one_out(
            &format!("key poses, θ = {theta}°"),
            &takes,
            &poses,
            similar::compare,
        ));
    }
    let frames: Vec<&TakePoses> = takes.iter().map(|t| &t.sampled).collect();
    runs.push(leave_one_out(
        &format!("frames at {} Hz, DTW", similar::DTW_HZ),
        &takes,
        &frames,
        similar::dtw,
    ));
    Ok(Retrieval {
        takes,
        runs,
        index_seconds,
    })
}

fn labelled(fixtures: &Path, file: &str, label: &str, recording: &str) -> Result<Labelled> {
    let path = fixtures.join(file);
    let bytes = std::fs::read(&path).with_context(|| format!("{}: cannot read", path.display()))?;
    let loaded = mokey_core::load(file, &bytes, None, &mokey_core::LoadOptions::default())
        .with_context(|| format!("{}", path.display()))?;
    let (poses, _, _) = loaded
        .poses(None)
        .with_context(|| format!("{}", path.display()))?;
    let mut keys = Vec::new();
    let mut key_seconds = Vec::new();
    for theta in THETAS {
        let start = Instant::now();
        keys.push(similar::key_poses_at(&poses, theta));
        key_seconds.push(start.elapsed().as_secs_f64());
    }
    Ok(Labelled {
        file: file.to_owned(),
        label: label.to_owned(),
        recording: (recording != "-").then(|| recording.to_owned()),
        frames: poses.frame_count(),
        keys,
        key_seconds,
        sampled: similar::sampled_frames(&poses, similar::DTW_HZ),
    })
}

fn leave_one_out(
    name: &str,
    takes: &[Labelled],
    poses: &[&TakePoses],
    measure: fn(&TakePoses, &TakePoses) -> Comparison,
) -> Run {
    let (mut correct, mut answerable, mut comparable) = (0, 0, 0);
    let mut nearest = Vec::new();
    let start = Instant::now();
    for (q, query) in takes.iter().enumerate() {
        let mut best: Option<(usize, f64)> = None;
        let mut same_label_comparable = false;
        for (c, other) in takes.iter().enumerate() {
            let same_recording = query.recording.is_some() && query.recording == other.recording;
            if c == q || same_recording {
                continue;
            }
            let Some(d) = measure(poses[q], poses[c]).distance_deg else {
                continue;
            };
            same_label_comparable |= other.label == query.label;
            if best.is_none_or(|(_, b)| d < b) {
                best = Some((c, d));
            }
        }
        comparable += usize::from(best.is_some());
        answerable += usize::from(same_label_comparable);
        correct += usize::from(best.is_some_and(|(c, _)| takes[c].label == query.label));
        nearest.push(best);
    }
    let seconds = start.elapsed().as_secs_f64();
    Run {
        name: name.to_owned(),
        mean_poses: poses.iter().map(|p| p.pose_count() as f64).sum::<f64>() / poses.len() as f64,
        correct,
        answerable,
        comparable,
        ms_per_query: seconds * 1e3 / takes.len() as f64,
        nearest,
    }
}

pub(super) fn section(md: &mut String, r: &Retrieval, out: &Path) -> Result<()> {
    let n = r.takes.len();
    let frames: usize = r.takes.iter().map(|t| t.frames).sum();
    let _ = writeln!(md, "\n## Similar takes, by their key poses\n");
    let _ = writeln!(
        md,
        "Every fixture whose motion its provenance states ({n} takes, {frames} frames; the labels are data, `tests/fixtures/labels.tsv`) is a query against all the others, leave-one-out (a file holding the same recording as the query is left out too): is the nearest take one of the same motion? Two takes are compared on the bones they share by name (either take's bones whose two ends both name; case, subject prefix and punctuation ignored), a pose pair by the mean angle between those bones after the best turn about the vertical; takes sharing fewer than {} bones are not compared. By key poses (`mokey similar`: Cluster 1 with each centre held at its key frame, the symmetric mean of nearest-pose distances) at several θ, and by the frame-by-frame baseline: dynamic time warping of the frames at {} Hz with the same pose distance. \"Answerable\" queries have a take of their motion they can be compared with; the others cannot be right by any measure on these names. Time is one query against the other {} takes; indexing every take at θ = {}° took {:.0} ms.\n",
        similar::MIN_SHARED_BONES,
        similar::DTW_HZ,
        n - 1,
        similar::THETA_DEG,
        r.index_seconds * 1e3,
    );
    let _ = writeln!(
        md,
        "| measure | poses per take (mean) | right / answerable | right / compared | ms per query |\n| --- | --- | --- | --- | --- |"
    );
    for run in &r.runs {
        let _ = writeln!(
            md,
            "| {} | {:.1} | {} / {} ({:.0} %) | {} / {} | {:.2} |",
            run.name,
            run.mean_poses,
            run.correct,
            run.answerable,
            100.0 * run.correct as f64 / run.answerable.max(1) as f64,
            run.correct,
            run.comparable,
            run.ms_per_query,
        );
    }
    let keys = THETAS
        .iter()
        .position(|&t| t == similar::THETA_DEG)
        .context("the index's θ is among the report's")?;
    let dtw = r.runs.len() - 1;
    let _ = writeln!(
        md,
        "\nEach query's nearest take at θ = {}° and by DTW (distance in degrees; — where no take can be compared):\n",
        similar::THETA_DEG
    );
    let _ = writeln!(
        md,
        "| query | motion | key poses | nearest by key poses | nearest by DTW |\n| --- | --- | --- | --- | --- |"
    );
    let cell = |best: Option<(usize, f64)>, label: &str| {
        best.map_or_else(
            || "—".to_owned(),
            |(c, d)| {
                let t = &r.takes[c];
                let mark = if t.label == label { "" } else { " ✗" };
                format!("`{}` ({}, {d:.1}°){mark}", t.file, t.label)
            },
        )
    };
    for (q, t) in r.takes.iter().enumerate() {
        let _ = writeln!(
            md,
            "| `{}` | {} | {} | {} | {} |",
            t.file,
            t.label,
            t.keys[keys].pose_count(),
            cell(r.runs[keys].nearest[q], &t.label),
            cell(r.runs[dtw].nearest[q], &t.label),
        );
    }
    let accuracy = |run: &Run| 100.0 * run.correct as f64 / run.answerable.max(1) as f64;
    let series = [
        plot::Series::new(
            "key poses",
            THETAS
                .iter()
                .zip(&r.runs)
                .map(|(&t, run)| (t, accuracy(run)))
                .collect(),
        ),
        plot::Series::new(
            "frames, DTW",
            vec![
                (THETAS[0], accuracy(&r.runs[dtw])),
                (THETAS[THETAS.len() - 1], accuracy(&r.runs[dtw])),
            ],
        ),
    ];
    let svg = plot::lines(
        &series,
        "Leave-one-out nearest take of the same motion",
        "θ of the key poses (degrees, log)",
        "right / answerable (%)",
        true,
        false,
    );
    let path = out.join("similar.svg");
    std::fs::write(&path, svg).with_context(|| format!("{}: cannot write", path.display()))?;
    let _ = writeln!(md, "\n![retrieval accuracy against θ](similar.svg)");
    Ok(())
}
