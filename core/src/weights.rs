//! Per-marker (or per-joint) weights for a tolerance, and the preset that
//! guards the end effectors, as production reducers guard them (Unreal's
//! end-effector check, ozz's per-joint tolerances): under the worst norm a
//! weight w holds its marker to the tolerance / w, so `ends=4` at 2 mm
//! keeps hands and feet within 0.5 mm; 0 leaves a marker out.
//!
//! Written `NAME=W` (a marker or joint by its name, with or without a
//! subject prefix such as `Derrick:`), `ends` (the hands and
//! feet at [`ENDS_WEIGHT`]) or `ends=W`, separated by commas or lines; a
//! later item overrides an earlier one, `#` starts a comment.
//!
//! The ends are found by name: hands (`hand`, `wrist`, `WRA`, `WRB`,
//! `FIN`, `thumb`, `palm`, …) and feet (the foot markers of
//! [`crate::contact::feet`], and `CAL`, `MAL`: calcaneus, malleoli). On a
//! skeleton from the file (BVH, HTR) whose names find no hand or no foot,
//! the tree's leaves are taken instead; an inferred marker tree's leaves
//! are not ends (they fall where the inference puts them).

use crate::pose::Poses;

/// The weight the `ends` preset gives hands and feet.
pub const ENDS_WEIGHT: f64 = 4.0;

/// Name parts of hand markers and joints (lowercase).
const HAND_PARTS: [&str; 9] = [
    "hand", "wrist", "wri", "wra", "wrb", "fin", "thumb", "thb", "palm",
];
/// Name parts of foot markers beyond [`crate::contact::feet`]'s.
const MORE_FOOT_PARTS: [&str; 2] = ["cal", "mal"];

/// Weights by name, before they meet a capture's markers.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Weights {
    /// The items in order, each (what, weight).
    pub items: Vec<(Item, f64)>,
}

/// What one item weighs.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Item {
    /// The hands and feet ([`ends`]).
    Ends,
    /// A marker or joint by its exact name.
    Named(String),
}

/// A weight that cannot be read.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum WeightsError {
    #[error("line {line}, `{item}`: {why}")]
    Item {
        line: usize,
        item: String,
        why: String,
    },
    #[error("no marker or joint named {name:?} (the capture has {count}: {some}…)")]
    Unknown {
        name: String,
        count: usize,
        some: String,
    },
}

impl Weights {
    /// Whether no item is given (every weight 1).
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    /// Reads `NAME=W`, `ends`, `ends=W` items separated by commas or
    /// lines (`#` to the line's end is a comment).
    ///
    /// # Errors
    /// The first item that is not one, by line (1 on a one-line text).
    pub fn parse(text: &str) -> Result<Self, WeightsError> {
        let mut items = Vec::new();
        for (i, line) in text.lines().enumerate() {
            let line_text = line.split('#').next().unwrap_or("");
            for item in line_text
                .split(',')
                .map(str::trim)
                .filter(|s| !s.is_empty())
            {
                let bad = |why: &str| WeightsError::Item {
                    line: i + 1,
                    item: item.to_owned(),
                    why: why.to_owned(),
                };
                let (name, weight) = match item.split_once('=') {
                    Some((n, w)) => {
                        let w: f64 = w
                            .trim()
                            .parse()
                            .map_err(|_| bad("the weight is not a number"))?;
                        (n.trim(), w)
                    }
                    None if item == "ends" => ("ends", ENDS_WEIGHT),
                    None => return Err(bad("expected NAME=WEIGHT or ends")),
                };
                if !(weight.is_finite() && weight >= 0.0) {
                    return Err(bad("a weight must be finite and at least 0"));
                }
                if name.is_empty() {
                    return Err(bad("no name before `=`"));
                }
                let what = if name == "ends" {
                    Item::Ends
                } else {
                    Item::Named(name.to_owned())
                };
                items.push((what, weight));
            }
        }
        Ok(Self { items })
    }

    /// Per node of `poses`, its weight (empty when no item is given).
    ///
    /// # Errors
    /// A name the capture does not have.
    pub fn resolve(&self, poses: &Poses) -> Result<Vec<f64>, WeightsError> {
        if self.items.is_empty() {
            return Ok(Vec::new());
        }
        let names = poses.skeleton().names();
        let mut out = vec![1.0; names.len()];
        for (what, w) in &self.items {
            match what {
                Item::Ends => {
                    for m in ends(poses) {
                        out[m] = *w;
                    }
                }
                Item::Named(name) => {
                    let m = find(names, name).ok_or_else(|| WeightsError::Unknown {
                        name: name.clone(),
                        count: names.len(),
                        some: names.iter().take(6).cloned().collect::<Vec<_>>().join(", "),
                    })?;
                    out[m] = *w;
                }
            }
        }
        Ok(out)
    }
}

/// The node named `name`: exactly, or else the one name whose part after
/// a subject prefix (`Derrick:RFIN`, as Vicon writes) is `name`.
fn find(names: &[String], name: &str) -> Option<usize> {
    names.iter().position(|n| n == name).or_else(|| {
        let mut hits = (0..names.len()).filter(|&m| names[m].rsplit(':').next() == Some(name));
        let first = hits.next()?;
        hits.next().is_none().then_some(first)
    })
}

/// Whether a lowercase name has one of `parts`.
fn has(name: &str, parts: &[&str]) -> bool {
    parts.iter().any(|p| name.contains(p))
}

/// The hands and feet of a capture (node indices, in order): by name, or
/// on a skeleton from the file with no hand or no foot named, its leaves.
#[must_use]
pub fn ends(poses: &Poses) -> Vec<usize> {
    let names = poses.skeleton().names();
    let lower: Vec<String> = names.iter().map(|n| n.to_ascii_lowercase()).collect();
    let feet = crate::contact::feet(names);
    let hands: Vec<usize> = (0..names.len())
        .filter(|&m| has(&lower[m], &HAND_PARTS))
        .collect();
    let mut out: Vec<usize> = (0..names.len())
        .filter(|&m| hands.contains(&m) || feet.contains(&m) || has(&lower[m], &MORE_FOOT_PARTS))
        .collect();
    if poses.rig().local && (hands.is_empty() || feet.is_empty()) {
        let parents = poses.skeleton().parents();
        for m in 0..names.len() {
            if !parents.contains(&Some(m)) && !out.contains(&m) {
                out.push(m);
            }
        }
        out.sort_unstable();
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn items_read_and_bad_ones_are_refused_with_their_line() {
        let w =
            Weights::parse("ends, LTOE=2\n# a comment\nRFIN = 0.5 # trailing").unwrap_or_default();
        assert_eq!(
            w.items,
            vec![
                (Item::Ends, ENDS_WEIGHT),
                (Item::Named("LTOE".into()), 2.0),
                (Item::Named("RFIN".into()), 0.5),
            ]
        );
        assert_eq!(Weights::parse("ends=1.5").map(|w| w.items[0].1), Ok(1.5));
        for (text, line) in [
            ("LTOE", 1),
            ("a=1\nLTOE=x", 2),
            ("LTOE=-1", 1),
            ("=3", 1),
            ("ends=inf", 1),
        ] {
            match Weights::parse(text) {
                Err(WeightsError::Item { line: l, .. }) => assert_eq!(l, line, "{text}"),
                other => panic!("{text}: {other:?}"),
            }
        }
    }
}
