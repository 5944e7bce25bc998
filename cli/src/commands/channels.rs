//! `mokey export --per-channel`: each marker its own key frames, one
//! budget shared by all (`mokey_core::channels`), written as glTF with a
//! sampler per marker (issue 29, part 1).

use std::path::Path;

use anyhow::{Context as _, Result};
use mokey_core::channels::ChannelTables;
use mokey_core::extract::default_bound;
use mokey_core::pipeline::Target;
use serde_json::json;

use crate::args::{GltfArgs, Knobs, ModeArgs, ReadArgs};
use crate::commands::gltf::{Meshopt, format, gltf_json};
use crate::input::{InputError, load, poses_of};
use crate::warnings::warnings_json;

/// Bytes a channel's table costs per frame and segment length (f64).
const TABLE_BYTES: u64 = 8;

/// The longest segment between two keys of a marker (frames), unless the
/// source has no sample inside it.
const MAX_BOUND: usize = 128;

pub(crate) fn export(
    path: &Path,
    (out, storage): (&Path, &GltfArgs),
    knobs: &Knobs,
    as_json: bool,
    mode: &ModeArgs,
    read: ReadArgs,
    limits: mokey_core::cost::Limits,
) -> Result<()> {
    let shown = path.display();
    if knobs.algorithm.is_some() {
        return Err(InputError(
            "--per-channel chooses each marker's keys itself (one budget split across the markers): --algorithm does not apply".to_owned(),
        )
        .into());
    }
    let request = knobs.request()?;
    let c = format(out, storage, &Meshopt)?;
    let mut loaded = load(path, read)?;
    let start = std::time::Instant::now();
    let (poses, used) = poses_of(path, &mut loaded, mode)?;
    if used == mokey_core::Mode::Skeletal {
        return Err(InputError(format!(
            "{shown}: --per-channel keys markers' positions; this take is read in the skeletal mode: add --mode markers"
        ))
        .into());
    }
    request
        .validate(poses.rate_hz())
        .map_err(|e| InputError(format!("{shown}: {e}")))?;
    let frames = poses.frame_count();
    let Some(count) = (match request.target {
        Target::Rate(_) | Target::Count(_) => request.target.count(frames),
        _ => None,
    }) else {
        return Err(InputError(
            "--per-channel takes --rate or --count (the keys per marker)".to_owned(),
        )
        .into());
    };
    if poses.skeleton().names() != loaded.motion.marker_names.as_slice() {
        return Err(
            InputError(format!("{shown}: the skeleton's nodes are not the markers")).into(),
        );
    }
    // A segment costs its length to measure, so a table costs frames ×
    // bound² / 2 per marker: the bound is the optimum's for the count, at
    // most MAX_BOUND frames (a marker then has at least frames / MAX_BOUND
    // keys, and a smaller budget is raised to that, with a warning).
    let bound = default_bound(frames, count).min(MAX_BOUND);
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
    let tables = ChannelTables::new(&loaded.motion, request.recovery, bound);
    let asked = count * tables.channel_count();
    let keys = tables.split(asked);
    if keys.total_keys() != asked {
        loaded.warnings.push(mokey_core::Warning::new(
            mokey_core::WarningCode::KeyBudget,
            format!(
                "{asked} keys asked ({count} per marker), {} written: each marker keeps its first and last sample and a key at least every {bound} frames, and has no more keys than samples",
                keys.total_keys()
            ),
        ));
        eprintln!(
            "mokey: warning: {shown}: {}",
            loaded.warnings[loaded.warnings.len() - 1]
        );
    }
    let stem = path
        .file_stem()
        .map_or_else(|| "take".to_owned(), |s| s.to_string_lossy().into_owned());
    let e = mokey_core::export::gltf_channels(&poses, &keys, request.recovery, &stem, &c)
        .map_err(|e| InputError(format!("{shown}: {e}")))?;
    std::fs::write(out, &e.bytes).with_context(|| format!("{}: cannot write", out.display()))?;
    let elapsed_ms = start.elapsed().as_secs_f64() * 1e3;
    loaded.warnings.extend(e.warnings.iter().cloned());
    for w in &e.warnings {
        eprintln!("mokey: warning: {shown}: {w}");
    }
    let m = &e.measures;
    if as_json {
        let per: Vec<_> = keys
            .markers
            .iter()
            .zip(&keys.keys)
            .map(|(&marker, k)| json!({"marker": loaded.motion.marker_names[marker], "keys": k.len()}))
            .collect();
        outln!(
            "{}",
            json!({
                "frames": frames,
                "per_channel": true,
                "channels": keys.markers.len(),
                "keys_per_channel": count,
                "keys": keys.total_keys(),
                "mean_error_mm": m.mean_error(),
                "max_error_mm": m.measured().then_some(m.max_error_mm),
                "recovery": request.recovery.as_str(),
                "mode": used.as_str(),
                "segment_bound": bound,
                "elapsed_ms": elapsed_ms,
                "channel_keys": per,
                "gltf": gltf_json(out, path, &e),
                "warnings": warnings_json(&loaded.warnings),
            })
        );
    } else {
        outln!(
            "{shown}: {} markers, {count} keys each on average ({} in all, split where they pay), {} recovery: mean error {} as written; {} ({} bytes) in {elapsed_ms:.0} ms",
            keys.markers.len(),
            keys.total_keys(),
            request.recovery.as_str(),
            m.mean_error()
                .map_or_else(|| "not measured".to_owned(), |e| format!("{e:.3} mm")),
            out.display(),
            e.bytes.len()
        );
    }
    Ok(())
}
