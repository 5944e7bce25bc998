//! `mokey sweep`: rate against error for several algorithms, as a CSV table
//! and an SVG plot (one line per algorithm), like the thesis' figures 22–29.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context as _, Result};
use mokey_core::extract::{Algorithm, Params};
use mokey_core::pipeline::{self, Request, Target};
use serde_json::json;

use crate::{InputError, ModeArgs, ReadArgs, load, parse_recovery, poses_of};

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
    let mut progress = super::ProgressLine::new(as_json);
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

const COLOURS: [&str; 7] = [
    "#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#17becf",
];

/// Mean error (mm) against key-frame rate (%), one polyline per algorithm.
#[must_use]
pub fn to_svg(rows: &[Row], title: &str) -> String {
    let (w, h) = (720.0, 440.0);
    let (left, right, top, bottom) = (70.0, 150.0, 40.0, 50.0);
    let x_max = rows
        .iter()
        .map(|r| r.keyframe_rate * 100.0)
        .fold(1.0, f64::max)
        * 1.05;
    let y_max = rows
        .iter()
        .map(|r| r.mean_error_mm)
        .filter(|v| v.is_finite())
        .fold(1e-3, f64::max)
        * 1.1;
    let sx = |x: f64| left + x / x_max * (w - left - right);
    let sy = |y: f64| h - bottom - y / y_max * (h - top - bottom);
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif" font-size="12">"#
    );
    let _ = writeln!(s, r#"<rect width="{w}" height="{h}" fill="white"/>"#);
    let _ = writeln!(
        s,
        r#"<text x="{}" y="22" text-anchor="middle" font-size="14">{}</text>"#,
        w / 2.0,
        escape(title)
    );
    // Axes and ticks.
    let _ = writeln!(
        s,
        r#"<path d="M{left},{top} V{} H{}" fill="none" stroke="black"/>"#,
        h - bottom,
        w - right
    );
    for k in 0..=5 {
        let xv = x_max * f64::from(k) / 5.0;
        let yv = y_max * f64::from(k) / 5.0;
        let _ = writeln!(
            s,
            r#"<text x="{:.1}" y="{}" text-anchor="middle">{xv:.1}</text><text x="{}" y="{:.1}" text-anchor="end">{yv:.2}</text>"#,
            sx(xv),
            h - bottom + 16.0,
            left - 6.0,
            sy(yv) + 4.0
        );
    }
    let _ = writeln!(
        s,
        r#"<text x="{}" y="{}" text-anchor="middle">key-frame rate (%)</text>"#,
        (left + w - right) / 2.0,
        h - 12.0
    );
    let _ = writeln!(
        s,
        r#"<text transform="translate(18,{}) rotate(-90)" text-anchor="middle">mean error (mm)</text>"#,
        (top + h - bottom) / 2.0
    );
    let mut algorithms: Vec<Algorithm> = Vec::new();
    for r in rows {
        if !algorithms.contains(&r.algorithm) {
            algorithms.push(r.algorithm);
        }
    }
    for (i, a) in algorithms.iter().enumerate() {
        let colour = COLOURS[i % COLOURS.len()];
        let mut pts: Vec<(f64, f64)> = rows
            .iter()
            .filter(|r| r.algorithm == *a && r.mean_error_mm.is_finite())
            .map(|r| (r.keyframe_rate * 100.0, r.mean_error_mm))
            .collect();
        pts.sort_by(|p, q| p.0.total_cmp(&q.0));
        let d: Vec<String> = pts
            .iter()
            .map(|(x, y)| format!("{:.1},{:.1}", sx(*x), sy(*y)))
            .collect();
        let _ = writeln!(
            s,
            r#"<polyline points="{}" fill="none" stroke="{colour}" stroke-width="2"/>"#,
            d.join(" ")
        );
        for (x, y) in &pts {
            let _ = writeln!(
                s,
                r#"<circle cx="{:.1}" cy="{:.1}" r="3" fill="{colour}"/>"#,
                sx(*x),
                sy(*y)
            );
        }
        let ly = top + 10.0 + 18.0 * i as f64;
        let _ = writeln!(
            s,
            r#"<line x1="{}" y1="{ly}" x2="{}" y2="{ly}" stroke="{colour}" stroke-width="2"/><text x="{}" y="{}">{}</text>"#,
            w - right + 12.0,
            w - right + 32.0,
            w - right + 38.0,
            ly + 4.0,
            a.as_str()
        );
    }
    s.push_str("</svg>\n");
    s
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}
