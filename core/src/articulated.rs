//! Jointed figures — what BVH and HTR files hold: a tree of joints, each
//! with a translation and a rotation relative to its parent in every frame.
//! Forward kinematics gives joint positions; the skeletal mode (SPEC §3)
//! takes the local rotations themselves as the frame.
//!
//! Convention (the one BVH exporters and the HTR readers we know use): a
//! joint's world transform is its parent's, then a translation by the
//! joint's local translation, then its local rotation:
//! `x_i = x_p + W_p · t_i`, `W_i = W_p · q_i`; the root's translation is
//! its world position.

use glam::{DQuat, DVec3, EulerRot};

use crate::motion::{Motion, Units};
use crate::skeleton::{Skeleton, SkeletonError, SkeletonSource};

/// A jointed figure in motion.
#[derive(Clone, Debug, PartialEq)]
pub struct Articulated {
    pub names: Vec<String>,
    /// Parents before children; the root (one) has `None`.
    pub parents: Vec<Option<usize>>,
    /// Each joint's translation from its parent at rest (BVH `OFFSET`, HTR
    /// base position), in the parent's frame.
    pub rest: Vec<DVec3>,
    pub frames: usize,
    pub rate_hz: f64,
    pub units: Units,
    /// Frame-major, joint-minor: the local translation (the root's: its
    /// world position).
    pub translations: Vec<DVec3>,
    /// Frame-major, joint-minor: the local rotation.
    pub rotations: Vec<DQuat>,
}

impl Articulated {
    #[must_use]
    pub fn joint_count(&self) -> usize {
        self.names.len()
    }

    /// The joint tree.
    ///
    /// # Errors
    /// Not one tree (readers build it nested, so it is).
    pub fn skeleton(&self) -> Result<Skeleton, SkeletonError> {
        Skeleton::from_parents(
            self.names.clone(),
            self.parents.clone(),
            SkeletonSource::File,
        )
    }

    /// Local translations of one frame.
    #[must_use]
    pub fn frame_translations(&self, frame: usize) -> &[DVec3] {
        let n = self.joint_count();
        &self.translations[frame * n..(frame + 1) * n]
    }

    /// Local rotations of one frame.
    #[must_use]
    pub fn frame_rotations(&self, frame: usize) -> &[DQuat] {
        let n = self.joint_count();
        &self.rotations[frame * n..(frame + 1) * n]
    }

    /// Forward kinematics: every joint's position in every frame.
    #[must_use]
    pub fn forward(&self) -> Motion {
        let n = self.joint_count();
        let mut positions = Vec::with_capacity(self.frames * n);
        let mut world = vec![DQuat::IDENTITY; n];
        let mut pos = vec![DVec3::ZERO; n];
        for f in 0..self.frames {
            let t = self.frame_translations(f);
            let q = self.frame_rotations(f);
            for i in 0..n {
                match self.parents[i] {
                    None => {
                        pos[i] = t[i];
                        world[i] = q[i];
                    }
                    Some(p) => {
                        pos[i] = pos[p] + world[p] * t[i];
                        world[i] = world[p] * q[i];
                    }
                }
            }
            positions.extend_from_slice(&pos);
        }
        #[expect(
            clippy::cast_precision_loss,
            reason = "frame counts are far below 2^53"
        )]
        let times = (0..self.frames).map(|k| k as f64 / self.rate_hz).collect();
        Motion::new(
            self.names.clone(),
            self.rate_hz,
            self.units.clone(),
            (1..=i64::try_from(self.frames).unwrap_or(i64::MAX)).collect(),
            times,
            positions,
        )
    }

    /// Joints whose local translation leaves the direction of their rest
    /// translation in some frame (the root excepted). The skeletal mode keeps
    /// each translation's length per frame along its rest direction, so it
    /// is exact only where this is empty.
    #[must_use]
    pub fn off_axis_joints(&self) -> Vec<usize> {
        let n = self.joint_count();
        (0..n)
            .filter(|&i| self.parents[i].is_some())
            .filter(|&i| {
                let dir = self.rest[i].try_normalize();
                (0..self.frames).any(|f| {
                    let t = self.translations[f * n + i];
                    match dir {
                        Some(d) => (t - d * t.dot(d)).length() > 1e-9 * t.length().max(1.0),
                        None => t.length() > 1e-12,
                    }
                })
            })
            .collect()
    }
}

/// An Euler rotation order as files name it: `ZYX`, `XYZ`, … The first axis
/// is outermost: `ZYX` is R = Rz·Ry·Rx acting on column vectors (glam's
/// intrinsic `EulerRot::ZYX`), as in BVH, where channels listed
/// `Zrotation Yrotation Xrotation` compose the same way.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EulerOrder(pub [usize; 3]);

impl EulerOrder {
    pub const ZYX: Self = Self([2, 1, 0]);

    /// From three letters, e.g. `ZYX`; `None` unless they are X, Y and Z
    /// once each.
    #[must_use]
    pub fn parse(text: &str) -> Option<Self> {
        let axes: Vec<usize> = text
            .trim()
            .chars()
            .map(|c| match c.to_ascii_uppercase() {
                'X' => Some(0),
                'Y' => Some(1),
                'Z' => Some(2),
                _ => None,
            })
            .collect::<Option<_>>()?;
        match axes[..] {
            [a, b, c] if a != b && b != c && a != c => Some(Self([a, b, c])),
            _ => None,
        }
    }

    #[must_use]
    pub fn name(self) -> String {
        self.0.iter().map(|&a| ["X", "Y", "Z"][a]).collect()
    }

    fn glam(self) -> EulerRot {
        match self.0 {
            [0, 1, 2] => EulerRot::XYZ,
            [0, 2, 1] => EulerRot::XZY,
            [1, 0, 2] => EulerRot::YXZ,
            [1, 2, 0] => EulerRot::YZX,
            [2, 0, 1] => EulerRot::ZXY,
            _ => EulerRot::ZYX,
        }
    }

    /// The rotation of angles (radians) given per axis as `[x, y, z]`.
    #[must_use]
    pub fn to_quat(self, angles_xyz: [f64; 3]) -> DQuat {
        let [a, b, c] = self.0;
        DQuat::from_euler(self.glam(), angles_xyz[a], angles_xyz[b], angles_xyz[c])
    }

    /// The angles (radians) of a rotation, as `[x, y, z]`.
    #[must_use]
    pub fn angles(self, q: DQuat) -> [f64; 3] {
        let (p, r, s) = q.to_euler(self.glam());
        let mut out = [0.0; 3];
        out[self.0[0]] = p;
        out[self.0[1]] = r;
        out[self.0[2]] = s;
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn euler_orders_compose_first_axis_outermost() {
        let (x, y, z) = (0.3, -0.7, 1.1);
        let zyx = DQuat::from_rotation_z(z) * DQuat::from_rotation_y(y) * DQuat::from_rotation_x(x);
        assert!(EulerOrder::ZYX.to_quat([x, y, z]).abs_diff_eq(zyx, 1e-12));
        for name in ["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"] {
            let order = EulerOrder::parse(name).unwrap();
            assert_eq!(order.name(), name);
            let q = order.to_quat([x, y, z]);
            let back = order.to_quat(order.angles(q));
            assert!(q.dot(back).abs() > 1.0 - 1e-12, "{name}");
            let axis = |a: usize, v: f64| match a {
                0 => DQuat::from_rotation_x(v),
                1 => DQuat::from_rotation_y(v),
                _ => DQuat::from_rotation_z(v),
            };
            let v = [x, y, z];
            let [a, b, c] = order.0;
            let by_hand = axis(a, v[a]) * axis(b, v[b]) * axis(c, v[c]);
            assert!(q.abs_diff_eq(by_hand, 1e-12), "{name}");
        }
        assert!(EulerOrder::parse("XXY").is_none());
        assert!(EulerOrder::parse("XY").is_none());
    }
}
