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

/// Shorter than this (s), a contact is noise and a gap inside one is
/// closed: a marker brushing the floor for a frame or two does not make
/// an event.
pub const MIN_CONTACT_S: f64 = 0.05;

/// One foot: the foot markers of one side of the body, and the intervals
/// (first and last frame, inclusive) in which it stands on the ground.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Foot {
    /// `left`, `right`, or a marker's own name when its side is not in it.
    pub side: String,
    pub markers: Vec<usize>,
    pub contacts: Vec<(usize, usize)>,
}

/// The side of the body a marker's name puts it on: `LHEE`, `L.Heel`,
/// `LeftToeBase`, `Character1_LeftFoot`, `l_foot`, `toes_l` are left.
fn side(name: &str) -> Option<&'static str> {
    let lower = name.to_ascii_lowercase();
    let chars: Vec<char> = name.chars().collect();
    let of = |c: char| match c {
        'l' | 'L' => Some("left"),
        'r' | 'R' => Some("right"),
        _ => None,
    };
    // `LeftToeBase`, `Character1_RightFoot`.
    if lower.contains("left") {
        return Some("left");
    }
    if lower.contains("right") {
        return Some("right");
    }
    // A side letter before an upper-case letter or a separator: `LHEE`,
    // `R.MT2`, `l_foot`.
    if chars.len() > 1
        && (chars[1].is_ascii_uppercase() || matches!(chars[1], '.' | '_' | '-' | ' '))
        && let Some(s) = of(chars[0])
    {
        return Some(s);
    }
    // A side letter after a separator at the end: `toes_l`, `foot.R`.
    let n = chars.len();
    if n > 2 && matches!(chars[n - 2], '.' | '_' | '-' | ' ') {
        return of(chars[n - 1]);
    }
    None
}

impl Ground {
    /// The feet (foot markers grouped by side) and when each stands: a
    /// foot marker is on the ground in a frame where it is near its ground
    /// ([`NEAR_GROUND_M`]) and moves horizontally slower than
    /// [`SKATE_SPEED_M_S`] (over the frame pairs either side that the
    /// source has); a foot stands where any of its markers does (heel
    /// strike to toe off). Contacts shorter than [`MIN_CONTACT_S`] are
    /// dropped and gaps shorter than it closed.
    #[must_use]
    pub fn contacts(&self, names: &[String], positions: &[DVec3]) -> Vec<Foot> {
        let mut feet: Vec<Foot> = Vec::new();
        for &(m, _) in &self.feet {
            let label = side(&names[m]).map_or_else(|| names[m].clone(), str::to_owned);
            match feet.iter_mut().find(|f| f.side == label) {
                Some(f) => f.markers.push(m),
                None => feet.push(Foot {
                    side: label,
                    markers: vec![m],
                    contacts: Vec::new(),
                }),
            }
        }
        if self.nodes == 0 {
            return feet;
        }
        let frames = positions.len() / self.nodes;
        let near = NEAR_GROUND_M / self.metres_per_unit;
        let fast = SKATE_SPEED_M_S / self.metres_per_unit / self.rate_hz;
        let shortest = ((MIN_CONTACT_S * self.rate_hz).round() as usize).max(1);
        let ground_of = |m: usize| {
            self.feet
                .iter()
                .find(|(n, _)| *n == m)
                .map_or(f64::NAN, |(_, g)| *g)
        };
        for foot in &mut feet {
            let mut on = vec![false; frames];
            for &m in &foot.markers {
                let ground = ground_of(m);
                let at = |f: usize| Some(positions[f * self.nodes + m]).filter(|p| is_present(*p));
                for (f, stands) in on.iter_mut().enumerate() {
                    let Some(p) = at(f) else { continue };
                    if height(p, self.up) - ground > near {
                        continue;
                    }
                    let before = f
                        .checked_sub(1)
                        .and_then(at)
                        .map(|q| horizontal(p - q, self.up));
                    let after = (f + 1 < frames)
                        .then(|| at(f + 1))
                        .flatten()
                        .map(|q| horizontal(q - p, self.up));
                    let slow = match (before, after) {
                        (Some(a), Some(b)) => 0.5 * (a + b) <= fast,
                        (Some(a), None) | (None, Some(a)) => a <= fast,
                        (None, None) => false,
                    };
                    *stands |= slow;
                }
            }
            foot.contacts = intervals(&on, shortest);
        }
        feet
    }
}

/// The feet of a capture and their contacts, from its source samples.
#[must_use]
pub fn feet_of(poses: &crate::pose::Poses) -> (Ground, Vec<Foot>) {
    let names = poses.skeleton().names();
    let source = poses.originals();
    let ground = Ground::of_source(names, source, poses.rate_hz(), poses.metres_per_unit());
    let feet = ground.contacts(names, source);
    (ground, feet)
}

/// The runs of `true` in `on` (first, last), gaps shorter than `shortest`
/// closed, then runs shorter than it dropped.
fn intervals(on: &[bool], shortest: usize) -> Vec<(usize, usize)> {
    let mut runs: Vec<(usize, usize)> = Vec::new();
    let mut f = 0;
    while f < on.len() {
        if !on[f] {
            f += 1;
            continue;
        }
        let start = f;
        while f < on.len() && on[f] {
            f += 1;
        }
        match runs.last_mut() {
            Some(last) if start - last.1 - 1 < shortest => last.1 = f - 1,
            _ => runs.push((start, f - 1)),
        }
    }
    runs.retain(|(a, b)| b - a + 1 >= shortest);
    runs
}

/// The frames where a foot's contact begins or ends, sorted, without the
/// take's first and last frames (key frames always).
#[must_use]
pub fn events(feet: &[Foot], frames: usize) -> Vec<usize> {
    let mut out: Vec<usize> = feet
        .iter()
        .flat_map(|f| f.contacts.iter().flat_map(|&(a, b)| [a, b]))
        .filter(|&f| f > 0 && f + 1 < frames)
        .collect();
    out.sort_unstable();
    out.dedup();
    out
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
    fn sides_are_read_from_the_common_names() {
        for (name, want) in [
            ("LHEE", Some("left")),
            ("R.MT2", Some("right")),
            ("LeftToeBase", Some("left")),
            ("Character1_RightFoot", Some("right")),
            ("l_foot", Some("left")),
            ("toes_r", Some("right")),
            ("RTOE", Some("right")),
            ("Lfoot", None),
            ("heel", None),
        ] {
            assert_eq!(side(name), want, "{name}");
        }
    }

    #[test]
    fn short_contacts_are_dropped_and_short_gaps_closed() {
        let on = |s: &str| s.chars().map(|c| c == '#').collect::<Vec<_>>();
        assert_eq!(intervals(&on("..####.#####..#.."), 3), vec![(2, 14)]);
        assert_eq!(intervals(&on("..####.#####...#.."), 3), vec![(2, 11)]);
        assert_eq!(intervals(&on("###....###"), 3), vec![(0, 2), (7, 9)]);
        assert_eq!(intervals(&on("#.#......"), 3), vec![(0, 2)]);
        assert_eq!(
            intervals(&on("...#......"), 2),
            Vec::<(usize, usize)>::new()
        );
        let feet = [Foot {
            side: "left".into(),
            markers: vec![0],
            contacts: vec![(0, 4), (9, 12), (15, 19)],
        }];
        assert_eq!(events(&feet, 20), vec![4, 9, 12, 15]);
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
        // It stands while still (frames 0–9; 9 moves off at 0.5 m/s on
        // average, the threshold), then slides.
        let feet = ground.contacts(&n, &positions);
        assert_eq!(feet.len(), 1);
        assert_eq!(
            (feet[0].side.as_str(), &feet[0].contacts[..]),
            ("right", &[(0, 9)][..])
        );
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
