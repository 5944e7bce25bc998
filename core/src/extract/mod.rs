//! Key-frame extraction (thesis §7.1, SPEC §7): the thesis' four online
//! clusterings and the baselines — uniform sampling, curve simplification
//! and the optimum — one submodule each (`selection`: what they return;
//! `params`: their knobs and the root geometry; `cluster`; `baseline`;
//! `optimum`: the segment-cost tables, the optimum and the near-optimum).
//! The searches for a count are in [`crate::search`], the window in
//! [`crate::window`], the refinement in [`crate::refine`].
//!
//! Frame 0 and the last frame are always key frames. Every algorithm
//! labels each frame a key frame (it opened a cluster), a reference frame
//! (it belongs to an earlier cluster, stored as cluster id + root position)
//! or an interpolated frame.

mod baseline;
mod cluster;
mod cmeans;
mod optimum;
mod params;
mod selection;

pub use baseline::*;
pub use cluster::*;
pub use cmeans::*;
pub use optimum::*;
pub use params::*;
pub use selection::*;
