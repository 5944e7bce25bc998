//! `mokey recover`: the full-rate motion from a key-frame file.

use std::path::Path;

use anyhow::{Context as _, Result};

use crate::commands::write_trc;
use crate::input::{InputError, sidecar_path};

pub(crate) fn run(
    keys: &Path,
    output: &Path,
    fill_gaps: bool,
    limits: mokey_core::cost::Limits,
) -> Result<()> {
    let bytes = std::fs::read(keys)
        .map_err(|e| InputError(format!("{}: cannot read: {e}", keys.display())))?;
    if bytes.starts_with(mokey_core::keyfile::CHANNEL_MAGIC) {
        return per_channel(keys, &bytes, output, fill_gaps, limits);
    }
    if bytes.starts_with(mokey_core::keyfile::JOINT_MAGIC) {
        return per_joint(keys, &bytes, output, limits);
    }
    let file = mokey_core::keyfile::KeyFile::from_bytes(&bytes)
        .map_err(|e| InputError(format!("{}: {e}", keys.display())))?;
    // The recovered positions, and the TRC text of them: refused before
    // either is allocated when they would pass the limit.
    let need = file.recovery_bytes().saturating_mul(4);
    if need > limits.max_bytes {
        return Err(InputError(format!(
            "{}: {} frames × {} nodes need about {} to recover, above the limit of {} (--max-memory)",
            keys.display(),
            file.frames,
            file.rig.node_count(),
            mokey_core::cost::human_bytes(need),
            mokey_core::cost::human_bytes(limits.max_bytes)
        ))
        .into());
    }
    let positions = if fill_gaps {
        file.recover()
    } else {
        file.recover_as_source()
    };
    match &file.presence {
        None => eprintln!(
            "mokey: warning: {}: a key-frame file of version 1 to 3 does not record which samples the source had; every sample is written",
            keys.display()
        ),
        Some(mask) if fill_gaps && !mask.is_full() => eprintln!(
            "mokey: warning: {}: --fill-gaps: {} holds {} samples the source does not have, filled by the representation",
            keys.display(),
            output.display(),
            mask.missing_count()
        ),
        Some(_) => {}
    }
    let frames = file.frames;
    let timing = Timing {
        rate_hz: file.rate_hz,
        first_frame_number: file.first_frame_number,
        first_time_secs: file.first_time_secs,
        units: &file.units,
    };
    write_trc(output, &timing.motion(file.rig.skeleton.names(), positions))?;
    write_hierarchy(output, &file.rig.skeleton)?;
    let (keys_n, refs) = file.counts();
    outln!(
        "wrote {}: {frames} frames from {keys_n} key frames and {refs} reference frames ({})",
        output.display(),
        file.algorithm
    );
    Ok(())
}

/// A per-channel key file (`extract --per-channel -o`): each marker on its
/// own keys.
fn per_channel(
    keys: &Path,
    bytes: &[u8],
    output: &Path,
    fill_gaps: bool,
    limits: mokey_core::cost::Limits,
) -> Result<()> {
    let file = mokey_core::keyfile::ChannelFile::from_bytes(bytes)
        .map_err(|e| InputError(format!("{}: {e}", keys.display())))?;
    let frames = file.frames();
    let need = (frames as u64)
        .saturating_mul(file.names.len() as u64)
        .saturating_mul(24 * 4);
    if need > limits.max_bytes {
        return Err(InputError(format!(
            "{}: {frames} frames × {} markers need about {} to recover, above the limit of {} (--max-memory)",
            keys.display(),
            file.names.len(),
            mokey_core::cost::human_bytes(need),
            mokey_core::cost::human_bytes(limits.max_bytes)
        ))
        .into());
    }
    let positions = if fill_gaps {
        if !file.presence.is_full() {
            eprintln!(
                "mokey: warning: {}: --fill-gaps: {} holds {} samples the source does not have, filled by each marker's curve",
                keys.display(),
                output.display(),
                file.presence.missing_count()
            );
        }
        file.curves.positions()
    } else {
        file.recover_as_source()
    };
    let timing = Timing {
        rate_hz: file.rate_hz,
        first_frame_number: file.first_frame_number,
        first_time_secs: file.first_time_secs,
        units: &file.units,
    };
    write_trc(output, &timing.motion(&file.names, positions))?;
    outln!(
        "wrote {}: {frames} frames from {} markers' own keys ({} in all, {} recovery)",
        output.display(),
        file.curves.curves.len(),
        file.curves.total_keys(),
        file.curves.recovery.as_str()
    );
    Ok(())
}

/// A per-joint key file (`extract --per-channel -o` on a skeleton): each
/// joint's rotation and the root's path on their own keys. A skeleton has
/// every sample, so there are no gaps to keep or fill.
fn per_joint(
    keys: &Path,
    bytes: &[u8],
    output: &Path,
    limits: mokey_core::cost::Limits,
) -> Result<()> {
    let file = mokey_core::keyfile::JointFile::from_bytes(bytes)
        .map_err(|e| InputError(format!("{}: {e}", keys.display())))?;
    let c = &file.curves;
    let nodes = c.rig.node_count();
    let need = (c.frames as u64)
        .saturating_mul(nodes as u64)
        .saturating_mul(24 * 4);
    if need > limits.max_bytes {
        return Err(InputError(format!(
            "{}: {} frames × {nodes} joints need about {} to recover, above the limit of {} (--max-memory)",
            keys.display(),
            c.frames,
            mokey_core::cost::human_bytes(need),
            mokey_core::cost::human_bytes(limits.max_bytes)
        ))
        .into());
    }
    let timing = Timing {
        rate_hz: file.rate_hz,
        first_frame_number: file.first_frame_number,
        first_time_secs: file.first_time_secs,
        units: &file.units,
    };
    write_trc(
        output,
        &timing.motion(c.rig.skeleton.names(), c.positions()),
    )?;
    write_hierarchy(output, &c.rig.skeleton)?;
    outln!(
        "wrote {}: {} frames from {nodes} joints' and the root path's own keys ({} in all, {} recovery)",
        output.display(),
        c.frames,
        c.total_keys(),
        c.recovery.as_str()
    );
    Ok(())
}

/// A key file's clock and units, which the recovered TRC carries.
struct Timing<'a> {
    rate_hz: f64,
    first_frame_number: i64,
    first_time_secs: f64,
    units: &'a str,
}

impl Timing<'_> {
    /// The take of `positions` (frame after frame) for `names`, numbered
    /// and timed from the file's first frame (the readers checked that
    /// these do not overflow).
    fn motion(&self, names: &[String], positions: Vec<glam::DVec3>) -> mokey_core::Motion {
        let frames = positions.len() / names.len().max(1);
        mokey_core::Motion::new(
            names.to_vec(),
            self.rate_hz,
            mokey_core::Units::new(self.units.to_owned()),
            (0..frames as i64)
                .map(|k| self.first_frame_number.saturating_add(k))
                .collect(),
            (0..frames)
                .map(|k| self.first_time_secs + k as f64 / self.rate_hz)
                .collect(),
            positions,
        )
    }
}

/// The skeleton beside a recovered TRC (`NAME.trc.hierarchy`).
fn write_hierarchy(output: &Path, skeleton: &mokey_core::skeleton::Skeleton) -> Result<()> {
    let sidecar = sidecar_path(output);
    std::fs::write(&sidecar, skeleton.to_hierarchy_text())
        .with_context(|| format!("{}: cannot write", sidecar.display()))
}
