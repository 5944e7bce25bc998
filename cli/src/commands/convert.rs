//! `mokey convert`: one format to another, gaps kept where the target can hold them.

use std::path::Path;

use anyhow::{Context as _, Result};
use mokey_core::Format;

use crate::args::ReadArgs;
use crate::input::{InputError, load, sidecar_path};

pub(crate) fn run(
    input: &Path,
    output: &Path,
    decimals: Option<usize>,
    read: ReadArgs,
) -> Result<()> {
    let loaded = load(input, read)?;
    for w in &loaded.warnings {
        eprintln!("mokey: warning: {}: {w}", input.display());
    }
    let out_format = Format::from_name(&output.to_string_lossy());
    if matches!(out_format, Some(Format::Bvh | Format::Htr)) {
        // Rotation formats from rotation data: the figure, not positions.
        let Some(figure) = &loaded.figure else {
            return Err(InputError(format!(
                "{}: a {} file holds positions only; it converts to TRC, not to {}",
                input.display(),
                loaded.format.as_str(),
                output.display()
            ))
            .into());
        };
        // Where the source had no data (HTR's no-data mark): each joint
        // missing in a frame whose parent is not, the top of each gap.
        let m = &loaded.motion;
        let n = m.marker_count();
        let mut no_data = Vec::new();
        if m.missing_count() > 0 && n == figure.joint_count() {
            for f in 0..m.frame_count() {
                for j in 0..n {
                    let parent_there = figure.parents[j].is_none_or(|p| m.position(f, p).is_some());
                    if m.position(f, j).is_none() && parent_there {
                        no_data.push((f, j));
                    }
                }
            }
        }
        let text = if out_format == Some(Format::Bvh) {
            if !no_data.is_empty() {
                eprintln!(
                    "mokey: warning: {}: BVH has no missing values: {} joint frames the source has no data for are written with the held values the representation uses",
                    output.display(),
                    no_data.len()
                );
            }
            mokey_core::bvh::write(&mokey_core::bvh::from_articulated(
                figure,
                mokey_core::articulated::EulerOrder::ZYX,
            ))
        } else {
            mokey_core::htr::write_with_gaps(
                figure,
                &mokey_core::htr::WriteOptions::default(),
                &no_data,
            )
        };
        std::fs::write(output, text)
            .with_context(|| format!("{}: cannot write", output.display()))?;
        outln!(
            "wrote {}: {} frames, {} joints",
            output.display(),
            figure.frames,
            figure.joint_count()
        );
        return Ok(());
    }
    let text = mokey_core::trc::write(
        &loaded.motion,
        &mokey_core::trc::WriteOptions {
            decimals,
            embedded_hierarchy: None,
        },
    );
    std::fs::write(output, text).with_context(|| format!("{}: cannot write", output.display()))?;
    // A tree the file gave (not one we guessed) travels with it as a sidecar.
    if loaded.skeleton.source != mokey_core::SkeletonSource::Inferred {
        let sidecar = sidecar_path(output);
        std::fs::write(&sidecar, loaded.skeleton.to_hierarchy_text())
            .with_context(|| format!("{}: cannot write", sidecar.display()))?;
    }
    outln!(
        "wrote {}: {} frames, {} markers",
        output.display(),
        loaded.motion.frame_count(),
        loaded.motion.marker_count()
    );
    Ok(())
}
