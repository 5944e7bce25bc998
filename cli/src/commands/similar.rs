//! `mokey index` and `mokey similar`: takes compared by their key poses
//! (thesis §7.1.4; `mokey_core::similar`). The index is a JSON file holding
//! each take's key poses (named positions in metres, +Y up, `null` where
//! the file lacked the sample) and its bones, so a query reads one capture
//! and the index, not the library.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context as _, Result};
use mokey_core::similar::{self, Comparison, TakePoses};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use serde_json::json;

use crate::args::{ModeArgs, ReadArgs};
use crate::commands::batch::collect;
use crate::input::{InputError, load};

/// What the index file says it is.
const FORMAT: &str = "mokey-take-index";
const VERSION: u32 = 1;

/// Positions are kept to 10 µm.
const DECIMALS: f64 = 1e5;

#[derive(Serialize, Deserialize)]
struct IndexFile {
    format: String,
    version: u32,
    theta_deg: f64,
    takes: Vec<Take>,
    /// Files that could not be indexed, with why.
    #[serde(default)]
    failed: Vec<Failed>,
}

#[derive(Serialize, Deserialize, Clone)]
struct Failed {
    path: String,
    error: String,
}

/// One indexed take.
#[derive(Serialize, Deserialize, Clone)]
struct Take {
    path: String,
    format: String,
    mode: String,
    frames: usize,
    rate_hz: f64,
    turned_from_z_up: bool,
    names: Vec<String>,
    bones: Vec<[usize; 2]>,
    key_frames: Vec<usize>,
    /// Per key pose, per node: [x, y, z] metres, or null.
    poses: Vec<Vec<Option<[f64; 3]>>>,
}

impl Take {
    fn of(path: &Path, format: &str, mode: &str, take: &TakePoses) -> Self {
        let round = |v: f64| (v * DECIMALS).round() / DECIMALS;
        Self {
            path: path.display().to_string(),
            format: format.to_owned(),
            mode: mode.to_owned(),
            frames: take.frame_count,
            rate_hz: take.rate_hz,
            turned_from_z_up: take.turned_from_z_up,
            names: take.names.clone(),
            bones: take.bones.clone(),
            key_frames: take.frames.clone(),
            poses: (0..take.pose_count())
                .map(|i| {
                    take.pose(i)
                        .iter()
                        .map(|p| p.is_finite().then(|| [round(p.x), round(p.y), round(p.z)]))
                        .collect()
                })
                .collect(),
        }
    }

    /// The take as the core compares it, after checking that every index
    /// in it is in range (`at` names the take in errors).
    fn poses(&self, at: &str) -> Result<TakePoses> {
        let n = self.names.len();
        for (b, bone) in self.bones.iter().enumerate() {
            if let Some(&node) = bone.iter().find(|&&i| i >= n) {
                return Err(
                    InputError(format!("{at}: bones[{b}] names node {node} of {n}")).into(),
                );
            }
        }
        if self.key_frames.len() != self.poses.len() {
            return Err(InputError(format!(
                "{at}: {} key_frames but {} poses",
                self.key_frames.len(),
                self.poses.len()
            ))
            .into());
        }
        let mut positions = Vec::with_capacity(n * self.poses.len());
        for (i, pose) in self.poses.iter().enumerate() {
            if pose.len() != n {
                return Err(InputError(format!(
                    "{at}: poses[{i}] has {} nodes, names has {n}",
                    pose.len()
                ))
                .into());
            }
            positions.extend(
                pose.iter()
                    .map(|p| p.map_or(glam::DVec3::NAN, |[x, y, z]| glam::DVec3::new(x, y, z))),
            );
        }
        Ok(TakePoses {
            names: self.names.clone(),
            bones: self.bones.clone(),
            frames: self.key_frames.clone(),
            positions,
            frame_count: self.frames,
            rate_hz: self.rate_hz,
            turned_from_z_up: self.turned_from_z_up,
        })
    }
}

/// A capture's key poses, with its format and mode.
fn read_take(path: &Path, mode: &ModeArgs, read: ReadArgs) -> Result<(Take, TakePoses)> {
    let loaded = load(path, read)?;
    let (poses, used, _) = loaded
        .poses(mode.mode()?)
        .map_err(|e| InputError(format!("{}: {e}", path.display())))?;
    if poses.frame_count() == 0 {
        return Err(InputError(format!("{}: no frames", path.display())).into());
    }
    let take = similar::key_poses(&poses);
    Ok((
        Take::of(path, loaded.format.as_str(), used.as_str(), &take),
        take,
    ))
}

/// `mokey index PATHS -o INDEX`.
pub(crate) fn index(
    paths: &[PathBuf],
    out: &Path,
    json: bool,
    mode: &ModeArgs,
    read: ReadArgs,
) -> Result<()> {
    let jobs = collect(paths)?;
    let start = Instant::now();
    let results: Vec<(String, Result<Take>)> = jobs
        .par_iter()
        .map(|job| {
            (
                job.path.display().to_string(),
                read_take(&job.path, mode, read).map(|(t, _)| t),
            )
        })
        .collect();
    let mut file = IndexFile {
        format: FORMAT.to_owned(),
        version: VERSION,
        theta_deg: similar::THETA_DEG,
        takes: Vec::new(),
        failed: Vec::new(),
    };
    for (path, result) in results {
        match result {
            Ok(take) => file.takes.push(take),
            Err(e) => file.failed.push(Failed {
                path,
                error: format!("{e:#}").replace('\n', " "),
            }),
        }
    }
    let text = serde_json::to_string(&file).context("cannot serialise the index")?;
    std::fs::write(out, &text).with_context(|| format!("{}: cannot write", out.display()))?;
    let seconds = start.elapsed().as_secs_f64();
    let poses: usize = file.takes.iter().map(|t| t.poses.len()).sum();
    let frames: usize = file.takes.iter().map(|t| t.frames).sum();
    if json {
        outln!(
            "{}",
            json!({
                "index": out.display().to_string(),
                "takes": file.takes.len(),
                "key_poses": poses,
                "frames": frames,
                "theta_deg": similar::THETA_DEG,
                "bytes": text.len(),
                "seconds": seconds,
                "failed": file.failed.iter().map(|f| json!({"path": f.path, "error": f.error})).collect::<Vec<_>>(),
            })
        );
    } else {
        for f in &file.failed {
            eprintln!("mokey: warning: not indexed: {}", f.error);
        }
        outln!(
            "{} takes ({} not indexed), {frames} frames as {poses} key poses at θ = {}° in {seconds:.2} s: {} ({} bytes)",
            file.takes.len(),
            file.failed.len(),
            similar::THETA_DEG,
            out.display(),
            text.len()
        );
    }
    Ok(())
}

/// Reads and checks an index file.
fn read_index(path: &Path) -> Result<(IndexFile, Vec<TakePoses>)> {
    let shown = path.display();
    let text = std::fs::read_to_string(path)
        .map_err(|e| InputError(format!("{shown}: cannot read: {e}")))?;
    let file: IndexFile = serde_json::from_str(&text).map_err(|e| {
        InputError(format!(
            "{shown}: line {}, column {}: not a take index: {e}",
            e.line(),
            e.column()
        ))
    })?;
    if file.format != FORMAT || file.version != VERSION {
        return Err(InputError(format!(
            "{shown}: format {:?} version {}, expected {FORMAT:?} version {VERSION}",
            file.format, file.version
        ))
        .into());
    }
    let takes = file
        .takes
        .iter()
        .enumerate()
        .map(|(i, t)| t.poses(&format!("{shown}: takes[{i}] ({})", t.path)))
        .collect::<Result<Vec<_>>>()?;
    Ok((file, takes))
}

/// `mokey similar FILE --index INDEX`.
pub(crate) fn similar(
    file: &Path,
    index: &Path,
    top: usize,
    json: bool,
    mode: &ModeArgs,
    read: ReadArgs,
) -> Result<()> {
    let (query, query_poses) = read_take(file, mode, read)?;
    let (index_file, takes) = read_index(index)?;
    if (index_file.theta_deg - similar::THETA_DEG).abs() > 1e-12 {
        eprintln!(
            "mokey: warning: {} was built at θ = {}°, the query's key poses at {}°",
            index.display(),
            index_file.theta_deg,
            similar::THETA_DEG
        );
    }
    let start = Instant::now();
    let ranked = similar::rank(&query_poses, &takes, similar::compare);
    let seconds = start.elapsed().as_secs_f64();
    let comparable = ranked
        .iter()
        .filter(|(_, c)| c.distance_deg.is_some())
        .count();
    let shown: Vec<&(usize, Comparison)> = ranked.iter().take(top).collect();
    if json {
        let results: Vec<_> = shown
            .iter()
            .map(|(i, c)| {
                let t = &index_file.takes[*i];
                json!({
                    "path": t.path,
                    "distance_deg": c.distance_deg,
                    "shared_bones": c.shared_bones,
                    "key_poses": t.poses.len(),
                    "frames": t.frames,
                })
            })
            .collect();
        outln!(
            "{}",
            json!({
                "query": {
                    "path": query.path,
                    "key_poses": query.poses.len(),
                    "frames": query.frames,
                    "bones": query.bones.len(),
                },
                "theta_deg": similar::THETA_DEG,
                "min_shared_bones": similar::MIN_SHARED_BONES,
                "indexed": takes.len(),
                "comparable": comparable,
                "not_comparable": takes.len() - comparable,
                "seconds": seconds,
                "results": results,
            })
        );
        return Ok(());
    }
    outln!(
        "{}: {} key poses of {} frames, against {} takes ({} share fewer than {} bones by name with it and are not compared) in {:.1} ms",
        file.display(),
        query.poses.len(),
        query.frames,
        takes.len(),
        takes.len() - comparable,
        similar::MIN_SHARED_BONES,
        seconds * 1e3
    );
    if !shown.is_empty() {
        outln!("rank  distance  shared bones  key poses  take");
    }
    for (rank, (i, c)) in shown.iter().enumerate() {
        let t = &index_file.takes[*i];
        let distance = c
            .distance_deg
            .map_or_else(|| "—".to_owned(), |d| format!("{d:.2}°"));
        outln!(
            "{:>4}  {distance:>8}  {:>12}  {:>9}  {}",
            rank + 1,
            c.shared_bones,
            t.poses.len(),
            t.path
        );
    }
    Ok(())
}
