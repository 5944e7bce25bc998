//! `mokey batch`: extract over a whole library. Every capture under the
//! folders given (and the files given), on every core, one CSV row per
//! file; a file that cannot be read or run gives its error in its row and
//! the run goes on. Each worker holds one file at a time, so memory is
//! bounded by the largest files being worked on, not by the folder.

use std::collections::HashMap;
use std::fmt::Write as _;
use std::io::IsTerminal as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use anyhow::{Context as _, Result};
use mokey_core::pipeline::Request;
use rayon::prelude::*;
use serde_json::json;

use crate::args::{ModeArgs, ReadArgs};
use crate::commands::extract::outcome;
use crate::input::{InputError, load};
use crate::warnings::measure_warnings;

/// The extensions a library's captures have.
const EXTENSIONS: [&str; 4] = ["trc", "c3d", "bvh", "htr"];

/// What `batch` was asked.
pub(crate) struct Batch<'a> {
    pub(crate) paths: &'a [PathBuf],
    pub(crate) request: Request,
    pub(crate) csv: &'a Path,
    pub(crate) out_dir: Option<&'a Path>,
    pub(crate) jobs: Option<usize>,
    pub(crate) json: bool,
    pub(crate) mode: &'a ModeArgs,
    pub(crate) read: ReadArgs,
    pub(crate) limits: mokey_core::cost::Limits,
}

/// A file to run: where it is and the name its outputs take (its path
/// under the folder it was found in).
pub(crate) struct Job {
    pub(crate) path: PathBuf,
    name: PathBuf,
}

/// One file's row.
struct Row {
    path: String,
    format: String,
    mode: String,
    frames: Option<usize>,
    nodes: Option<usize>,
    keyframes: Option<usize>,
    keyframe_rate: Option<f64>,
    mean_error_mm: Option<f64>,
    max_error_mm: Option<f64>,
    worst_sample_mm: Option<f64>,
    payload_bytes: Option<usize>,
    raw_bytes: Option<usize>,
    elapsed_ms: f64,
    warnings: Vec<String>,
    error: Option<String>,
}

pub(crate) fn run(batch: &Batch<'_>) -> Result<()> {
    let jobs = collect(batch.paths)?;
    if let Some(dir) = batch.out_dir {
        refuse_collisions(&jobs)?;
        std::fs::create_dir_all(dir)
            .with_context(|| format!("{}: cannot create", dir.display()))?;
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(batch.jobs.unwrap_or(0))
        .build()
        .context("cannot start the worker threads")?;
    let total = jobs.len();
    let done = AtomicUsize::new(0);
    let terminal = !batch.json && std::io::stderr().is_terminal();
    let start = Instant::now();
    // In the files' order, whatever order they finish in.
    let rows: Vec<Row> = pool.install(|| {
        jobs.par_iter()
            .map(|job| {
                let row = one(batch, job);
                let n = done.fetch_add(1, Ordering::Relaxed) + 1;
                if terminal {
                    eprint!("\rmokey batch: {n}/{total} files");
                }
                row
            })
            .collect()
    });
    let seconds = start.elapsed().as_secs_f64();
    if terminal {
        eprintln!();
    }
    std::fs::write(batch.csv, to_csv(&rows))
        .with_context(|| format!("{}: cannot write", batch.csv.display()))?;
    let failed = rows.iter().filter(|r| r.error.is_some()).count();
    let frames: usize = rows.iter().filter_map(|r| r.frames).sum();
    let threads = pool.current_num_threads();
    if batch.json {
        outln!(
            "{}",
            json!({
                "files": total,
                "failed": failed,
                "frames": frames,
                "threads": threads,
                "seconds": seconds,
                "frames_per_second": frames as f64 / seconds.max(1e-9),
                "csv": batch.csv.display().to_string(),
            })
        );
    } else {
        outln!(
            "{total} files ({failed} failed), {frames} frames in {seconds:.2} s on {threads} threads ({:.0} frames/s): {}",
            frames as f64 / seconds.max(1e-9),
            batch.csv.display()
        );
    }
    Ok(())
}

/// The captures under `paths` (folders searched recursively, by extension),
/// and the files given, each once, in path order.
pub(crate) fn collect(paths: &[PathBuf]) -> Result<Vec<Job>> {
    let mut jobs = Vec::new();
    for root in paths {
        let meta = std::fs::metadata(root)
            .map_err(|e| InputError(format!("{}: cannot read: {e}", root.display())))?;
        if meta.is_dir() {
            let mut found = Vec::new();
            walk(root, &mut found)?;
            found.sort();
            for path in found {
                let name = path
                    .strip_prefix(root)
                    .map_or_else(|_| path.clone(), Path::to_path_buf);
                jobs.push(Job { path, name });
            }
        } else {
            let name = root.file_name().map_or_else(|| root.clone(), PathBuf::from);
            jobs.push(Job {
                path: root.clone(),
                name,
            });
        }
    }
    Ok(jobs)
}

fn walk(dir: &Path, out: &mut Vec<PathBuf>) -> Result<()> {
    let entries = std::fs::read_dir(dir)
        .map_err(|e| InputError(format!("{}: cannot read: {e}", dir.display())))?;
    for entry in entries {
        let entry =
            entry.map_err(|e| InputError(format!("{}: cannot read: {e}", dir.display())))?;
        let path = entry.path();
        let kind = entry
            .file_type()
            .map_err(|e| InputError(format!("{}: cannot read: {e}", path.display())))?;
        if kind.is_dir() {
            walk(&path, out)?;
        } else if path
            .extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| EXTENSIONS.contains(&e.to_ascii_lowercase().as_str()))
        {
            out.push(path);
        }
    }
    Ok(())
}

/// Two files whose key-frame files would have one name.
fn refuse_collisions(jobs: &[Job]) -> Result<()> {
    let mut seen: HashMap<&Path, &Path> = HashMap::new();
    for job in jobs {
        if let Some(first) = seen.insert(&job.name, &job.path) {
            return Err(InputError(format!(
                "--out-dir: {} and {} would both write {}.keys",
                first.display(),
                job.path.display(),
                job.name.display()
            ))
            .into());
        }
    }
    Ok(())
}

/// One file, start to end; its error, if any, in its row.
fn one(batch: &Batch<'_>, job: &Job) -> Row {
    let start = Instant::now();
    let mut row = Row {
        path: job.path.display().to_string(),
        format: String::new(),
        mode: String::new(),
        frames: None,
        nodes: None,
        keyframes: None,
        keyframe_rate: None,
        mean_error_mm: None,
        max_error_mm: None,
        worst_sample_mm: None,
        payload_bytes: None,
        raw_bytes: None,
        elapsed_ms: 0.0,
        warnings: Vec::new(),
        error: None,
    };
    if let Err(e) = fill(batch, job, &mut row) {
        row.error = Some(format!("{e:#}").replace('\n', " "));
    }
    row.elapsed_ms = start.elapsed().as_secs_f64() * 1e3;
    row
}

fn fill(batch: &Batch<'_>, job: &Job, row: &mut Row) -> Result<()> {
    let path = &job.path;
    let shown = path.display();
    let mut loaded = load(path, batch.read)?;
    row.format = loaded.format.as_str().to_owned();
    row.frames = Some(loaded.motion.frame_count());
    row.nodes = Some(loaded.motion.marker_count());
    let (poses, mode, warnings) = loaded
        .poses(batch.mode.mode()?)
        .map_err(|e| InputError(format!("{shown}: {e}")))?;
    loaded.warnings.extend(warnings);
    row.mode = mode.as_str().to_owned();
    row.nodes = Some(poses.node_count());
    let request = &batch.request;
    let outcome = outcome(
        path,
        &poses,
        &loaded.motion,
        request,
        &batch.limits,
        &mut |_| {},
    )?;
    let m = &outcome.measures;
    loaded
        .warnings
        .extend(measure_warnings(m, poses.skeleton().names()));
    row.warnings = loaded.warnings.iter().map(ToString::to_string).collect();
    row.keyframes = Some(m.keyframes);
    row.keyframe_rate = Some(m.keyframe_rate);
    row.mean_error_mm = m.mean_error();
    row.max_error_mm = m.measured().then_some(m.max_error_mm);
    row.worst_sample_mm = m.worst.map(|w| w.error_mm);
    row.payload_bytes = Some(outcome.payload_bytes);
    row.raw_bytes = Some(outcome.raw_bytes);
    if let Some(dir) = batch.out_dir {
        let mut out = dir.join(&job.name).into_os_string();
        out.push(".keys");
        let out = PathBuf::from(out);
        if let Some(parent) = out.parent() {
            std::fs::create_dir_all(parent)
                .with_context(|| format!("{}: cannot create", parent.display()))?;
        }
        std::fs::write(&out, &outcome.keyfile_bytes)
            .with_context(|| format!("{}: cannot write", out.display()))?;
    }
    Ok(())
}

/// The table: a header, then a row per file; fields with a comma, a quote
/// or a line break quoted (RFC 4180).
fn to_csv(rows: &[Row]) -> String {
    fn field(s: &str) -> String {
        if s.contains([',', '"', '\n', '\r']) {
            format!("\"{}\"", s.replace('"', "\"\""))
        } else {
            s.to_owned()
        }
    }
    fn opt<T: std::fmt::Display>(v: Option<T>) -> String {
        v.map_or_else(String::new, |v| v.to_string())
    }
    let mut out = String::from(
        "file,format,mode,frames,nodes,keyframes,keyframe_rate,mean_error_mm,max_error_mm,worst_sample_mm,payload_bytes,raw_bytes,elapsed_ms,warnings,error\n",
    );
    for r in rows {
        let _ = writeln!(
            out,
            "{},{},{},{},{},{},{},{},{},{},{},{},{:.3},{},{}",
            field(&r.path),
            r.format,
            r.mode,
            opt(r.frames),
            opt(r.nodes),
            opt(r.keyframes),
            opt(r.keyframe_rate.map(|v| format!("{v:.6}"))),
            opt(r.mean_error_mm.map(|v| format!("{v:.6}"))),
            opt(r.max_error_mm.map(|v| format!("{v:.6}"))),
            opt(r.worst_sample_mm.map(|v| format!("{v:.6}"))),
            opt(r.payload_bytes),
            opt(r.raw_bytes),
            r.elapsed_ms,
            field(&r.warnings.join(" | ")),
            field(r.error.as_deref().unwrap_or("")),
        );
    }
    out
}
