//! `mokey extract`: key frames from a capture, their measures, and the files asked for.

use std::path::Path;

use anyhow::{Context as _, Result};
use mokey_core::Warning;
use mokey_core::export::ExportError;
use mokey_core::pipeline;
use serde_json::{Value, json};

use crate::args::{GltfArgs, Knobs, ModeArgs, ReadArgs};
use crate::commands::gltf::{Meshopt, format, gltf_json};
use crate::commands::write_trc;
use crate::input::{InputError, load, poses_of};
use crate::progress::ProgressLine;
use crate::warnings::{measure_warnings, warnings_json};

/// Where `extract` writes, and how.
pub(crate) struct Outputs<'a> {
    pub(crate) keys: Option<&'a Path>,
    pub(crate) recovered_trc: Option<&'a Path>,
    pub(crate) keyframes_trc: Option<&'a Path>,
    pub(crate) fill_gaps: bool,
    /// `export`: the glTF asset's path, and how it stores its values.
    pub(crate) gltf: Option<(&'a Path, GltfArgs)>,
}

/// `request` on one file's poses: its knobs checked, its estimated cost
/// within `limits`, then selected (reporting to `progress`), recovered and
/// measured. `extract`, `export` and `batch` all go through here.
pub(crate) fn outcome(
    path: &Path,
    poses: &mokey_core::pose::Poses,
    motion: &mokey_core::Motion,
    request: &pipeline::Request,
    limits: &mokey_core::cost::Limits,
    progress: &mut dyn FnMut(pipeline::Progress),
) -> Result<pipeline::Outcome, InputError> {
    let refused = |e: pipeline::RequestError| InputError(format!("{}: {e}", path.display()));
    request.validate(poses.rate_hz()).map_err(refused)?;
    mokey_core::cost::check_cost(poses, request, limits).map_err(refused)?;
    let (selection, threshold) =
        pipeline::select_reporting(poses, request, &mut None, progress).map_err(refused)?;
    Ok(pipeline::finish(
        poses, motion, request, selection, threshold,
    ))
}

pub(crate) fn run(
    path: &Path,
    knobs: &Knobs,
    outputs: &Outputs<'_>,
    as_json: bool,
    mode: &ModeArgs,
    read: ReadArgs,
    limits: mokey_core::cost::Limits,
) -> Result<()> {
    let request = knobs.request()?;
    let gltf_format = outputs
        .gltf
        .map(|(out, args)| format(out, &args, &Meshopt))
        .transpose()?;
    let mut loaded = load(path, read)?;
    let start = std::time::Instant::now();
    let (poses, mode) = poses_of(path, &mut loaded, mode)?;
    if outputs.gltf.is_some() {
        ExportError::check(request.recovery, mode == mokey_core::Mode::Skeletal)
            .map_err(|e| InputError(format!("{}: {e}", path.display())))?;
    }
    let mut progress = ProgressLine::new(as_json);
    let outcome = outcome(path, &poses, &loaded.motion, &request, &limits, &mut |p| {
        progress.report(p);
    })?;
    drop(progress);
    let elapsed_ms = start.elapsed().as_secs_f64() * 1e3;
    let m = &outcome.measures;
    let names = &poses.skeleton().names();
    let mut notes = measure_warnings(m, names);
    let writes_trc = outputs.recovered_trc.is_some() || outputs.keyframes_trc.is_some();
    if outputs.fill_gaps && writes_trc {
        let missing = outcome
            .keyfile
            .presence
            .as_ref()
            .map_or(0, mokey_core::presence::Presence::missing_count);
        notes.push(Warning::new(
            mokey_core::WarningCode::FilledGaps,
            format!(
                "--fill-gaps: the TRC outputs hold {missing} samples the source does not have, filled by the representation"
            ),
        ));
    }
    let exported = match (outputs.gltf, gltf_format) {
        (Some((out, _)), Some(f)) => {
            let stem = path
                .file_stem()
                .map_or_else(|| "take".to_owned(), |s| s.to_string_lossy().into_owned());
            let e =
                mokey_core::export::gltf(&poses, &outcome.keyfile, &outcome.recovered, &stem, &f)
                    .map_err(|e| InputError(format!("{}: {e}", path.display())))?;
            std::fs::write(out, &e.bytes)
                .with_context(|| format!("{}: cannot write", out.display()))?;
            notes.extend(e.warnings.iter().cloned());
            Some((out, e))
        }
        _ => None,
    };
    for w in &notes {
        eprintln!("mokey: warning: {}: {w}", path.display());
    }
    // An export reports the error of the animation as written.
    let m = exported.as_ref().map_or(m, |(_, e)| &e.measures);
    if let Some(out) = outputs.keys {
        std::fs::write(out, &outcome.keyfile_bytes)
            .with_context(|| format!("{}: cannot write", out.display()))?;
    }
    let recovered = if outputs.fill_gaps {
        outcome.recovered.clone()
    } else {
        outcome.recovered_as_source()
    };
    if let Some(out) = outputs.recovered_trc {
        let m = loaded.motion.with_positions(recovered.clone());
        write_trc(out, &m)?;
    }
    if let Some(out) = outputs.keyframes_trc {
        let anchors = outcome.keyfile.anchors();
        let frames: Vec<usize> = anchors.iter().map(|a| a.frame).collect();
        let n = loaded.motion.marker_count();
        let mut positions = Vec::with_capacity(frames.len() * n);
        for &f in &frames {
            positions.extend_from_slice(&recovered[f * n..(f + 1) * n]);
        }
        let m = mokey_core::Motion::new(
            loaded.motion.marker_names.clone(),
            loaded.motion.frame_rate_hz,
            loaded.motion.units.clone(),
            frames
                .iter()
                .map(|&f| loaded.motion.frame_numbers[f])
                .collect(),
            frames
                .iter()
                .map(|&f| loaded.motion.times_secs[f])
                .collect(),
            positions,
        );
        write_trc(out, &m)?;
    }
    loaded.warnings.extend(notes);
    let keyframes = outcome.selection.keyframes();
    if as_json {
        let worst = m
            .worst
            .map(|w| json!({"frame": w.frame, "marker": names[w.marker], "error_mm": w.error_mm}));
        let per_marker: Vec<Value> = names
            .iter()
            .zip(m.per_marker_mm.iter().zip(&m.per_marker_samples))
            .map(|(name, (e, n))| json!({"marker": name, "mean_error_mm": e, "samples": n}))
            .collect();
        let out = json!({
            "frames": m.frames,
            "keyframes": keyframes,
            "reference_frames": m.reference_frames,
            "keyframe_rate": m.keyframe_rate,
            "mean_error_mm": m.mean_error(),
            "max_error_mm": m.measured().then_some(m.max_error_mm),
            "payload_bytes": outcome.payload_bytes,
            "elapsed_ms": elapsed_ms,
            "algorithm": request.algorithm.as_str(),
            "recovery": request.recovery.as_str(),
            "mode": mode.as_str(),
            "threshold_deg": outcome.threshold_deg,
            "max_error_frame": m.measured().then_some(m.max_error_frame),
            "worst_sample": worst,
            "raw_bytes": outcome.raw_bytes,
            "measured_samples": m.measured_samples,
            "measured_frames": m.frames - m.frames_without_markers,
            "per_marker": per_marker,
            "foot_skate": foot_skate(&poses, &outcome.recovered),
            "contact_keys": request.contact_keys,
            "warnings": warnings_json(&loaded.warnings),
        });
        let mut out = out;
        if let (pipeline::Target::MaxError { mm, norm }, Some(map)) =
            (request.target, out.as_object_mut())
        {
            // The weights other than 1, as resolved on this capture.
            let weights = request.weights.resolve(&poses).unwrap_or_default();
            let weighed: Vec<Value> = weights
                .iter()
                .enumerate()
                .filter(|(_, w)| **w != 1.0)
                .map(|(m, w)| json!({"marker": names[m], "weight": w, "tolerance_mm": mm / w}))
                .collect();
            map.insert("weights".to_owned(), json!(weighed));
            map.insert("tolerance_mm".to_owned(), json!(mm));
            map.insert("norm".to_owned(), json!(norm.as_str()));
        }
        if let (Some((file, e)), Some(map)) = (&exported, out.as_object_mut()) {
            map.insert("gltf".to_owned(), gltf_json(file, path, e));
        }
        outln!("{out}");
    } else {
        outln!(
            "{}: {} with {} recovery{}",
            path.display(),
            request.algorithm.as_str(),
            request.recovery.as_str(),
            outcome
                .threshold_deg
                .map_or_else(String::new, |t| format!(", θ = {t:.4}°"))
        );
        outln!(
            "  key frames {} of {} ({:.2}%), reference frames {}",
            keyframes.len(),
            m.frames,
            100.0 * m.keyframe_rate,
            m.reference_frames
        );
        if m.measured() {
            outln!(
                "  error: mean {:.3} mm, max {:.3} mm (frame {}), over {} samples",
                m.mean_error_mm,
                m.max_error_mm,
                m.max_error_frame,
                m.measured_samples
            );
        } else {
            outln!("  error: none measured (the take has no position to measure against)");
        }
        outln!(
            "  payload {} bytes ({:.2}% of {} raw f32 bytes), {elapsed_ms:.1} ms",
            outcome.payload_bytes,
            100.0 * outcome.payload_bytes as f64 / outcome.raw_bytes.max(1) as f64,
            outcome.raw_bytes
        );
        if let Some((file, e)) = &exported {
            let source_bytes = std::fs::metadata(path).map_or(0, |m| m.len());
            outln!(
                "  glTF {}: {} bytes ({:.1}% of the source's {source_bytes}), {} channels, {} keys{}; the error above is the animation's as written",
                file.display(),
                e.bytes.len(),
                100.0 * e.bytes.len() as f64 / source_bytes.max(1) as f64,
                e.channels,
                e.keys,
                if e.turned_from_z_up {
                    ", turned from +Z up to +Y up"
                } else {
                    ""
                }
            );
        }
        for w in &loaded.warnings {
            outln!("  warning: {w}");
        }
    }
    Ok(())
}

/// The feet's skating ratio in the source and in the recovered motion
/// (`mokey_core::contact`): `null` ratios where no foot is near the ground.
fn foot_skate(poses: &mokey_core::pose::Poses, recovered: &[glam::DVec3]) -> Value {
    let names = poses.skeleton().names();
    let source = poses.originals();
    let (ground, feet) = mokey_core::contact::feet_of(poses);
    let of = |s: mokey_core::contact::Skate| json!({"ratio": s.ratio(), "pairs": s.pairs, "contact_pairs": s.contact_pairs, "skating_pairs": s.skating_pairs});
    let contacts: Vec<Value> = feet
        .iter()
        .map(|f| {
            json!({
                "side": f.side,
                "markers": f.markers.iter().map(|&m| names[m].as_str()).collect::<Vec<_>>(),
                "contacts": f.contacts,
            })
        })
        .collect();
    json!({
        "feet": ground.feet.iter().map(|&(m, _)| names[m].as_str()).collect::<Vec<_>>(),
        "contacts": contacts,
        "events": mokey_core::contact::events(&feet, poses.frame_count()),
        "up": match ground.up { mokey_core::axes::Up::Y => "y", mokey_core::axes::Up::Z => "z" },
        "source": of(ground.skate(source, source)),
        "recovered": of(ground.skate(source, recovered)),
    })
}
