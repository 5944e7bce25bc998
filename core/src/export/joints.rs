//! Per-channel keys on a skeleton out as glTF (issue 29, part 1): the
//! joint tree as the slerp export writes it (each joint's rest offset as
//! its translation), each joint's `rotation` channel with its own key
//! frames and the root's `translation` channel with its own
//! ([`crate::channels::joint_tables`]'s channels: joint `j`'s rotation is
//! channel `j`, the root's path channel `n`), the source's values at the
//! keys. LINEAR for slerp (lerp on the path); CUBICSPLINE for cubic, with
//! the offsets [`JointCurves`] fitted.

use glam::{DQuat, DVec3, DVec4};

use super::curves::curve_keys;
use super::{
    Assembled, Channel, ExportError, Exported, Format, Node, Path, assemble, play_back, tree,
};
use crate::axes::Up;
use crate::channels::JointCurves;
use crate::measure::measure;
use crate::pose::Poses;
use crate::recover::Recovery;

/// The glTF asset of a skeleton's per-channel keys (`poses` in the
/// skeletal mode).
///
/// # Errors
/// Not a skeletal take, keys for other channels than its joints and root,
/// an empty take, or a buffer too large.
pub fn gltf_joint_channels(
    poses: &Poses,
    curves: &JointCurves,
    name: &str,
    format: &Format<'_>,
) -> Result<Exported, ExportError> {
    let keys = &curves.keys;
    let cubic = curves.recovery == Recovery::Cubic;
    let rig = poses.rig();
    let frames = poses.frame_count();
    let n = poses.node_count();
    if !rig.local || keys.markers != (0..=n).collect::<Vec<_>>() {
        return Err(ExportError::PerChannel);
    }
    if frames == 0 {
        return Err(ExportError::Empty);
    }
    let skeleton = &rig.skeleton;
    let up = Up::detect(poses.originals(), n, frames);
    let metres = poses.metres_per_unit();
    let rate = poses.rate_hz();
    let time = |f: usize| (f as f64 / rate) as f32;
    let seconds = |f: usize| f64::from(time(f));
    let rotation = tree::rotation;
    let root = skeleton.root();
    let mut nodes: Vec<Node> = skeleton
        .names()
        .iter()
        .enumerate()
        .map(|(j, joint)| {
            let t = if j == root {
                poses.root_path()[0] * metres
            } else {
                rig.reference[j] * (poses.lengths(0)[j] * metres)
            };
            Node {
                name: joint.clone(),
                mesh: true,
                translation: Some([t.x as f32, t.y as f32, t.z as f32]),
                rotation: Some(rotation(poses.rotations(0)[j])),
                ..Node::default()
            }
        })
        .collect();
    for j in 0..n {
        if let Some(p) = skeleton.parent(j) {
            nodes[p].children.push(j);
        }
    }
    let mut channels = Vec::with_capacity(n + 1);
    // Segment k of a channel starts at its key k.
    let segment_of = |frames: &[usize], fa: usize| frames.binary_search(&fa).ok();
    for (j, own) in keys.keys.iter().enumerate().take(n) {
        // Each key on the same side as the one before: glTF's slerp then
        // takes the short arc, as Mokey's does. A turn was fitted on the
        // source's signs (each segment's end on its start's side), so a
        // segment whose start was given the other sign takes it negated.
        let aligned = tree::short_arc(curves.rotations[j].iter().copied());
        let curve = cubic && own.len() >= 2;
        let values: Vec<[f32; 4]> = if curve {
            let vec4 = |q: DQuat| DVec4::new(q.x, q.y, q.z, q.w);
            curve_keys(
                own,
                &|k| vec4(aligned[k].0),
                &|k| curves.turns[j][k].map(|d| d * aligned[k].1),
                &|fa, _| segment_of(own, fa),
                &seconds,
            )
        } else {
            aligned.iter().map(|(q, _)| rotation(*q)).collect()
        };
        if values.iter().any(|v| *v != values[usize::from(curve)]) {
            channels.push(Channel {
                node: j,
                path: Path::Rotation,
                frames: own.clone(),
                values,
                cubic: curve,
            });
        }
    }
    let path = &keys.keys[n];
    let at = |k: usize| curves.roots[k] * metres;
    let curve = cubic && path.len() >= 2;
    let values: Vec<[f32; 4]> = if curve {
        curve_keys(
            path,
            &|k| at(k).extend(0.0),
            &|k| curves.path[k].map(|d: DVec3| (d * metres).extend(0.0)),
            &|fa, _| segment_of(path, fa),
            &seconds,
        )
    } else {
        (0..path.len())
            .map(|k| {
                let t = at(k);
                [t.x as f32, t.y as f32, t.z as f32, 0.0]
            })
            .collect()
    };
    if values.iter().any(|v| *v != values[usize::from(curve)]) {
        channels.push(Channel {
            node: root,
            path: Path::Translation,
            frames: path.clone(),
            values,
            cubic: curve,
        });
    }
    nodes.push(tree::take_root(name, root, up));
    let extras = serde_json::json!({
        "mokey": {
            "units": "metres",
            "up": "+Y",
            "metres_per_source_unit": metres,
            "turned_from_z_up": up == Up::Z,
            "axes": if up == Up::Z { "the take's root node turns +Z up to +Y" } else { "source axes kept" },
            "recovery": curves.recovery.as_str(),
            "keys": "per channel: each joint's rotation and the root's path their own key frames, one budget shared (Lagrange split on each channel's bound of the node error it adds)",
            "frames": frames,
            "rate_hz": rate,
            "hierarchy": true,
        }
    });
    let Assembled {
        bytes,
        compressed,
        grid_m,
        short_rotations,
    } = assemble(&mut nodes, &mut channels, name, &time, &extras, format)?;
    let written = play_back(poses, &nodes, &channels, &time, up);
    let total: usize = keys.keys.iter().map(Vec::len).sum();
    let per_channel = total.div_ceil(keys.keys.len().max(1));
    let measures = measure(poses, &written, per_channel, 0);
    Ok(Exported {
        bytes,
        nodes: nodes.len(),
        keys: channels.iter().map(|c| c.frames.len()).sum(),
        channels: channels.len(),
        turned_from_z_up: up == Up::Z,
        hierarchy: true,
        grid_m,
        compressed,
        short_rotations,
        measures,
        warnings: Vec::new(),
    })
}
