//! `mokey sweep`: rate against error for several algorithms, as a CSV table
//! and an SVG plot (one line per algorithm), like the thesis' figures 22–29.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context as _, Result};
use mokey_core::extract::{Algorithm, Params};
use mokey_core::pipeline::{self, Request, Target};
use serde_json::json;

use crate::args::{ModeArgs, ReadArgs, parse_recovery};
use crate::input::{InputError, load, poses_of};
use crate::plot::{self, Series};
use crate::progress::ProgressLine;

/// One point of the sweep.
#[derive(Debug, Clone)]
pub struct Row {
    pub algorithm: Algorithm,
    pub target_rate: f64,
    pub keyframes: usize,
    pub reference_frames: usize,
    pub keyframe_rate: f64,
    pub mean_error_mm: f64,
    pub max_error_mm: f64,
    pub payload_bytes: usize,
    pub threshold_deg: Option<f64>,
    pub elapsed_ms: f64,
}

#[expect(clippy::too_many_arguments, reason = "the command's flags, one each")]
pub fn run(
    path: &Path,
    algorithms: &[String],
    rates: &[f64],
    recovery: &str,
    csv: Option<&Path>,
    svg: Option<&Path>,
    as_json: bool,
    mode: &ModeArgs,
    read: ReadArgs,
) -> Result<()> {
    let recovery = parse_recovery(recovery)?;
    let algorithms: Vec<Algorithm> = algorithms
        .iter()
        .map(|a| {
            Algorithm::from_name(a.trim())
                .ok_or_else(|| InputError(format!("--algorithms: unknown algorithm {a:?}")).into())
        })
        .collect::<Result<_>>()?;
    for &r in rates {
        if !(r > 0.0 && r <= 1.0) {
            return Err(InputError(format!("--rates: expected rates in (0, 1], found {r}")).into());
        }
    }
    let mut loaded = load(path, read)?;
    let (poses, mode) = poses_of(path, &mut loaded, mode)?;
    let mut rows = Vec::new();
    let mut progress = ProgressLine::new(as_json);
    let total = algorithms.len() * rates.len();
    for &algorithm in &algorithms {
        for &rate in rates {
            progress.steps("sweep point", rows.len(), total);
            let start = std::time::Instant::now();
            let request = Request {
                algorithm,
                target: Target::Rate(rate),
                params: Params::default(),
                recovery,
                refine: false,
                contact_keys: false,
                weights: mokey_core::weights::Weights::default(),
            };
            let refused =
                |e: pipeline::RequestError| InputError(format!("{}: {e}", path.display()));
            mokey_core::cost::check_cost(&poses, &request, &mokey_core::cost::Limits::default())
                .map_err(refused)?;
            let o = pipeline::run(&poses, &loaded.motion, &request).map_err(refused)?;
            rows.push(Row {
                algorithm,
                target_rate: rate,
                keyframes: o.measures.keyframes,
                reference_frames: o.measures.reference_frames,
                keyframe_rate: o.measures.keyframe_rate,
                mean_error_mm: o.measures.mean_error_mm,
                max_error_mm: o.measures.max_error_mm,
                payload_bytes: o.payload_bytes,
                threshold_deg: o.threshold_deg,
                elapsed_ms: start.elapsed().as_secs_f64() * 1e3,
            });
        }
    }
    drop(progress);
    let table = to_csv(&rows, recovery.as_str());
    if let Some(p) = csv {
        std::fs::write(p, &table).with_context(|| format!("{}: cannot write", p.display()))?;
    }
    if let Some(p) = svg {
        let title = format!(
            "{} — mean error against key-frame rate ({} recovery)",
            path.file_name()
                .map_or_else(String::new, |n| n.to_string_lossy().into_owned()),
            recovery.as_str()
        );
        std::fs::write(p, to_svg(&rows, &title))
            .with_context(|| format!("{}: cannot write", p.display()))?;
    }
    if as_json {
        let list: Vec<_> = rows
            .iter()
            .map(|r| {
                json!({
                    "algorithm": r.algorithm.as_str(), "target_rate": r.target_rate,
                    "keyframes": r.keyframes, "reference_frames": r.reference_frames,
                    "keyframe_rate": r.keyframe_rate, "mean_error_mm": r.mean_error_mm,
                    "max_error_mm": r.max_error_mm, "payload_bytes": r.payload_bytes,
                    "threshold_deg": r.threshold_deg, "elapsed_ms": r.elapsed_ms,
                })
            })
            .collect();
        outln!(
            "{}",
            json!({"frames": poses.frame_count(), "recovery": recovery.as_str(), "mode": mode.as_str(), "rows": list})
        );
    } else if csv.is_none() {
        out!("{table}");
    }
    Ok(())
}

#[must_use]
pub fn to_csv(rows: &[Row], recovery: &str) -> String {
    let mut out = String::from(
        "algorithm,recovery,target_rate,keyframes,reference_frames,keyframe_rate,mean_error_mm,max_error_mm,payload_bytes,threshold_deg,elapsed_ms\n",
    );
    for r in rows {
        let _ = writeln!(
            out,
            "{},{recovery},{},{},{},{:.6},{:.6},{:.6},{},{},{:.3}",
            r.algorithm.as_str(),
            r.target_rate,
            r.keyframes,
            r.reference_frames,
            r.keyframe_rate,
            r.mean_error_mm,
            r.max_error_mm,
            r.payload_bytes,
            r.threshold_deg
                .map_or_else(String::new, |t| format!("{t:.6}")),
            r.elapsed_ms
        );
    }
    out
}

/// Mean error (mm) against key-frame rate (%), one line per algorithm, drawn
/// by the experiments' own plotter.
#[must_use]
pub fn to_svg(rows: &[Row], title: &str) -> String {
    let mut algorithms: Vec<Algorithm> = Vec::new();
    for r in rows {
        if !algorithms.contains(&r.algorithm) {
            algorithms.push(r.algorithm);
        }
    }
    let series: Vec<Series> = algorithms
        .iter()
        .map(|a| {
            Series::new(
                a.as_str(),
                rows.iter()
                    .filter(|r| r.algorithm == *a)
                    .map(|r| (r.keyframe_rate * 100.0, r.mean_error_mm))
                    .collect(),
            )
        })
        .collect();
    plot::lines(
        &series,
        title,
        "key-frame rate (%)",
        "mean error (mm)",
        false,
        false,
    )
}
