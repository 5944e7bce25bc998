//! The animation as a glTF player plays it, at every source frame: what
//! the error of an exported asset is measured on (the tests play the same
//! files with three.js and find the same error).

use glam::{DMat3, DQuat, DVec3};

use super::{Channel, Node, Path};
use crate::axes::Up;
use crate::pose::Poses;
use crate::quat;

/// The animation as a glTF player plays it (LINEAR: lerp, or slerp on a
/// rotation, between the two keys around the time; CUBICSPLINE: Hermite, the first key's value
/// before it and the last's after), composed down the node tree from the
/// take's root (node `nodes.len() − 1`), at every source frame, back in
/// the source's units and axes; nodes the source has at no key frame are
/// NaN (not measured).
pub(super) fn play_back(
    poses: &Poses,
    nodes: &[Node],
    channels: &[Channel],
    time: &impl Fn(usize) -> f32,
    up: Up,
) -> Vec<DVec3> {
    let frames = poses.frame_count();
    let n = poses.node_count();
    let units = 1.0 / poses.metres_per_unit();
    let from_gltf = |p: DVec3| -> DVec3 {
        let p = match up {
            Up::Y => p,
            Up::Z => DVec3::new(p.x, -p.z, p.y),
        };
        p * units
    };
    let f64s = |v: [f32; 4]| v.map(f64::from);
    let sample = |c: &Channel, t: f64| -> [f64; 4] {
        let times = &c.frames;
        let at = |k: usize| f64::from(time(times[k]));
        let k = times.partition_point(|&f| f64::from(time(f)) <= t);
        if k == 0 {
            return f64s(c.value(0));
        }
        if k == times.len() {
            return f64s(c.value(k - 1));
        }
        let duration = at(k) - at(k - 1);
        let s = (t - at(k - 1)) / duration;
        let (a, b) = (f64s(c.value(k - 1)), f64s(c.value(k)));
        if c.cubic {
            // glTF's CUBICSPLINE: Hermite with the tangents times t_d.
            let (out, inn) = (f64s(c.values[3 * (k - 1) + 2]), f64s(c.values[3 * k]));
            let (s2, s3) = (s * s, s * s * s);
            let (h00, h10) = (2.0 * s3 - 3.0 * s2 + 1.0, s3 - 2.0 * s2 + s);
            let (h01, h11) = (-2.0 * s3 + 3.0 * s2, s3 - s2);
            let v = [0, 1, 2, 3].map(|i| {
                h00 * a[i] + h10 * duration * out[i] + h01 * b[i] + h11 * duration * inn[i]
            });
            // A rotation is normalised after (glTF's rule).
            return match c.path {
                Path::Translation => v,
                Path::Rotation => {
                    let q = quat::normalize_or(
                        DQuat::from_xyzw(v[0], v[1], v[2], v[3]),
                        DQuat::IDENTITY,
                    );
                    [q.x, q.y, q.z, q.w]
                }
            };
        }
        match c.path {
            Path::Translation => [0, 1, 2, 3].map(|i| a[i] + s * (b[i] - a[i])),
            Path::Rotation => slerp_flat(a, b, s),
        }
    };
    let root = nodes.len() - 1;
    // Parents before children, from the take's root.
    let mut order = vec![root];
    let mut i = 0;
    while i < order.len() {
        order.extend(nodes[order[i]].children.iter().copied());
        i += 1;
    }
    let animated: Vec<bool> = (0..n)
        .map(|node| channels.iter().any(|c| c.node == node) || nodes[node].mesh)
        .collect();
    let mut out = vec![DVec3::NAN; frames * n];
    let mut translation = vec![DVec3::ZERO; nodes.len()];
    let mut rotation = vec![DQuat::IDENTITY; nodes.len()];
    // A node's world place and its matrix, composed as three.js composes
    // them: each local matrix from its quaternion by the unit formula, not
    // normalised (a 16-bit key is unit only to about 10⁻⁵, and a player
    // plays it so).
    let mut world = vec![(DVec3::ZERO, DMat3::IDENTITY); nodes.len()];
    let mut parent = vec![None; nodes.len()];
    for (p, node) in nodes.iter().enumerate() {
        for &c in &node.children {
            parent[c] = Some(p);
        }
    }
    for f in 0..frames {
        let t = f64::from(time(f));
        for (k, node) in nodes.iter().enumerate() {
            translation[k] = node
                .translation
                .map_or(DVec3::ZERO, |v| DVec3::from(v.map(f64::from)));
            rotation[k] = node.rotation.map_or(DQuat::IDENTITY, |v| {
                let v = v.map(f64::from);
                DQuat::from_xyzw(v[0], v[1], v[2], v[3])
            });
        }
        for c in channels {
            let v = sample(c, t);
            match c.path {
                Path::Translation => translation[c.node] = DVec3::new(v[0], v[1], v[2]),
                Path::Rotation => rotation[c.node] = DQuat::from_xyzw(v[0], v[1], v[2], v[3]),
            }
        }
        for &k in &order {
            world[k] = match parent[k] {
                None => (translation[k], DMat3::from_quat(rotation[k])),
                Some(p) => {
                    let (pp, pm) = world[p];
                    (pp + pm * translation[k], pm * DMat3::from_quat(rotation[k]))
                }
            };
        }
        for node in 0..n {
            if animated[node] {
                out[f * n + node] = from_gltf(world[node].0);
            }
        }
    }
    out
}

/// glTF's LINEAR on a rotation as three.js plays it (`Quaternion.slerpFlat`,
/// three 0.187): equal keys as they are; else on the short arc, slerp
/// where the keys' dot is below 0.9995, and a lerp then normalised above
/// it. Nothing else is normalised, so a 16-bit key (unit only to about
/// 10⁻⁵) plays as the player plays it; on unit keys this is slerp.
fn slerp_flat(a: [f64; 4], b: [f64; 4], t: f64) -> [f64; 4] {
    if a == b {
        return a;
    }
    let mut dot: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
    let b = if dot < 0.0 {
        dot = -dot;
        b.map(|x| -x)
    } else {
        b
    };
    let s = 1.0 - t;
    if dot < 0.9995 {
        let theta = dot.acos();
        let sin = theta.sin();
        let (s, t) = ((s * theta).sin() / sin, (t * theta).sin() / sin);
        return [0, 1, 2, 3].map(|i| a[i] * s + b[i] * t);
    }
    let q = [0, 1, 2, 3].map(|i| a[i] * s + b[i] * t);
    let f = 1.0 / q.iter().map(|x| x * x).sum::<f64>().sqrt();
    q.map(|x| x * f)
}
