//! Foot contacts and foot skate: what users of reduced motion check first.
//! A planted foot that slides after reduction is the commonest complaint
//! about key-frame reduction; the usual measure is the skating ratio.
//!
//! - **Feet**: the markers (or joints) named like a heel, toe, ankle, foot
//!   or metatarsal marker in the fixtures' and the common marker sets
//!   (`RHEE`, `L.Heel`, `RTOE`, `LeftToeBase`, `RightFoot`, `R.MT2`,
//!   `RANK`, `L.Ankle`, …).
//! - **Up and the ground**: the capture's up axis ([`Up::detect`]); each
//!   foot marker's ground is the 2nd percentile of its own height over the
//!   source's frames (markers sit at different heights above the floor, and
//!   a few low outliers do not move a percentile).
//! - **Near the ground**: within 5 cm of that height.
//! - **Skating ratio** (the share of frames in which a foot skates, as
//!   motion-synthesis papers count it): over every pair of consecutive
//!   frames of every foot marker, the share in which the marker is near the
//!   ground in both and moves horizontally faster than 0.5 m/s. Only
//!   samples the source has count, in the recovered motion too: nothing is
//!   judged where nothing was captured. Toe markers clear the floor by
//!   1–2 cm in a walk's swing, so a source's own ratio is not 0; what
//!   matters is the recovery's against the source's.

use glam::DVec3;

use crate::axes::Up;
use crate::motion::is_present;

/// Within this height of its ground (m) a foot marker is near the ground.
pub const NEAR_GROUND_M: f64 = 0.05;
/// Faster than this horizontally (m/s) a foot near the ground skates.
pub const SKATE_SPEED_M_S: f64 = 0.5;

/// Name parts of foot markers and joints (lowercase).
const FOOT_PARTS: [&str; 9] = [
    "heel", "hee", "toe", "foot", "foo", "ank", "mt1", "mt2", "mt5",
];
/// Names with a foot part that are not feet (a shank is the lower leg).
const NOT_FEET: [&str; 1] = ["shank"];

/// The nodes named like feet, in node order.
#[must_use]
pub fn feet(names: &[String]) -> Vec<usize> {
    names
        .iter()
        .enumerate()
        .filter(|(_, n)| {
            let n = n.to_ascii_lowercase();
            FOOT_PARTS.iter().any(|p| n.contains(p)) && !NOT_FEET.iter().any(|p| n.contains(p))
        })
        .map(|(i, _)| i)
        .collect()
}

/// How much the feet skate in one motion.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Skate {
    /// Pairs of consecutive frames in which a foot marker has a sample
    /// (summed over the feet).
    pub pairs: usize,
    /// Of those, the pairs with the marker near the ground in both.
    pub contact_pairs: usize,
    /// Of those, the pairs in which it moved faster than
    /// [`SKATE_SPEED_M_S`] horizontally.
    pub skating_pairs: usize,
}

impl Skate {
    /// `skating_pairs / pairs`; `None` with no foot sample.
    #[must_use]
    pub fn ratio(&self) -> Option<f64> {
        (self.pairs > 0).then(|| self.skating_pairs as f64 / self.pairs as f64)
    }
}

/// The feet of a capture and their grounds, from the source.
#[derive(Clone, Debug, PartialEq)]
pub struct Ground {
    pub up: Up,
    /// The foot nodes and each one's ground height (file units).
    pub feet: Vec<(usize, f64)>,
    nodes: usize,
    metres_per_unit: f64,
    rate_hz: f64,
}

impl Ground {
    /// The feet named in `names` and their grounds in the source's
    /// `positions` (frame-major, missing samples not finite).
    #[must_use]
    pub fn of_source(
        names: &[String],
        positions: &[DVec3],
        rate_hz: f64,
        metres_per_unit: f64,
    ) -> Self {
        let nodes = names.len();
        let frames = positions.len().checked_div(nodes).unwrap_or(0);
        let up = Up::detect(positions, nodes, frames);
        let feet = feet(names)
            .into_iter()
            .filter_map(|m| {
                let mut h: Vec<f64> = (0..frames)
                    .map(|f| positions[f * nodes + m])
                    .filter(|p| is_present(*p))
                    .map(|p| height(p, up))
                    .collect();
                if h.is_empty() {
                    return None;
                }
                h.sort_by(f64::total_cmp);
                Some((m, h[(h.len() - 1) * 2 / 100]))
            })
            .collect();
        Self {
            up,
            feet,
            nodes,
            metres_per_unit,
            rate_hz,
        }
    }

    /// The skate of `positions` (the source's, or a recovery's), counting
    /// only the samples `source` has.
    #[must_use]
    pub fn skate(&self, source: &[DVec3], positions: &[DVec3]) -> Skate {
        let mut out = Skate {
            pairs: 0,
            contact_pairs: 0,
            skating_pairs: 0,
        };
        if self.nodes == 0 {
            return out;
        }
        let frames = source.len().min(positions.len()) / self.nodes;
        let near = NEAR_GROUND_M / self.metres_per_unit;
        let fast = SKATE_SPEED_M_S / self.metres_per_unit / self.rate_hz;
        for &(m, ground) in &self.feet {
            let at = |f: usize| {
                let i = f * self.nodes + m;
                (is_present(source[i]) && is_present(positions[i])).then(|| positions[i])
            };
            for f in 1..frames {
                let (Some(p), Some(q)) = (at(f - 1), at(f)) else {
                    continue;
                };
                out.pairs += 1;
                if height(p, self.up) - ground > near || height(q, self.up) - ground > near {
                    continue;
                }
                out.contact_pairs += 1;
                if horizontal(q - p, self.up) > fast {
                    out.skating_pairs += 1;
                }
            }
        }
        out
    }
}

fn height(p: DVec3, up: Up) -> f64 {
    match up {
        Up::Y => p.y,
        Up::Z => p.z,
    }
}

fn horizontal(d: DVec3, up: Up) -> f64 {
    match up {
        Up::Y => d.x.hypot(d.z),
        Up::Z => d.x.hypot(d.y),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(list: &[&str]) -> Vec<String> {
        list.iter().map(|s| (*s).to_owned()).collect()
    }

    #[test]
    fn feet_are_found_by_the_common_names() {
        let n = names(&[
            "RHEE",
            "LTOE",
            "RANK",
            "L.Heel",
            "LeftToeBase",
            "RightFoot",
            "R.MT2",
            "C7",
            "RKNE",
            "Hips",
            "LASI",
        ]);
        assert_eq!(feet(&n), vec![0, 1, 2, 3, 4, 5, 6]);
    }

    #[test]
    fn a_planted_foot_does_not_skate_and_a_sliding_one_does() {
        // Y up, metres, 100 Hz: a head at 1.7 m and a heel that stands
        // still for 10 frames, then slides at 1 m/s on the ground for 10,
        // then lifts.
        let rate = 100.0;
        let mut positions = Vec::new();
        for f in 0..30 {
            let x = if f < 10 { 0.0 } else { 0.01 * f64::from(f - 9) };
            let y = if f < 20 { 0.02 } else { 0.3 };
            positions.push(DVec3::new(0.0, 1.7, 0.0));
            positions.push(DVec3::new(x, y, 0.0));
        }
        let n = names(&["HEAD", "RHEE"]);
        let ground = Ground::of_source(&n, &positions, rate, 1.0);
        assert_eq!(ground.up, Up::Y);
        assert_eq!(ground.feet, vec![(1, 0.02)]);
        let s = ground.skate(&positions, &positions);
        // 29 pairs; (0,1) … (18,19) near the ground: 19; sliding from (9,10).
        assert_eq!((s.pairs, s.contact_pairs, s.skating_pairs), (29, 19, 10));
        assert_eq!(s.ratio(), Some(10.0 / 29.0));
        // A recovery that keeps the foot planted throughout the contact.
        let mut planted = positions.clone();
        for f in 10..20 {
            planted[f * 2 + 1].x = 0.0;
        }
        assert_eq!(ground.skate(&positions, &planted).skating_pairs, 0);
        // A sample the source does not have is not judged.
        let mut gap = positions.clone();
        gap[15 * 2 + 1] = DVec3::NAN;
        assert_eq!(ground.skate(&gap, &positions).contact_pairs, 17);
    }
}
