//! Which way is up in a capture: OpenSim and most TRC writers are +Y up,
//! Vicon, C3D and CMU's BVH are often +Z up. The app's view and the glTF
//! export (glTF is +Y up) both ask.

use glam::DVec3;

/// The up axis of a capture.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Up {
    Y,
    Z,
}

impl Up {
    /// The up axis a motion suggests: the one along which a single frame's
    /// markers spread the most (a standing body is taller than it is wide;
    /// the path of a walk, which runs along the ground, does not count, as
    /// each frame is measured alone). X-up captures are rare and treated as
    /// Y-up.
    #[must_use]
    pub fn detect(positions: &[DVec3], nodes: usize, frames: usize) -> Self {
        if nodes == 0 || frames == 0 {
            return Self::Y;
        }
        let step = (frames / 200).max(1);
        let mut spread = [Vec::new(), Vec::new(), Vec::new()];
        for f in (0..frames).step_by(step) {
            let row = &positions[f * nodes..(f + 1) * nodes];
            let mut lo = DVec3::splat(f64::INFINITY);
            let mut hi = DVec3::splat(f64::NEG_INFINITY);
            for p in row.iter().filter(|p| p.is_finite()) {
                lo = lo.min(*p);
                hi = hi.max(*p);
            }
            if lo.x.is_finite() {
                let d = hi - lo;
                for (k, s) in spread.iter_mut().enumerate() {
                    s.push(d[k]);
                }
            }
        }
        let median = |v: &mut Vec<f64>| {
            if v.is_empty() {
                return 0.0;
            }
            v.sort_by(f64::total_cmp);
            v[v.len() / 2]
        };
        let y = median(&mut spread[1]);
        let z = median(&mut spread[2]);
        if z > y { Self::Z } else { Self::Y }
    }
}
