//! What a request will cost, known before it is paid (issue 7): the
//! memory and time of the optimum's and the near-optimum's segment-cost
//! table and dynamic programme, estimated from frames, nodes and the
//! segment bound before anything is allocated, and refused above the
//! limits a caller sets (`--max-memory`, `--max-time`).

use crate::extract::Algorithm;
use crate::pipeline::{Request, RequestError, table_need};
use crate::pose::Poses;
use crate::recover::Recovery;

/// What a request's work is expected to cost, estimated before any of it
/// is done or allocated ([`estimate`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cost {
    /// The largest allocations the work makes at once (segment-cost table,
    /// dynamic programme, recovered positions), bytes.
    pub bytes: u64,
    /// Expected time on one core, seconds (from measured per-evaluation
    /// times on a 2.25 GHz EPYC; a slower machine takes longer).
    pub seconds: f64,
}

/// Limits a run must stay within, checked by [`check_cost`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    pub max_bytes: u64,
    pub max_seconds: f64,
}

/// 2 GiB: half of what a wasm32 page can address, and room to spare on an
/// 8 GB laptop.
pub const DEFAULT_MAX_BYTES: u64 = 2 << 30;
/// Ten minutes of estimated work.
pub const DEFAULT_MAX_SECONDS: f64 = 600.0;

impl Default for Limits {
    fn default() -> Self {
        Self {
            max_bytes: DEFAULT_MAX_BYTES,
            max_seconds: DEFAULT_MAX_SECONDS,
        }
    }
}

/// Seconds per segment-frame-node evaluation of a segment-cost table
/// (`docs/benchmarks.md`: linear about 3 ns, cubic on markers about 4 ns,
/// slerp and cubic through a tree about 16 ns) and per step of the
/// dynamic programme.
fn table_seconds(recovery: Recovery, tree: bool) -> f64 {
    match recovery {
        Recovery::Linear => 3e-9,
        Recovery::Cubic if !tree => 4e-9,
        Recovery::Cubic | Recovery::Slerp => 16e-9,
    }
}
const DP_SECONDS: f64 = 1e-9;

/// The cost of `request` on `poses`, from frames, nodes and the segment
/// bound alone. Only the optimum and the near-optimum grow faster than the
/// take (their table is frames × bound, their work frames × bound² ×
/// nodes, their programme count × frames); every other algorithm is
/// estimated by the positions it holds.
#[must_use]
pub fn estimate(poses: &Poses, request: &Request) -> Cost {
    let frames = poses.frame_count() as f64;
    let nodes = poses.node_count() as f64;
    // Recovered positions, the representation's reconstruction and the
    // measures: a few frames × nodes vectors.
    let mut bytes = 4.0 * frames * nodes * 24.0;
    let mut seconds = 0.0;
    // A run from nothing builds the count's own table (`TableNeed::first`).
    if let Some(need) = table_need(request, poses).map(|n| n.first()) {
        let stride = need.stride.max(1);
        let rows = if frames <= 1.0 {
            frames
        } else {
            ((frames - 1.0) / stride as f64).ceil() + 1.0
        };
        let steps = (need.bound / stride).max(1) as f64;
        let evaluations = rows * steps * (steps + 1.0) / 2.0 * stride as f64 * nodes;
        seconds += evaluations * table_seconds(need.recovery, poses.rig().local);
        bytes += rows * steps * 8.0;
        let count = request.target.count(poses.frame_count()).unwrap_or(2) as f64;
        bytes += count * rows * 4.0;
        seconds += count * rows * steps * DP_SECONDS;
    }
    Cost {
        bytes: bytes.min(u64::MAX as f64) as u64,
        seconds,
    }
}

/// [`estimate`], refused above `limits` with a message that names the
/// estimate and what to do instead.
///
/// # Errors
/// [`RequestError::TooCostly`].
pub fn check_cost(poses: &Poses, request: &Request, limits: &Limits) -> Result<Cost, RequestError> {
    let cost = estimate(poses, request);
    let instead = match request.algorithm {
        Algorithm::Optimal => {
            "; `--algorithm near-optimal` comes within 2 % of it at a fraction of the cost"
        }
        _ => "; ask for more key frames, or a shorter take",
    };
    let what = format!(
        "{} on {} frames × {} nodes",
        request.algorithm.as_str(),
        poses.frame_count(),
        poses.node_count()
    );
    if cost.bytes > limits.max_bytes {
        return Err(RequestError::TooCostly(format!(
            "{what} needs about {} of memory, above the limit of {} (--max-memory){instead}",
            human_bytes(cost.bytes),
            human_bytes(limits.max_bytes)
        )));
    }
    if cost.seconds > limits.max_seconds {
        return Err(RequestError::TooCostly(format!(
            "{what} would take about {} on one core, above the limit of {} (--max-time){instead}",
            human_seconds(cost.seconds),
            human_seconds(limits.max_seconds)
        )));
    }
    Ok(cost)
}

/// `1.2 GiB`, `340 MiB`, `12 KiB`.
#[must_use]
pub fn human_bytes(bytes: u64) -> String {
    let b = bytes as f64;
    for (unit, size) in [
        ("TiB", 1u64 << 40),
        ("GiB", 1 << 30),
        ("MiB", 1 << 20),
        ("KiB", 1 << 10),
    ] {
        if bytes >= size {
            return format!("{:.1} {unit}", b / size as f64);
        }
    }
    format!("{bytes} B")
}

/// `3.2 h`, `12 min`, `40 s`.
#[must_use]
pub fn human_seconds(s: f64) -> String {
    if s >= 7200.0 {
        format!("{:.1} h", s / 3600.0)
    } else if s >= 120.0 {
        format!("{:.0} min", s / 60.0)
    } else {
        format!("{s:.1} s")
    }
}
