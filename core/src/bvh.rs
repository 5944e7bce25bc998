//! BVH (Biovision hierarchy) files: the joint tree, offsets and Euler
//! channels in any order per joint, and forward kinematics to joint
//! positions (thesis §8.2).
//!
//! Conventions, as the common exporters (MotionBuilder, CMU's cgspeed
//! conversion, Blender) write them:
//! - a joint's local rotation is the product of its rotation channels in
//!   the order they are listed (`Zrotation Xrotation Yrotation` is
//!   R = Rz·Rx·Ry acting on column vectors), in degrees;
//! - a joint with position channels is translated by them (they replace its
//!   OFFSET on those axes); any other joint by its OFFSET;
//! - an `End Site` becomes a node named `<parent>_End` (numbered when a
//!   joint has several), positioned by its OFFSET.
//!
//! BVH carries no length unit: positions are kept as written and taken to be
//! centimetres (what MotionBuilder and Mixamo write), with a warning.

use glam::{DQuat, DVec3};

use crate::articulated::{Articulated, EulerOrder};
use crate::diagnostics::{ParseError, Warning, WarningCode};
use crate::motion::{Motion, Units};
use crate::skeleton::{Skeleton, SkeletonSource};

/// One channel of a joint.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Channel {
    Position(usize),
    Rotation(usize),
}

/// A node of the hierarchy: a joint (with channels) or an end site.
#[derive(Clone, Debug, PartialEq)]
pub struct Node {
    pub name: String,
    pub parent: Option<usize>,
    pub offset: DVec3,
    pub channels: Vec<Channel>,
    /// Index of this node's first channel in a motion row.
    pub first_channel: usize,
    pub end_site: bool,
}

/// A read BVH file.
#[derive(Clone, Debug)]
pub struct BvhFile {
    pub nodes: Vec<Node>,
    pub frame_time_secs: f64,
    /// Channel values, frame-major.
    pub values: Vec<f64>,
    pub channel_count: usize,
    pub frames: usize,
    pub warnings: Vec<Warning>,
}

impl BvhFile {
    /// Joints (nodes with channels or children), end sites excluded.
    #[must_use]
    pub fn joint_count(&self) -> usize {
        self.nodes.iter().filter(|n| !n.end_site).count()
    }

    /// The frame rate: 1 / Frame Time, snapped to a whole number of hertz
    /// when within 0.1 % of one (Frame Time is usually a rounded 1/rate:
    /// `.0083333` for 120 Hz).
    #[must_use]
    pub fn rate_hz(&self) -> f64 {
        let rate = 1.0 / self.frame_time_secs;
        let whole = rate.round();
        if whole > 0.0 && (rate - whole).abs() <= 1e-3 * whole {
            whole
        } else {
            rate
        }
    }

    /// The skeleton of every node.
    ///
    /// # Errors
    /// Not a tree (cannot happen for a file that parsed: it is built nested).
    pub fn skeleton(&self) -> Result<Skeleton, crate::skeleton::SkeletonError> {
        Skeleton::from_parents(
            self.nodes.iter().map(|n| n.name.clone()).collect(),
            self.nodes.iter().map(|n| n.parent).collect(),
            SkeletonSource::File,
        )
    }

    /// Each node's local translation and rotation in one frame.
    fn local(&self, frame: usize, node: &Node) -> (DVec3, DQuat) {
        let row = &self.values[frame * self.channel_count..(frame + 1) * self.channel_count];
        let mut t = node.offset;
        let mut q = DQuat::IDENTITY;
        for (k, ch) in node.channels.iter().enumerate() {
            let v = row[node.first_channel + k];
            match ch {
                Channel::Position(axis) => t[*axis] = v,
                Channel::Rotation(axis) => {
                    let a = v.to_radians();
                    let r = match axis {
                        0 => DQuat::from_rotation_x(a),
                        1 => DQuat::from_rotation_y(a),
                        _ => DQuat::from_rotation_z(a),
                    };
                    q *= r;
                }
            }
        }
        (t, q)
    }

    /// The figure as local translations and rotations per frame (end sites
    /// are joints with no rotation), for the skeletal mode and for writing
    /// other formats.
    #[must_use]
    pub fn articulated(&self) -> Articulated {
        let n = self.nodes.len();
        let mut translations = Vec::with_capacity(self.frames * n);
        let mut rotations = Vec::with_capacity(self.frames * n);
        for f in 0..self.frames {
            for node in &self.nodes {
                let (t, q) = self.local(f, node);
                translations.push(t);
                rotations.push(q);
            }
        }
        Articulated {
            names: self.nodes.iter().map(|n| n.name.clone()).collect(),
            parents: self.nodes.iter().map(|n| n.parent).collect(),
            rest: self.nodes.iter().map(|n| n.offset).collect(),
            frames: self.frames,
            rate_hz: self.rate_hz(),
            units: Units::new("cm"),
            translations,
            rotations,
        }
    }

    /// Forward kinematics: every node's position in every frame, as a
    /// motion (the figure's, timed by the file's own Frame Time).
    #[must_use]
    pub fn to_motion(&self) -> Motion {
        let mut motion = self.articulated().forward();
        motion.times_secs = (0..self.frames)
            .map(|k| k as f64 * self.frame_time_secs)
            .collect();
        motion
    }
}

/// Reads a BVH file from its bytes.
///
/// # Errors
/// The line and what was expected: a malformed hierarchy, several roots, an
/// unknown channel, a motion row with the wrong number of values.
pub fn read(bytes: &[u8]) -> Result<BvhFile, ParseError> {
    let text = String::from_utf8_lossy(bytes);
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l.trim()));
    let mut nodes: Vec<Node> = Vec::new();
    let mut stack: Vec<usize> = Vec::new();
    let mut channel_count = 0usize;
    let mut warnings = Vec::new();
    let mut roots = 0usize;
    let mut last_line;
    // HIERARCHY
    loop {
        let Some((n, line)) = lines.next() else {
            return Err(ParseError::in_file(
                "the file is empty; expected `HIERARCHY`",
            ));
        };
        last_line = n;
        if line.is_empty() {
            continue;
        }
        if !line.eq_ignore_ascii_case("HIERARCHY") {
            return Err(ParseError::at_line(
                n,
                format!("expected `HIERARCHY`, found {line:?}"),
            ));
        }
        break;
    }
    let mut pending: Option<usize> = None; // node waiting for its `{`
    let mut end_counts: std::collections::HashMap<usize, usize> = std::collections::HashMap::new();
    loop {
        let Some((n, line)) = lines.next() else {
            return Err(ParseError::at_line(
                last_line + 1,
                "the file ends in the hierarchy; expected `MOTION`",
            ));
        };
        last_line = n;
        if line.is_empty() {
            continue;
        }
        let mut words = line.split_whitespace();
        let head = words.next().unwrap_or("");
        match head.to_ascii_uppercase().as_str() {
            "ROOT" | "JOINT" => {
                let name = words.collect::<Vec<_>>().join(" ");
                if name.is_empty() {
                    return Err(ParseError::at_line(
                        n,
                        format!("expected a name after `{head}`"),
                    ));
                }
                let is_root = head.eq_ignore_ascii_case("ROOT");
                if is_root {
                    roots += 1;
                    if roots > 1 || !stack.is_empty() {
                        return Err(ParseError::at_line(
                            n,
                            format!(
                                "a second root `{name}`: Mokey reads one skeleton per BVH file"
                            ),
                        ));
                    }
                } else if stack.is_empty() {
                    return Err(ParseError::at_line(
                        n,
                        format!("`JOINT {name}` outside any joint; expected `ROOT` first"),
                    ));
                }
                nodes.push(Node {
                    name,
                    parent: stack.last().copied(),
                    offset: DVec3::ZERO,
                    channels: Vec::new(),
                    first_channel: channel_count,
                    end_site: false,
                });
                pending = Some(nodes.len() - 1);
            }
            "END" => {
                let Some(&parent) = stack.last() else {
                    return Err(ParseError::at_line(n, "`End Site` outside any joint"));
                };
                let k = end_counts.entry(parent).or_insert(0);
                *k += 1;
                let name = if *k == 1 {
                    format!("{}_End", nodes[parent].name)
                } else {
                    format!("{}_End{}", nodes[parent].name, k)
                };
                nodes.push(Node {
                    name,
                    parent: Some(parent),
                    offset: DVec3::ZERO,
                    channels: Vec::new(),
                    first_channel: channel_count,
                    end_site: true,
                });
                pending = Some(nodes.len() - 1);
            }
            "{" => {
                let Some(node) = pending.take() else {
                    return Err(ParseError::at_line(n, "`{` with no joint before it"));
                };
                stack.push(node);
            }
            "}" => {
                if stack.pop().is_none() {
                    return Err(ParseError::at_line(n, "`}` with no open joint"));
                }
            }
            "OFFSET" => {
                let Some(&node) = stack.last() else {
                    return Err(ParseError::at_line(n, "`OFFSET` outside any joint"));
                };
                let v: Vec<&str> = words.collect();
                let parsed: Option<Vec<f64>> = v.iter().map(|w| w.parse::<f64>().ok()).collect();
                match parsed.as_deref() {
                    Some([x, y, z]) => nodes[node].offset = DVec3::new(*x, *y, *z),
                    _ => {
                        return Err(ParseError::at_line(
                            n,
                            format!(
                                "expected three numbers after `OFFSET`, found {:?}",
                                v.join(" ")
                            ),
                        ));
                    }
                }
            }
            "CHANNELS" => {
                let Some(&node) = stack.last() else {
                    return Err(ParseError::at_line(n, "`CHANNELS` outside any joint"));
                };
                if nodes[node].end_site {
                    return Err(ParseError::at_line(n, "an `End Site` has no channels"));
                }
                let count = words
                    .next()
                    .and_then(|w| w.parse::<usize>().ok())
                    .ok_or_else(|| {
                        ParseError::at_line(n, "expected a channel count after `CHANNELS`")
                    })?;
                let names: Vec<&str> = words.collect();
                if names.len() != count {
                    return Err(ParseError::at_line(
                        n,
                        format!("`CHANNELS {count}` lists {} channels", names.len()),
                    ));
                }
                let mut channels = Vec::with_capacity(count);
                for name in names {
                    let lower = name.to_ascii_lowercase();
                    let axis = match lower.as_bytes().first() {
                        Some(b'x') => 0,
                        Some(b'y') => 1,
                        Some(b'z') => 2,
                        _ => {
                            return Err(ParseError::at_line(
                                n,
                                format!(
                                    "unknown channel {name:?} (expected Xposition … Zrotation)"
                                ),
                            ));
                        }
                    };
                    channels.push(match &lower[1..] {
                        "position" => Channel::Position(axis),
                        "rotation" => Channel::Rotation(axis),
                        _ => {
                            return Err(ParseError::at_line(
                                n,
                                format!(
                                    "unknown channel {name:?} (expected Xposition … Zrotation)"
                                ),
                            ));
                        }
                    });
                }
                nodes[node].first_channel = channel_count;
                channel_count += channels.len();
                nodes[node].channels = channels;
            }
            "MOTION" => {
                if !stack.is_empty() {
                    return Err(ParseError::at_line(
                        n,
                        format!(
                            "`MOTION` with {} joints still open; expected `}}`",
                            stack.len()
                        ),
                    ));
                }
                if nodes.is_empty() {
                    return Err(ParseError::at_line(n, "`MOTION` before any `ROOT`"));
                }
                break;
            }
            _ => {
                return Err(ParseError::at_line(
                    n,
                    format!(
                        "expected ROOT, JOINT, End Site, OFFSET, CHANNELS, braces or MOTION, found {line:?}"
                    ),
                ));
            }
        }
    }
    // MOTION header: `Frames: N` and `Frame Time: t`, any spacing.
    let mut header_frames: Option<usize> = None;
    let mut frame_time: Option<f64> = None;
    while header_frames.is_none() || frame_time.is_none() {
        let Some((n, line)) = lines.next() else {
            return Err(ParseError::at_line(
                last_line + 1,
                "the file ends before `Frames:` and `Frame Time:`",
            ));
        };
        last_line = n;
        if line.is_empty() {
            continue;
        }
        let (key, value) = line.split_once(':').ok_or_else(|| {
            ParseError::at_line(
                n,
                format!("expected `Frames:` or `Frame Time:`, found {line:?}"),
            )
        })?;
        let key = key.trim().to_ascii_lowercase();
        let value = value.trim();
        match key.as_str() {
            "frames" => {
                header_frames = Some(value.parse().map_err(|_| {
                    ParseError::at_line(n, format!("expected a frame count, found {value:?}"))
                })?);
            }
            "frame time" => {
                let t: f64 = value.parse().map_err(|_| {
                    ParseError::at_line(
                        n,
                        format!("expected a frame time in seconds, found {value:?}"),
                    )
                })?;
                if !(t.is_finite() && t > 0.0) {
                    return Err(ParseError::at_line(
                        n,
                        format!("expected a positive frame time, found {value:?}"),
                    ));
                }
                frame_time = Some(t);
            }
            _ => {
                return Err(ParseError::at_line(
                    n,
                    format!("expected `Frames:` or `Frame Time:`, found {line:?}"),
                ));
            }
        }
    }
    // Reserve from the header, but never more values than the bytes could
    // hold (a lying header must not allocate gigabytes).
    let reserve = header_frames
        .unwrap_or(0)
        .saturating_mul(channel_count)
        .min(bytes.len() / 2);
    let mut values = Vec::with_capacity(reserve);
    let mut frames = 0usize;
    for (n, line) in lines {
        if line.is_empty() {
            continue;
        }
        let before = values.len();
        for (k, word) in line.split_whitespace().enumerate() {
            let v = fast_float2::parse::<f64, _>(word)
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    ParseError::at_field(n, k + 1, format!("expected a number, found {word:?}"))
                })?;
            values.push(v);
        }
        let got = values.len() - before;
        if got != channel_count {
            return Err(ParseError::at_line(
                n,
                format!("expected {channel_count} channel values, found {got}"),
            ));
        }
        frames += 1;
    }
    let header_frames = header_frames.unwrap_or(frames);
    if header_frames != frames {
        warnings.push(Warning::new(
            WarningCode::HeaderFrameCount,
            format!("the header says Frames: {header_frames} but the file has {frames} motion rows; all rows are read"),
        ));
    }
    warnings.push(Warning::new(
        WarningCode::UnknownUnits,
        "BVH gives no length unit; positions are kept as written and taken as cm",
    ));
    Ok(BvhFile {
        nodes,
        frame_time_secs: frame_time.unwrap_or(1.0),
        values,
        channel_count,
        frames,
        warnings,
    })
}

/// Writes a BVH file: the hierarchy as read (names, offsets, channels in
/// their order; End Sites as `End Site`), then every frame's channel values.
/// Numbers are the shortest text that reads back to the same `f64`, so
/// `read(write(f))` gives the same nodes and values. Tabs indent, LF ends
/// lines.
#[must_use]
pub fn write(file: &BvhFile) -> String {
    use std::fmt::Write as _;
    let mut out = String::from("HIERARCHY\n");
    let mut children = vec![Vec::new(); file.nodes.len()];
    let mut roots = Vec::new();
    for (i, n) in file.nodes.iter().enumerate() {
        match n.parent {
            Some(p) => children[p].push(i),
            None => roots.push(i),
        }
    }
    fn node(out: &mut String, file: &BvhFile, children: &[Vec<usize>], i: usize, depth: usize) {
        let pad = "\t".repeat(depth);
        let n = &file.nodes[i];
        let o = n.offset;
        if n.end_site {
            let _ = writeln!(
                out,
                "{pad}End Site\n{pad}{{\n{pad}\tOFFSET {} {} {}\n{pad}}}",
                o.x, o.y, o.z
            );
            return;
        }
        let kind = if n.parent.is_none() { "ROOT" } else { "JOINT" };
        let _ = writeln!(
            out,
            "{pad}{kind} {}\n{pad}{{\n{pad}\tOFFSET {} {} {}",
            n.name, o.x, o.y, o.z
        );
        if !n.channels.is_empty() {
            let names: Vec<String> = n
                .channels
                .iter()
                .map(|c| match c {
                    Channel::Position(a) => format!("{}position", ["X", "Y", "Z"][*a]),
                    Channel::Rotation(a) => format!("{}rotation", ["X", "Y", "Z"][*a]),
                })
                .collect();
            let _ = writeln!(out, "{pad}\tCHANNELS {} {}", names.len(), names.join(" "));
        }
        for &c in &children[i] {
            node(out, file, children, c, depth + 1);
        }
        let _ = writeln!(out, "{pad}}}");
    }
    for &r in &roots {
        node(&mut out, file, &children, r, 0);
    }
    let _ = writeln!(
        out,
        "MOTION\nFrames: {}\nFrame Time: {}",
        file.frames, file.frame_time_secs
    );
    for f in 0..file.frames {
        let row = &file.values[f * file.channel_count..(f + 1) * file.channel_count];
        let line: Vec<String> = row.iter().map(ToString::to_string).collect();
        out.push_str(&line.join(" "));
        out.push('\n');
    }
    out
}

/// A BVH file for a jointed figure: the root with position and rotation
/// channels, every other joint with rotation channels (and position
/// channels if its translation ever leaves its rest value), rotations in
/// `order`, degrees. A leaf that never moves relative to its parent (as an
/// HTR bone tip or a BVH end site read back) becomes an `End Site`, which
/// reads back under the same name when it is named `<parent>_End`.
#[must_use]
pub fn from_articulated(figure: &Articulated, order: EulerOrder) -> BvhFile {
    let n = figure.joint_count();
    let mut has_children = vec![false; n];
    for p in figure.parents.iter().flatten() {
        has_children[*p] = true;
    }
    let moves = |i: usize| {
        (0..figure.frames).any(|f| {
            let t = figure.translations[f * n + i];
            let q = figure.rotations[f * n + i];
            t != figure.rest[i] || q.dot(DQuat::IDENTITY).abs() < 1.0 - 1e-15
        })
    };
    let translates =
        |i: usize| (0..figure.frames).any(|f| figure.translations[f * n + i] != figure.rest[i]);
    let mut nodes = Vec::with_capacity(n);
    let mut channel_count = 0;
    for i in 0..n {
        let root = figure.parents[i].is_none();
        let end_site = !root && !has_children[i] && !moves(i);
        let mut channels = Vec::new();
        if !end_site {
            if root || translates(i) {
                channels.extend((0..3).map(Channel::Position));
            }
            channels.extend(order.0.iter().map(|&a| Channel::Rotation(a)));
        }
        nodes.push(Node {
            name: figure.names[i].clone(),
            parent: figure.parents[i],
            offset: figure.rest[i],
            first_channel: channel_count,
            end_site,
            channels,
        });
        channel_count += nodes[i].channels.len();
    }
    let mut values = Vec::with_capacity(figure.frames * channel_count);
    for f in 0..figure.frames {
        for (i, node) in nodes.iter().enumerate() {
            if node.channels.is_empty() {
                continue;
            }
            let t = figure.translations[f * n + i];
            let angles = order.angles(figure.rotations[f * n + i]);
            for ch in &node.channels {
                values.push(match ch {
                    Channel::Position(a) => t[*a],
                    Channel::Rotation(a) => angles[*a].to_degrees(),
                });
            }
        }
    }
    BvhFile {
        nodes,
        frame_time_secs: 1.0 / figure.rate_hz,
        values,
        channel_count,
        frames: figure.frames,
        warnings: Vec::new(),
    }
}
