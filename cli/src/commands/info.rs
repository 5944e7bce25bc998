//! `mokey info`: what a file holds, from its header (and a skim of its rows).

use std::path::Path;

use anyhow::Result;
use serde_json::{Map, Value, json};

use crate::args::ReadArgs;
use crate::input::file_info;
use crate::warnings::warnings_json;

pub(crate) fn run(path: &Path, as_json: bool, read: ReadArgs) -> Result<()> {
    let info = file_info(path, read)?;
    let s = &info.skeleton;
    let mut parents = Map::new();
    for (i, name) in s.names().iter().enumerate() {
        parents.insert(
            name.clone(),
            s.parent(i)
                .map_or(Value::Null, |p| Value::String(s.names()[p].clone())),
        );
    }
    let root = s.names()[s.root()].clone();
    if as_json {
        let out = json!({
            "format": info.format.as_str(),
            "frames": info.frames,
            "markers": info.markers,
            "rate": info.frame_rate_hz,
            "units": info.units.name,
            "missing": info.missing,
            "root": root,
            "parents": parents,
            "warnings": warnings_json(&info.warnings),
        });
        outln!("{out}");
    } else {
        let duration = info.frames.saturating_sub(1) as f64 / info.frame_rate_hz;
        outln!("{}", path.display());
        outln!(
            "  {} {} frames at {} Hz ({duration:.3} s), {} markers in {}",
            info.format.as_str().to_uppercase(),
            info.frames,
            info.frame_rate_hz,
            info.markers,
            info.units.name
        );
        let samples = info.frames * info.markers;
        outln!(
            "  missing: {} of {samples} samples ({:.1}%)",
            info.missing,
            100.0 * info.missing as f64 / samples.max(1) as f64
        );
        outln!("  skeleton ({:?}), root {root}:", s.source);
        print_tree(s);
        for w in &info.warnings {
            outln!("  warning: {w}");
        }
    }
    Ok(())
}

/// The tree depth first, children indented under their parent.
fn print_tree(s: &mokey_core::Skeleton) {
    let mut children = vec![Vec::new(); s.len()];
    for &i in s.order() {
        if let Some(p) = s.parent(i) {
            children[p].push(i);
        }
    }
    let mut stack = vec![s.root()];
    while let Some(i) = stack.pop() {
        let indent = "  ".repeat(s.depth(i) + 2);
        outln!("{indent}{}", s.names()[i]);
        stack.extend(children[i].iter().rev());
    }
}
