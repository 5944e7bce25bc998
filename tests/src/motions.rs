//! Small hand-built motions whose answers are known (synthetic, made by
//! code): a repeated cycle of held poses, and a root that turns a corner.

use glam::{DQuat, DVec3};
use mokey_core::{Motion, Skeleton, SkeletonSource, Units};

/// A three-marker chain `Root → A → B`.
#[must_use]
pub fn chain() -> Skeleton {
    Skeleton::from_parents(
        vec!["Root".into(), "A".into(), "B".into()],
        vec![None, Some(0), Some(1)],
        SkeletonSource::Given,
    )
    .expect("a chain is a tree")
}

fn motion(frames: Vec<[DVec3; 3]>, rate: f64) -> Motion {
    let n = frames.len();
    let positions = frames.into_iter().flatten().collect();
    Motion::new(
        vec!["Root".into(), "A".into(), "B".into()],
        rate,
        Units::new("mm"),
        (1..=n as i64).collect(),
        (0..n).map(|k| k as f64 / rate).collect(),
        positions,
    )
}

/// The chain in a pose: bone A–Root along x turned by `angle_deg` about z,
/// bone B–A along x turned by twice that.
fn pose(root: DVec3, angle_deg: f64) -> [DVec3; 3] {
    let q = DQuat::from_rotation_z(angle_deg.to_radians());
    let a = root + q * DVec3::new(300.0, 0.0, 0.0);
    let b = a + (q * q) * DVec3::new(250.0, 0.0, 0.0);
    [root, a, b]
}

/// Poses 0°, 30°, 60°, each held `hold` frames, the cycle repeated `cycles`
/// times; the root stays put.
#[must_use]
pub fn repeated_cycle(hold: usize, cycles: usize) -> Motion {
    let mut frames = Vec::new();
    for _ in 0..cycles {
        for angle in [0.0, 30.0, 60.0] {
            for _ in 0..hold {
                frames.push(pose(DVec3::new(0.0, 0.0, 1000.0), angle));
            }
        }
    }
    motion(frames, 100.0)
}

/// A still pose on a root walking 1 m/s along x for `leg` frames, then
/// turning a right angle onto y for `leg` more; the corner is frame `leg`.
#[must_use]
pub fn corner(leg: usize) -> Motion {
    let rate = 100.0;
    let step = 1000.0 / rate;
    let mut frames = Vec::new();
    for k in 0..=2 * leg {
        let root = if k <= leg {
            DVec3::new(k as f64 * step, 0.0, 1000.0)
        } else {
            DVec3::new(leg as f64 * step, (k - leg) as f64 * step, 1000.0)
        };
        frames.push(pose(root, 20.0));
    }
    motion(frames, rate)
}

/// The chain still on its root, bone A–Root turned by each of `angles_deg`
/// about z in turn (bone B–A by twice that), a frame each: angles near 180°
/// make swing quaternions with w near 0, where q and −q change sides.
#[must_use]
pub fn turns(angles_deg: &[f64]) -> Motion {
    let frames = angles_deg
        .iter()
        .map(|&a| pose(DVec3::new(0.0, 0.0, 1000.0), a))
        .collect();
    motion(frames, 100.0)
}

/// Two poses, 0° and `angle_deg`, alternating every `hold` frames for
/// `frames` frames; the root stays put.
#[must_use]
pub fn alternation(frames: usize, hold: usize, angle_deg: f64) -> Motion {
    let out = (0..frames)
        .map(|k| {
            let angle = if (k / hold.max(1)).is_multiple_of(2) {
                0.0
            } else {
                angle_deg
            };
            pose(DVec3::new(0.0, 0.0, 1000.0), angle)
        })
        .collect();
    motion(out, 100.0)
}
