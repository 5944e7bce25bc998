//! What both joint-tree exports (the pose key frames' in the skeletal
//! mode, and per-channel keys on a skeleton) write the same way: a
//! rotation as glTF stores it, keys on the short arc, and the take's root
//! node that turns a +Z-up capture to glTF's +Y.

use glam::DQuat;

use super::Node;
use crate::axes::Up;
use crate::quat;

/// A rotation as the file stores it: normalised, f32 (x, y, z, w).
pub(super) fn rotation(q: DQuat) -> [f32; 4] {
    let q = quat::normalize_or(q, DQuat::IDENTITY);
    [q.x as f32, q.y as f32, q.z as f32, q.w as f32]
}

/// Each key on the same side as the one before (glTF's slerp then takes
/// the short arc between them, as Mokey's does), with the sign it was
/// given (±1 against the one it came with): a cubic segment's offsets,
/// fitted on those signs, take the sign of the segment's start.
pub(super) fn short_arc(keys: impl Iterator<Item = DQuat>) -> Vec<(DQuat, f64)> {
    let mut previous: Option<DQuat> = None;
    keys.map(|mut q| {
        let mut sign = 1.0;
        if previous.is_some_and(|r| r.dot(q) < 0.0) {
            q = -q;
            sign = -1.0;
        }
        previous = Some(q);
        (q, sign)
    })
    .collect()
}

/// The take's root node, named `name`, over the skeleton's root node
/// `root`: it turns +Z up to +Y (−90° about X) where the capture is Z-up.
pub(super) fn take_root(name: &str, root: usize, up: Up) -> Node {
    let turn = DQuat::from_rotation_x(-std::f64::consts::FRAC_PI_2);
    Node {
        name: name.to_owned(),
        children: vec![root],
        rotation: (up == Up::Z).then(|| rotation(turn)),
        ..Node::default()
    }
}
