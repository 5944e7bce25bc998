//! Key frames out as glTF 2.0 (issue 25): one asset, one animation that
//! holds only the key frames (every anchor: key and reference frames), at
//! their times in seconds, for Blender, three.js, Babylon, Godot and the
//! game engines' importers.
//!
//! What is written:
//! - **linear recovery** (what glTF's `LINEAR` sampler does to a
//!   `translation`: lerp): one node per marker (or joint), named exactly as
//!   it, under one root node named for the take, each with a `translation`
//!   channel: the recovered position at each anchor;
//! - **slerp recovery in the skeletal mode** (BVH, HTR): the joint
//!   hierarchy as nodes, each with its rest offset (bone length × rest
//!   direction) as its translation and a `rotation` channel of its local
//!   rotation at each anchor (glTF's `LINEAR` on a rotation is slerp, and
//!   consecutive keys are sign-aligned so it takes Mokey's short arc), the
//!   root's `translation` channel, and a translation channel on a bone
//!   whose length changes; that is Mokey's slerp recovery exactly;
//!   (marker-mode slerp moves world swings, which no node tree plays: it is
//!   refused);
//! - a channel has a key only where the source has the sample at that
//!   anchor (nothing invented, issue 7), so a marker's gaps at anchors are
//!   gaps in its keys, and glTF's player interpolates across them; a marker
//!   the source has at no anchor gets no channel (a warning names it);
//! - metres, +Y up: a +Z-up capture (detected, [`crate::axes::Up`]) is
//!   turned by −90° about X, (x, y, z) → (x, z, −y) (in the values for
//!   markers, as the take's root node's rotation for a hierarchy), and
//!   `asset.extras` says so; times are frame / rate, from 0;
//! - keys sharing their times share one input accessor.
//!
//! The error reported ([`Exported::measures`]) is that of the animation as
//! written: the f32 keys played back by glTF's rule at every source frame,
//! turned back into the source's units and axes, measured as every other
//! recovery is. The tests play the file back with three.js, which nobody
//! here wrote, and find the same error.

use glam::{DQuat, DVec3, DVec4};

use crate::axes::Up;
use crate::diagnostics::{Warning, WarningCode};
use crate::keyfile::KeyFile;
use crate::measure::{Measures, measure};
use crate::motion::is_present;
use crate::pose::Poses;
use crate::recover::{Anchor, Recovery};

mod channels;
mod curves;
mod document;
mod joints;
mod playback;
mod sphere;
mod storage;
mod tree;

pub use channels::gltf_channels;
pub use joints::gltf_joint_channels;
pub use storage::{Codec, Format, grid_for};

use curves::{cubic_keys, curve_keys};
use playback::play_back;

/// How the asset is written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Container {
    /// `.glb`: the JSON and the buffer in one binary file.
    Binary,
    /// `.gltf`: JSON, the buffer inside it as a base64 data URI.
    Json,
}

/// What [`gltf()`] wrote.
#[derive(Clone, Debug)]
pub struct Exported {
    pub bytes: Vec<u8>,
    /// Channels (a node's translation or rotation), and all nodes (the
    /// take's root included).
    pub channels: usize,
    pub nodes: usize,
    /// Keys over all channels.
    pub keys: usize,
    /// Whether the capture was +Z up and was turned to glTF's +Y.
    pub turned_from_z_up: bool,
    /// Whether the asset is the joint hierarchy with rotation channels
    /// (slerp in the skeletal mode), else one translating node per marker.
    pub hierarchy: bool,
    /// The grid translation keys were rounded to (metres), if any.
    pub grid_m: Option<f64>,
    /// Whether the animation's buffer views are `EXT_meshopt_compression`'s.
    pub compressed: bool,
    /// Whether LINEAR rotations are stored as normalised 16-bit integers.
    pub short_rotations: bool,
    /// The animation as written, played back at every source frame and
    /// measured against the source.
    pub measures: Measures,
    pub warnings: Vec<Warning>,
}

/// Why a take cannot be exported (yet).
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum ExportError {
    #[error(
        "glTF export writes linear recovery, cubic recovery (CUBICSPLINE), and slerp in the skeletal mode (BVH, HTR: the joint hierarchy with rotation channels); {0} is not one a glTF node tree can play: ask for --recovery linear or cubic, or --mode skeletal on a BVH or HTR"
    )]
    Recovery(&'static str),
    #[error("the take has no frames")]
    Empty,
    #[error(
        "per-channel keys are markers' positions under linear or cubic recovery, or a skeleton's joint rotations under slerp"
    )]
    PerChannel,
    #[error("the glTF buffer would be {0} bytes, past the 4 GiB a .glb can hold")]
    TooLarge(usize),
    #[error("the glTF document does not serialise: {0}")]
    Serialise(String),
}

impl ExportError {
    /// Whether `recovery` in the skeletal mode (`skeletal`) or not can be
    /// exported; the error if not.
    ///
    /// # Errors
    /// Slerp on markers (world swings), or a recovery glTF has no sampler for.
    pub fn check(recovery: Recovery, skeletal: bool) -> Result<(), Self> {
        match (recovery, skeletal) {
            (Recovery::Linear | Recovery::Cubic, _) | (Recovery::Slerp, true) => Ok(()),
            (Recovery::Slerp, false) => Err(Self::Recovery(
                "slerp on markers (world swings of each bone)",
            )),
        }
    }
}

/// What a channel moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Path {
    Translation,
    Rotation,
}

impl Path {
    /// Values per key.
    fn width(self) -> usize {
        match self {
            Self::Translation => 3,
            Self::Rotation => 4,
        }
    }
}

/// A node of the asset, as written.
#[derive(Clone, Debug, Default)]
struct Node {
    name: String,
    children: Vec<usize>,
    translation: Option<[f32; 3]>,
    /// x, y, z, w.
    rotation: Option<[f32; 4]>,
    mesh: bool,
}

/// One animation channel's keys (translations use the first three values).
#[derive(Clone)]
struct Channel {
    node: usize,
    path: Path,
    frames: Vec<usize>,
    /// LINEAR: a value per key. CUBICSPLINE: per key its in-tangent, value
    /// and out-tangent (units per second), glTF's order.
    values: Vec<[f32; 4]>,
    cubic: bool,
}

impl Channel {
    /// Key `k`'s value.
    fn value(&self, k: usize) -> [f32; 4] {
        if self.cubic {
            self.values[3 * k + 1]
        } else {
            self.values[k]
        }
    }
}

/// The glTF asset of a take's key frames: `keyfile` holds the anchors and
/// the recovery, `recovered` the positions it recovers (frames × nodes,
/// file units), `name` names the root node and the animation.
///
/// # Errors
/// A recovery glTF cannot play ([`ExportError::check`]), an empty take, or
/// a buffer too large.
pub fn gltf(
    poses: &Poses,
    keyfile: &KeyFile,
    recovered: &[DVec3],
    name: &str,
    format: &Format<'_>,
) -> Result<Exported, ExportError> {
    let skeletal = keyfile.rig.local;
    ExportError::check(keyfile.recovery, skeletal)?;
    let frames = poses.frame_count();
    let n = poses.node_count();
    if frames == 0 {
        return Err(ExportError::Empty);
    }
    let names = poses.skeleton().names();
    let up = Up::detect(poses.originals(), n, frames);
    let metres = poses.metres_per_unit();
    let hierarchy =
        keyfile.recovery == Recovery::Slerp || (keyfile.recovery == Recovery::Cubic && skeletal);
    let anchors = keyfile.anchors();
    // Each node's keys: the anchors where the source has its sample.
    let keyed: Vec<Vec<usize>> = (0..n)
        .map(|node| {
            anchors
                .iter()
                .map(|a| a.frame)
                .filter(|&f| is_present(poses.original(f)[node]))
                .collect()
        })
        .collect();
    let (mut nodes, mut channels) = if hierarchy {
        joint_tree(poses, keyfile, &anchors, &keyed, name, up)
    } else {
        marker_nodes(poses, keyfile, recovered, &keyed, name, up)
    };
    let mut keyless = Vec::new();
    let mut keyless_nodes = Vec::new();
    for (node, marker) in names.iter().enumerate() {
        if keyed[node].is_empty() && (0..frames).any(|f| is_present(poses.original(f)[node])) {
            keyless.push(marker.clone());
            keyless_nodes.push(node);
        }
    }
    let rate = poses.rate_hz();
    let time = |f: usize| (f as f64 / rate) as f32;
    let extras = serde_json::json!({
        "mokey": {
            "units": "metres",
            "up": "+Y",
            "source_units": keyfile.units,
            "metres_per_source_unit": metres,
            "turned_from_z_up": up == Up::Z,
            "axes": if up == Up::Z { "source (x, y, z) written as (x, z, -y)" } else { "source axes kept" },
            "recovery": keyfile.recovery.as_str(),
            "algorithm": keyfile.algorithm,
            "frames": keyfile.frames,
            "rate_hz": keyfile.rate_hz,
            "hierarchy": hierarchy,
            "gaps": "a channel has keys only at key frames where the source has the sample",
            "tangents": if keyfile.recovery == Recovery::Cubic {
                "CUBICSPLINE tangents fitted by least squares to the source between each channel's keys"
            } else {
                "none (LINEAR)"
            },
        }
    });
    let Assembled {
        bytes,
        compressed,
        grid_m,
        short_rotations,
    } = assemble(&mut nodes, &mut channels, name, &time, &extras, format)?;
    let written = play_back(poses, &nodes, &channels, &time, up);
    let (keys, references) = keyfile.counts();
    let measures = if keyless_nodes.is_empty() {
        measure(poses, &written, keys, references)
    } else {
        measure(
            &poses.without_nodes(&keyless_nodes),
            &written,
            keys,
            references,
        )
    };
    let mut warnings = Vec::new();
    if !keyless.is_empty() {
        warnings.push(Warning::new(
            WarningCode::KeylessMarker,
            format!(
                "{} markers have a sample in the source but none at a key frame, so no keys in the glTF and no error measured: {}",
                keyless.len(),
                keyless.join(", ")
            ),
        ));
    }
    Ok(Exported {
        bytes,
        nodes: nodes.len(),
        keys: channels.iter().map(|c| c.frames.len()).sum(),
        channels: channels.len(),
        turned_from_z_up: up == Up::Z,
        hierarchy,
        grid_m,
        compressed,
        short_rotations,
        measures,
        warnings,
    })
}

/// What [`assemble`] wrote.
struct Assembled {
    bytes: Vec<u8>,
    /// Whether the animation's views are compressed.
    compressed: bool,
    /// The grid the values were rounded to.
    grid_m: Option<f64>,
    /// Whether LINEAR rotations are normalised `SHORT`s.
    short_rotations: bool,
}

/// The file of `nodes` (the take's root last) and `channels` as `format`
/// asks, `extras` recording how it was stored; `channels` are left as
/// written (rounded to the grid, and rotations to 16 bits, where that was
/// applied), so that what is played back is what is in the file.
///
/// With a codec, the compact file (translations on the grid; rotation
/// channels that never move by half a 16-bit step held as their node's
/// rotation, the others' LINEAR keys as normalised 16-bit integers; the
/// views through the codec where it saves) is kept only where it is
/// smaller than the plain one (the values as computed, nothing
/// compressed): on a tiny take the extension's JSON can outweigh what the
/// codec saves, and the rounding then buys nothing.
fn assemble(
    nodes: &mut [Node],
    channels: &mut Vec<Channel>,
    name: &str,
    time: &impl Fn(usize) -> f32,
    extras: &serde_json::Value,
    format: &Format<'_>,
) -> Result<Assembled, ExportError> {
    let noting = |grid: Option<f64>, short: bool| {
        let mut extras = extras.clone();
        if let Some(mokey) = extras.get_mut("mokey").and_then(|m| m.as_object_mut()) {
            mokey.insert("translation_grid_m".to_owned(), serde_json::json!(grid));
            if short {
                mokey.insert(
                    "rotations".to_owned(),
                    serde_json::json!("LINEAR rotations as normalised SHORTs, each component rounded to the nearest step"),
                );
            }
        }
        extras
    };
    let root = nodes.len() - 1;
    let named = (name, time);
    let Some(codec) = format.codec else {
        if let Some(grid) = format.grid_m {
            storage::round_to_grid(channels, grid);
        }
        let noted = noting(format.grid_m, false);
        let written = document::document(nodes, root, channels, named, &noted, false)?;
        return Ok(Assembled {
            bytes: document::write(&written.root, written.bin, format.container)?,
            compressed: false,
            grid_m: format.grid_m,
            short_rotations: false,
        });
    };
    let plain = document::document(nodes, root, channels, named, &noting(None, false), false)?;
    let plain = document::write(&plain.root, plain.bin, format.container)?;
    let mut rounded = channels.clone();
    let mut held = nodes.to_vec();
    if format.short_rotations {
        storage::hold_still(&mut held, &mut rounded);
    }
    if let Some(grid) = format.grid_m {
        storage::round_to_grid(&mut rounded, grid);
    }
    let short = format.short_rotations && storage::quantise_rotations(&mut rounded);
    let noted = noting(format.grid_m, short);
    let mut written = document::document(&held, root, &rounded, named, &noted, short)?;
    let views = &written.animation_views;
    // The codec where it saves; the 16-bit rotations and the held channels
    // may save without it.
    let coded = storage::compress(&mut written.root, &written.bin, views, codec)?;
    let compressed = coded.is_some();
    let packed = document::write(
        &written.root,
        coded.unwrap_or(written.bin),
        format.container,
    )?;
    if packed.len() < plain.len() {
        *channels = rounded;
        nodes.clone_from_slice(&held);
        return Ok(Assembled {
            bytes: packed,
            compressed,
            grid_m: format.grid_m,
            short_rotations: short,
        });
    }
    Ok(Assembled {
        bytes: plain,
        compressed: false,
        grid_m: None,
        short_rotations: false,
    })
}

/// A point of the source in glTF's metres and axes.
fn to_gltf(p: DVec3, metres: f64, up: Up) -> [f32; 3] {
    let m = p * metres;
    match up {
        Up::Y => [m.x as f32, m.y as f32, m.z as f32],
        Up::Z => [m.x as f32, m.z as f32, (-m.y) as f32],
    }
}

/// Linear or cubic recovery: a translating node per marker under the
/// take's root, the recovered positions at its keys turned into glTF's
/// space; for cubic, with each key's tangents (`cubic_keys`).
fn marker_nodes(
    poses: &Poses,
    keyfile: &KeyFile,
    recovered: &[DVec3],
    keyed: &[Vec<usize>],
    name: &str,
    up: Up,
) -> (Vec<Node>, Vec<Channel>) {
    let n = poses.node_count();
    let metres = poses.metres_per_unit();
    let names = poses.skeleton().names();
    let cubic = keyfile.recovery == Recovery::Cubic;
    let mut nodes = Vec::with_capacity(n + 1);
    let mut channels = Vec::new();
    for (node, marker) in names.iter().enumerate() {
        let frames = keyed[node].clone();
        // CUBICSPLINE needs two keys; a channel of one key is LINEAR (the
        // same constant).
        let cubic = cubic && frames.len() >= 2;
        let point = |f: usize| {
            let [x, y, z] = to_gltf(recovered[f * n + node], metres, up);
            [x, y, z, 0.0]
        };
        let values: Vec<[f32; 4]> = if cubic {
            cubic_keys(poses, keyfile, recovered, node, &frames, up)
        } else {
            frames.iter().map(|&f| point(f)).collect()
        };
        nodes.push(Node {
            name: marker.clone(),
            translation: frames.first().map(|&f| {
                let v = point(f);
                [v[0], v[1], v[2]]
            }),
            // Shown only where it has keys: a marker without any stays empty.
            mesh: !frames.is_empty(),
            ..Node::default()
        });
        if !frames.is_empty() {
            channels.push(Channel {
                node,
                path: Path::Translation,
                frames,
                values,
                cubic,
            });
        }
    }
    nodes.push(Node {
        name: name.to_owned(),
        children: (0..n).collect(),
        ..Node::default()
    });
    (nodes, channels)
}

/// Slerp in the skeletal mode: the joint tree, each joint's rest offset as
/// its translation (metres, source axes), its local rotation per anchor,
/// the root's path, under the take's root node, which turns +Z up to +Y.
fn joint_tree(
    poses: &Poses,
    keyfile: &KeyFile,
    anchors: &[Anchor],
    keyed: &[Vec<usize>],
    name: &str,
    up: Up,
) -> (Vec<Node>, Vec<Channel>) {
    let rig = &keyfile.rig;
    let skeleton = &rig.skeleton;
    let n = skeleton.len();
    let metres = poses.metres_per_unit();
    // Anchors are in frame order.
    let by_frame = |f: usize| {
        anchors
            .binary_search_by_key(&f, |a| a.frame)
            .ok()
            .map(|k| &anchors[k].pose)
    };
    let names = skeleton.names();
    let cubic = keyfile.recovery == Recovery::Cubic;
    let rate = poses.rate_hz();
    let seconds = |f: usize| f64::from((f as f64 / rate) as f32);
    // The anchor index a segment of keys starts at, when its two keys are
    // consecutive anchors (so the file's tangents are that segment's).
    let segment_of = |fa: usize, fb: usize| {
        let i = anchors.binary_search_by_key(&fa, |a| a.frame).ok()?;
        (anchors.get(i + 1)?.frame == fb).then_some(i)
    };
    let mut nodes: Vec<Node> = names
        .iter()
        .map(|joint| Node {
            name: joint.clone(),
            mesh: true,
            ..Node::default()
        })
        .collect();
    for node in 0..n {
        if let Some(p) = skeleton.parent(node) {
            nodes[p].children.push(node);
        }
    }
    let offset = |pose: &crate::pose::Pose, node: usize| -> [f32; 4] {
        let t = if skeleton.parent(node).is_none() {
            pose.root * metres
        } else {
            rig.reference[node] * (pose.lengths[node] * metres)
        };
        [t.x as f32, t.y as f32, t.z as f32, 0.0]
    };
    let rotation = tree::rotation;
    let mut channels = Vec::new();
    for (node, written) in nodes.iter_mut().enumerate().take(n) {
        let frames = keyed[node].clone();
        let first = frames
            .first()
            .and_then(|&f| by_frame(f))
            .unwrap_or(&anchors[0].pose);
        let t0 = offset(first, node);
        written.translation = Some([t0[0], t0[1], t0[2]]);
        written.rotation = Some(rotation(first.rotations[node]));
        if frames.is_empty() {
            continue;
        }
        let poses_at: Vec<_> = frames.iter().filter_map(|&f| by_frame(f)).collect();
        let translations: Vec<[f32; 4]> = poses_at.iter().map(|p| offset(p, node)).collect();
        let root = skeleton.parent(node).is_none();
        // CUBICSPLINE needs two keys; a channel of one key is LINEAR.
        let cubic = cubic && frames.len() >= 2;
        if cubic && root {
            // The root's path: CUBICSPLINE with the file's tangents.
            let values = curve_keys(
                &frames,
                &|k| {
                    let p = poses_at[k].root * metres;
                    DVec4::new(p.x, p.y, p.z, 0.0)
                },
                &|i| {
                    let d = keyfile.tangents.points[i];
                    [d[0] * metres, d[1] * metres].map(|v| v.extend(0.0))
                },
                &segment_of,
                &seconds,
            );
            channels.push(Channel {
                node,
                path: Path::Translation,
                frames: frames.clone(),
                values,
                cubic: true,
            });
        } else if translations.iter().any(|t| *t != t0) {
            channels.push(Channel {
                node,
                path: Path::Translation,
                frames: frames.clone(),
                values: translations,
                cubic: false,
            });
        }
        let aligned = tree::short_arc(poses_at.iter().map(|p| p.rotations[node]));
        let rotations: Vec<[f32; 4]> = if cubic {
            // A turn was fitted on the file's signs; a key given the other
            // sign takes its segment's turn negated, the same rotations.
            let vec4 = |q: DQuat| DVec4::new(q.x, q.y, q.z, q.w);
            curve_keys(
                &frames,
                &|k| vec4(aligned[k].0),
                &|i| {
                    let d = keyfile.tangents.turns[i * n + node];
                    let k = frames.partition_point(|&f| f < anchors[i].frame);
                    let sign = aligned.get(k).map_or(1.0, |a| a.1);
                    [d[0] * sign, d[1] * sign]
                },
                &segment_of,
                &seconds,
            )
        } else {
            aligned.iter().map(|(q, _)| rotation(*q)).collect()
        };
        if rotations
            .iter()
            .any(|r| *r != rotations[usize::from(cubic)])
        {
            channels.push(Channel {
                node,
                path: Path::Rotation,
                frames,
                values: rotations,
                cubic,
            });
        }
    }
    nodes.push(tree::take_root(name, skeleton.root(), up));
    (nodes, channels)
}
