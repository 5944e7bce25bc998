//! `--per-channel`: each marker its own key frames, one budget shared by
//! all (`mokey_core::channels`), written as glTF with a sampler per marker
//! (`export`, issue 29, part 1) or as the per-channel key file (`extract`,
//! part 2), which `recover` reads.

use std::path::Path;

use anyhow::{Context as _, Result};
use mokey_core::channels::{
    ChannelCurves, ChannelKeys, ChannelTables, JointCurves, MAX_BOUND, segment_bound, within,
};
use mokey_core::keyfile::{ChannelFile, JointFile};
use mokey_core::pipeline::Target;
use serde_json::{Value, json};

use crate::args::{GltfArgs, Knobs, ModeArgs, ReadArgs};
use crate::commands::gltf::{Meshopt, format, gltf_json};
use crate::commands::write_trc;
use crate::input::{InputError, load, poses_of};
use crate::warnings::warnings_json;

/// Bytes a channel's table costs per frame and segment length (f64).
const TABLE_BYTES: u64 = 8;

/// A take's per-channel keys, as `export` and `extract` ask for them.
pub(crate) struct Planned {
    pub(crate) loaded: mokey_core::Loaded,
    pub(crate) poses: mokey_core::pose::Poses,
    pub(crate) used: mokey_core::Mode,
    pub(crate) request: mokey_core::pipeline::Request,
    /// Keys per marker asked for (or, to a tolerance, found on average),
    /// and the segment bound.
    pub(crate) count: usize,
    pub(crate) bound: usize,
    /// `--max-error`: each marker's fewest keys within it (mm).
    pub(crate) tolerance_mm: Option<f64>,
    pub(crate) keys: ChannelKeys,
    /// `--share-keys`: the sets of key times the channels have (fewer than
    /// the channels where some share), and what they are measured
    /// against.
    pub(crate) shared: Option<Shared>,
    /// The markers' curves, or on a skeleton its joints' (its channels
    /// are the joints' rotations and the root's path,
    /// `channels::joint_tables`).
    pub(crate) curves: Curves,
    pub(crate) start: std::time::Instant,
}

/// `--share-keys`'s outcome.
pub(crate) struct Shared {
    /// The sets of key times.
    pub(crate) sets: usize,
    /// The bytes (glTF's, modelled) of the per-channel split's keys,
    /// which the shared keys' do not pass.
    pub(crate) budget_bytes: usize,
    /// The per-channel split's keys over all channels (the budget as the
    /// split met it).
    pub(crate) split_keys: usize,
}

/// What the per-channel keys are recovered with.
pub(crate) enum Curves {
    Markers(ChannelCurves),
    Joints(Box<JointCurves>),
}

/// Reads `path`, checks the request, and splits its budget across the
/// markers (warnings go to stderr and into `loaded.warnings`).
pub(crate) fn plan(
    path: &Path,
    (knobs, share): (&Knobs, bool),
    mode: &ModeArgs,
    read: ReadArgs,
    limits: mokey_core::cost::Limits,
) -> Result<Planned> {
    let shown = path.display();
    if knobs.algorithm.is_some() {
        return Err(InputError(
            "--per-channel chooses each marker's keys itself (one budget split across the markers): --algorithm does not apply".to_owned(),
        )
        .into());
    }
    let request = knobs.request()?;
    let mut loaded = load(path, read)?;
    let start = std::time::Instant::now();
    let (poses, used) = poses_of(path, &mut loaded, mode)?;
    request
        .validate(poses.rate_hz())
        .map_err(|e| InputError(format!("{shown}: {e}")))?;
    let frames = poses.frame_count();
    if used == mokey_core::Mode::Skeletal {
        return joints(path, loaded, poses, (request, share), limits, start);
    }
    if poses.skeleton().names() != loaded.motion.marker_names.as_slice() {
        return Err(
            InputError(format!("{shown}: the skeleton's nodes are not the markers")).into(),
        );
    }
    let (keys, count, bound, tolerance_mm, shared) = match request.target {
        Target::MaxError { .. } if !request.weights.items.is_empty() => {
            return Err(InputError(
                "--per-channel --max-error holds every marker to the same tolerance: --weights does not apply".to_owned(),
            )
            .into());
        }
        Target::MaxError { mm, norm } => {
            if norm != mokey_core::measure::Norm::Worst {
                return Err(InputError(
                    "--per-channel --max-error holds every sample of every marker within it (--norm worst); a frame's mean couples the markers".to_owned(),
                )
                .into());
            }
            // Each marker's fewest keys within the tolerance: no table,
            // segments up to MAX_BOUND frames.
            let bound = MAX_BOUND.min(frames.saturating_sub(1)).max(1);
            if share {
                return Err(InputError(
                    "--share-keys shares key times at a budget (--rate or --count); --max-error keeps each marker's fewest keys within it".to_owned(),
                )
                .into());
            }
            let keys = within(&loaded.motion, request.recovery, mm, bound);
            let count = keys.total_keys().div_ceil(keys.markers.len().max(1));
            (keys, count, bound, Some(mm), None)
        }
        Target::Rate(_) | Target::Count(_) => {
            let Some(count) = request.target.count(frames) else {
                return Err(InputError(format!("{shown}: no frames")).into());
            };
            let take = (&mut loaded, &poses);
            let (keys, bound, shared) =
                split(take, (request.recovery, share), count, limits, path)?;
            (keys, count, bound, None, shared)
        }
        Target::Threshold(_) => {
            return Err(InputError(
                "--per-channel takes --rate or --count (the keys per marker), or --max-error"
                    .to_owned(),
            )
            .into());
        }
    };
    let curves = ChannelCurves::fit(&loaded.motion, &keys, request.recovery);
    Ok(Planned {
        loaded,
        poses,
        used,
        request,
        count,
        bound,
        tolerance_mm,
        keys,
        shared,
        curves: Curves::Markers(curves),
        start,
    })
}

/// A skeleton's per-channel keys: each joint's rotation and the root's
/// path their own key frames, slerp or cubic, the budget split across them.
fn joints(
    path: &Path,
    loaded: mokey_core::Loaded,
    poses: mokey_core::pose::Poses,
    (request, share): (mokey_core::pipeline::Request, bool),
    limits: mokey_core::cost::Limits,
    start: std::time::Instant,
) -> Result<Planned> {
    let shown = path.display();
    if request.recovery == mokey_core::recover::Recovery::Linear {
        return Err(InputError(format!(
            "{shown}: --per-channel on a skeleton keys its joints' rotations, by slerp or cubic: add --recovery slerp or cubic, or --mode markers for its joints' positions"
        ))
        .into());
    }
    let frames = poses.frame_count();
    let count = match request.target {
        Target::Rate(_) | Target::Count(_) => request.target.count(frames),
        _ => None,
    }
    .ok_or_else(|| {
        InputError(
            "--per-channel on a skeleton takes --rate or --count (the keys per channel)".to_owned(),
        )
    })?;
    let channels = poses.node_count() + 1;
    let bound = segment_bound(frames, count);
    let bytes = TABLE_BYTES * (frames as u64) * (bound as u64) * (channels as u64);
    if bytes > limits.max_bytes {
        return Err(InputError(format!(
            "{shown}: the per-joint tables would take {:.1} GB, past --max-memory {:.1} GB: ask for fewer keys per channel",
            bytes as f64 / 1e9,
            limits.max_bytes as f64 / 1e9
        ))
        .into());
    }
    let tables = mokey_core::channels::joint_tables(&poses, bound, request.recovery)
        .map_err(|e| InputError(format!("{shown}: {e}")))?;
    let asked = count * tables.channel_count();
    let take = (&loaded.motion, &poses);
    let (keys, shared) = budget(&tables, asked, share, take, request.recovery);
    let curves = JointCurves::fit(&poses, keys.clone(), request.recovery);
    Ok(Planned {
        loaded,
        poses,
        used: mokey_core::Mode::Skeletal,
        request,
        count,
        bound,
        tolerance_mm: None,
        keys,
        shared,
        curves: Curves::Joints(Box::new(curves)),
        start,
    })
}

/// The budget of `count` keys per marker split across the markers: the
/// keys and the segment bound.
fn split(
    (loaded, poses): (&mut mokey_core::Loaded, &mokey_core::pose::Poses),
    (recovery, share): (mokey_core::recover::Recovery, bool),
    count: usize,
    limits: mokey_core::cost::Limits,
    path: &Path,
) -> Result<(ChannelKeys, usize, Option<Shared>)> {
    let shown = path.display();
    let frames = loaded.motion.frame_count();
    // A segment costs its length to measure, so a table costs frames ×
    // bound² / 2 per marker: the bound is the optimum's for the count, at
    // most MAX_BOUND frames (a marker then has at least frames / MAX_BOUND
    // keys, and a smaller budget is raised to that, with a warning).
    let bound = segment_bound(frames, count);
    let bytes =
        TABLE_BYTES * (frames as u64) * (bound as u64) * (loaded.motion.marker_count() as u64);
    if bytes > limits.max_bytes {
        return Err(InputError(format!(
            "{shown}: the per-marker tables would take {:.1} GB, past --max-memory {:.1} GB: ask for fewer keys per marker (a longer segment bound costs more) or leave out --per-channel",
            bytes as f64 / 1e9,
            limits.max_bytes as f64 / 1e9
        ))
        .into());
    }
    let tables = ChannelTables::new(&loaded.motion, recovery, bound);
    let asked = count * tables.channel_count();
    let (keys, shared) = budget(&tables, asked, share, (&loaded.motion, poses), recovery);
    // A budget raised to the fewest keys is said so, shared or not (shared
    // keys are measured at the split's bytes, not its count).
    let (met, what) = shared.as_ref().map_or((keys.total_keys(), "written"), |s| {
        (s.split_keys, "in the per-channel split")
    });
    if met != asked {
        loaded.warnings.push(mokey_core::Warning::new(
            mokey_core::WarningCode::KeyBudget,
            format!(
                "{asked} keys asked ({count} per marker), {met} {what}: each marker keeps its first and last sample and a key at least every {bound} frames, and has no more keys than samples"
            ),
        ));
        eprintln!(
            "mokey: warning: {shown}: {}",
            loaded.warnings[loaded.warnings.len() - 1]
        );
    }
    Ok((keys, bound, shared))
}

/// The split of `asked` keys, or with `share` the keys shared where that
/// pays at the split's glTF bytes, judged on the take recovered
/// (`ChannelTables::shared_for`).
fn budget(
    tables: &ChannelTables,
    asked: usize,
    share: bool,
    take: (&mokey_core::Motion, &mokey_core::pose::Poses),
    recovery: mokey_core::recover::Recovery,
) -> (ChannelKeys, Option<Shared>) {
    if !share {
        return (tables.split(asked), None);
    }
    let s = tables.shared_for(asked, take, recovery);
    let shared = Shared {
        sets: s.groups.len(),
        budget_bytes: s.budget_bytes,
        split_keys: s.split.total_keys(),
    };
    (s.keys, Some(shared))
}

/// `--json`'s fields every per-channel output has, with the error `m`.
fn report(p: &Planned, m: &mokey_core::measure::Measures) -> serde_json::Map<String, Value> {
    let per: Vec<_> = if let Curves::Markers(_) = p.curves {
        let names = &p.loaded.motion.marker_names;
        p.keys
            .markers
            .iter()
            .zip(&p.keys.keys)
            .map(|(&marker, k)| json!({"marker": names[marker], "keys": k.len()}))
            .collect()
    } else {
        // A skeleton: channel j < n is joint j's rotation, n the root's path.
        let skeleton = p.poses.skeleton();
        let names = skeleton.names();
        let n = names.len();
        p.keys
            .markers
            .iter()
            .zip(&p.keys.keys)
            .map(|(&c, k)| {
                let (joint, path) = if c < n {
                    (&names[c], "rotation")
                } else {
                    (&names[skeleton.root()], "translation")
                };
                json!({"joint": joint, "path": path, "keys": k.len()})
            })
            .collect()
    };
    let value = json!({
        "frames": p.poses.frame_count(),
        "per_channel": true,
        "channels": p.keys.markers.len(),
        "keys_per_channel": p.count,
        "keys": p.keys.total_keys(),
        "mean_error_mm": m.mean_error(),
        "max_error_mm": m.measured().then_some(m.max_error_mm),
        "recovery": p.request.recovery.as_str(),
        "mode": p.used.as_str(),
        "segment_bound": p.bound,
        "tolerance_mm": p.tolerance_mm,
        "elapsed_ms": p.start.elapsed().as_secs_f64() * 1e3,
        "channel_keys": per,
        "shared_keys": p.shared.as_ref().map(|s| json!({
            "key_sets": s.sets,
            "modelled_bytes": s.budget_bytes,
        })),
    });
    match value {
        Value::Object(map) => map,
        _ => serde_json::Map::new(),
    }
}

/// The one line of text that says what was done.
fn summary(p: &Planned, m: &mokey_core::measure::Measures, what: &str) -> String {
    let channels = match p.curves {
        Curves::Markers(_) => "markers",
        Curves::Joints(_) => "channels (each joint's rotation, the root's path)",
    };
    format!(
        "{} {channels}, {} keys each on average ({} in all, split where they pay), {} recovery: mean error {}{what} in {:.0} ms",
        p.keys.markers.len(),
        p.count,
        p.keys.total_keys(),
        p.request.recovery.as_str(),
        m.mean_error()
            .map_or_else(|| "not measured".to_owned(), |e| format!("{e:.3} mm")),
        p.start.elapsed().as_secs_f64() * 1e3
    )
}

/// `export --per-channel`: the glTF asset.
pub(crate) fn export(
    path: &Path,
    (out, storage): (&Path, &GltfArgs),
    knobs: (&Knobs, bool),
    as_json: bool,
    mode: &ModeArgs,
    read: ReadArgs,
    limits: mokey_core::cost::Limits,
) -> Result<()> {
    let shown = path.display();
    let c = format(out, storage, &Meshopt)?;
    let mut p = plan(path, knobs, mode, read, limits)?;
    let stem = path
        .file_stem()
        .map_or_else(|| "take".to_owned(), |s| s.to_string_lossy().into_owned());
    let e = match &p.curves {
        Curves::Markers(curves) => mokey_core::export::gltf_channels(&p.poses, curves, &stem, &c),
        Curves::Joints(curves) => {
            mokey_core::export::gltf_joint_channels(&p.poses, curves, &stem, &c)
        }
    }
    .map_err(|e| InputError(format!("{shown}: {e}")))?;
    std::fs::write(out, &e.bytes).with_context(|| format!("{}: cannot write", out.display()))?;
    p.loaded.warnings.extend(e.warnings.iter().cloned());
    for w in &e.warnings {
        eprintln!("mokey: warning: {shown}: {w}");
    }
    if as_json {
        let mut map = report(&p, &e.measures);
        map.insert("gltf".to_owned(), gltf_json(out, path, &e));
        map.insert("warnings".to_owned(), warnings_json(&p.loaded.warnings));
        outln!("{}", Value::Object(map));
    } else {
        let what = format!(" as written; {} ({} bytes)", out.display(), e.bytes.len());
        outln!("{shown}: {}", summary(&p, &e.measures, &what));
    }
    Ok(())
}

/// `extract --per-channel`: the per-channel key file (`-o`), the recovered
/// take (`--recovered-trc`, a sample only where the source has one unless
/// `--fill-gaps`), the measures.
pub(crate) fn extract(
    path: &Path,
    knobs: (&Knobs, bool),
    outputs: &crate::commands::extract::Outputs<'_>,
    as_json: bool,
    mode: &ModeArgs,
    read: ReadArgs,
    limits: mokey_core::cost::Limits,
) -> Result<()> {
    if outputs.keyframes_trc.is_some() {
        return Err(InputError(
            "--keyframes-trc writes shared key frames; per-channel keys have none (each marker its own)".to_owned(),
        )
        .into());
    }
    let p = plan(path, knobs, mode, read, limits)?;
    let curves = match &p.curves {
        Curves::Markers(curves) => curves,
        Curves::Joints(curves) => return joints_extract(path, &p, curves, outputs, as_json),
    };
    let params = format!(
        "per-channel;keys_per_channel={};segment_bound={}",
        p.count, p.bound
    );
    let file = ChannelFile::new(&p.loaded.motion, curves.clone(), &params);
    let bytes = file.to_bytes();
    let recovered = curves.positions();
    let m = mokey_core::measure::measure(&p.poses, &recovered, p.count, 0);
    if let Some(out) = outputs.keys {
        std::fs::write(out, &bytes).with_context(|| format!("{}: cannot write", out.display()))?;
    }
    if let Some(out) = outputs.recovered_trc {
        let positions = if outputs.fill_gaps {
            recovered
        } else {
            file.recover_as_source()
        };
        write_trc(out, &p.loaded.motion.with_positions(positions))?;
    }
    if as_json {
        let mut map = report(&p, &m);
        map.insert("payload_bytes".to_owned(), json!(bytes.len()));
        map.insert("warnings".to_owned(), warnings_json(&p.loaded.warnings));
        outln!("{}", Value::Object(map));
    } else {
        let what = format!("; the key file {} bytes", bytes.len());
        outln!("{}: {}", path.display(), summary(&p, &m, &what));
    }
    Ok(())
}

/// `extract --per-channel` on a skeleton: the per-joint key file (`-o`),
/// the recovered take, the measures.
fn joints_extract(
    path: &Path,
    p: &Planned,
    curves: &JointCurves,
    outputs: &crate::commands::extract::Outputs<'_>,
    as_json: bool,
) -> Result<()> {
    let params = format!(
        "per-channel;keys_per_channel={};segment_bound={}",
        p.count, p.bound
    );
    let bytes = JointFile::new(&p.loaded.motion, curves.clone(), &params).to_bytes();
    if let Some(out) = outputs.keys {
        std::fs::write(out, &bytes).with_context(|| format!("{}: cannot write", out.display()))?;
    }
    let recovered = curves.positions();
    let m = mokey_core::measure::measure(&p.poses, &recovered, p.count, 0);
    if let Some(out) = outputs.recovered_trc {
        write_trc(out, &p.loaded.motion.with_positions(recovered))?;
    }
    if as_json {
        let mut map = report(p, &m);
        map.insert("payload_bytes".to_owned(), json!(bytes.len()));
        map.insert("warnings".to_owned(), warnings_json(&p.loaded.warnings));
        outln!("{}", Value::Object(map));
    } else {
        let what = format!("; the key file {} bytes", bytes.len());
        outln!("{}: {}", path.display(), summary(p, &m, &what));
    }
    Ok(())
}
