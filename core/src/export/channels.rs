//! Per-channel key times out as glTF (issue 29, part 1): each marker's
//! `translation` channel with its own key frames ([`ChannelKeys`]), which
//! is what glTF's samplers hold anyway (one input accessor per channel).
//! Linear: the source's positions at the keys; cubic: each segment's two
//! tangents fitted by least squares to the marker's samples inside, as
//! Mokey's cubic recovery fits them. A key where the source lacks the
//! sample is left out, as for pose key frames.

use glam::DVec3;

use super::{
    Assembled, Channel, ExportError, Exported, Format, Node, Path, assemble, play_back, to_gltf,
};
use crate::axes::Up;
use crate::channels::ChannelCurves;
use crate::diagnostics::{Warning, WarningCode};
use crate::measure::measure;
use crate::motion::is_present;
use crate::pose::Poses;
use crate::recover::Recovery;

/// The glTF asset of per-channel keys on a marker take (`poses` in the
/// markers mode, one channel per curve of `curves`, its keys and, for
/// cubic recovery, its fitted tangents).
///
/// # Errors
/// A skeletal take or slerp (per-channel keys are markers' positions), an
/// empty take, or a buffer too large.
pub fn gltf_channels(
    poses: &Poses,
    curves: &ChannelCurves,
    name: &str,
    format: &Format<'_>,
) -> Result<Exported, ExportError> {
    let recovery = curves.recovery;
    if poses.rig().local || recovery == Recovery::Slerp {
        return Err(ExportError::PerChannel);
    }
    let frames = poses.frame_count();
    let n = poses.node_count();
    if frames == 0 {
        return Err(ExportError::Empty);
    }
    let up = Up::detect(poses.originals(), n, frames);
    let metres = poses.metres_per_unit();
    let rate = poses.rate_hz();
    let time = |f: usize| (f as f64 / rate) as f32;
    let seconds = |f: usize| f64::from(time(f));
    let vector = |v: DVec3| {
        let [x, y, z] = to_gltf(v, metres, up);
        [x, y, z, 0.0]
    };
    let names = poses.skeleton().names();
    let mut nodes: Vec<Node> = names
        .iter()
        .map(|m| Node {
            name: m.clone(),
            ..Node::default()
        })
        .collect();
    let mut channels = Vec::new();
    for c in &curves.curves {
        let node = c.marker;
        let frames = c.keys.clone();
        let cubic = !c.tangents.is_empty();
        let values = if cubic {
            let mut out = vec![[0.0f32; 4]; 3 * frames.len()];
            for (k, &x) in c.values.iter().enumerate() {
                out[3 * k + 1] = vector(x);
            }
            for (k, d) in c.tangents.iter().enumerate() {
                let chord = c.values[k + 1] - c.values[k];
                let duration = seconds(frames[k + 1]) - seconds(frames[k]);
                out[3 * k + 2] = vector((chord + d[0]) / duration);
                out[3 * (k + 1)] = vector((chord + d[1]) / duration);
            }
            out
        } else {
            c.values.iter().map(|&x| vector(x)).collect()
        };
        let first = vector(c.values[0]);
        nodes[node].translation = Some([first[0], first[1], first[2]]);
        nodes[node].mesh = true;
        channels.push(Channel {
            node,
            path: Path::Translation,
            frames,
            values,
            cubic,
        });
    }
    nodes.push(Node {
        name: name.to_owned(),
        children: (0..n).collect(),
        ..Node::default()
    });
    let extras = serde_json::json!({
        "mokey": {
            "units": "metres",
            "up": "+Y",
            "metres_per_source_unit": metres,
            "turned_from_z_up": up == Up::Z,
            "axes": if up == Up::Z { "source (x, y, z) written as (x, z, -y)" } else { "source axes kept" },
            "recovery": recovery.as_str(),
            "keys": "per channel: each marker its own key frames, one budget shared (Lagrange split)",
            "frames": frames,
            "rate_hz": rate,
            "gaps": "a channel has keys only at its key frames where the source has the sample",
        }
    });
    let Assembled {
        bytes,
        compressed,
        grid_m,
        short_rotations,
    } = assemble(&mut nodes, &mut channels, name, &time, &extras, format)?;
    let written = play_back(poses, &nodes, &channels, &time, up);
    let total: usize = channels.iter().map(|c| c.frames.len()).sum();
    // The key-frame count the measures carry: the mean per channel.
    let per_channel = total.div_ceil(channels.len().max(1));
    // A marker the source has, but at none of its keys, has no channel:
    // not measured, and said so.
    let keyless: Vec<usize> = (0..n)
        .filter(|&node| {
            !channels.iter().any(|c| c.node == node)
                && (0..frames).any(|f| is_present(poses.original(f)[node]))
        })
        .collect();
    let measures = if keyless.is_empty() {
        measure(poses, &written, per_channel, 0)
    } else {
        measure(&poses.without_nodes(&keyless), &written, per_channel, 0)
    };
    let mut warnings = Vec::new();
    if !keyless.is_empty() {
        let list: Vec<&str> = keyless.iter().map(|&k| names[k].as_str()).collect();
        warnings.push(Warning::new(
            WarningCode::KeylessMarker,
            format!(
                "{} markers have a sample in the source but none at their keys, so no keys in the glTF and no error measured: {}",
                keyless.len(),
                list.join(", ")
            ),
        ));
    }
    Ok(Exported {
        bytes,
        nodes: nodes.len(),
        keys: total,
        channels: channels.len(),
        turned_from_z_up: up == Up::Z,
        hierarchy: false,
        grid_m,
        compressed,
        short_rotations,
        measures,
        warnings,
    })
}
