//! The panels, one file each, and the labels they share. Each panel is a
//! method of the app ending in `_ui`, as egui's demos name them.

use mokey_core::extract::Algorithm;

mod controls;
mod menu;
mod numbers;
mod plots;
mod similar;
mod timeline;
mod view3d;

pub(crate) const ALGORITHMS: [Algorithm; 10] = [
    Algorithm::NearOptimal,
    Algorithm::Cluster1,
    Algorithm::Cluster2,
    Algorithm::Cluster3,
    Algorithm::Cluster4,
    Algorithm::Window,
    Algorithm::Uniform,
    Algorithm::Simplify,
    Algorithm::Optimal,
    Algorithm::CMeans,
];

pub(crate) fn algorithm_label(a: Algorithm) -> &'static str {
    match a {
        Algorithm::Cluster1 => "Cluster 1 (thesis, plain)",
        Algorithm::Cluster2 => "Cluster 2 (thesis, merge)",
        Algorithm::Cluster3 => "Cluster 3 (thesis' traditional)",
        Algorithm::Cluster4 => "Cluster 4 (thesis, κ and τ)",
        Algorithm::Uniform => "Uniform",
        Algorithm::Simplify => "Simplify (largest error first)",
        Algorithm::Optimal => "Optimal (least total error)",
        Algorithm::NearOptimal => "Near-optimal (default)",
        Algorithm::Window => "Window (single pass on the error)",
        Algorithm::CMeans => "C-means (thesis, offline)",
    }
}

/// What each algorithm does, in a sentence, for its tooltip.
pub(crate) fn algorithm_hint(a: Algorithm) -> &'static str {
    match a {
        Algorithm::Cluster1 => {
            "The thesis' Cluster 1: a frame joins the nearest cluster within the threshold, else opens a key frame."
        }
        Algorithm::Cluster2 => {
            "The thesis' Cluster 2: a frame joins the latest cluster when that is the nearest within the threshold, else it is a key frame."
        }
        Algorithm::Cluster3 => {
            "The thesis' traditional clustering: frames near an earlier cluster become reference frames."
        }
        Algorithm::Cluster4 => {
            "The thesis' method: Cluster 3, with the root path's curvature and torsion added to the distance to the latest cluster so that corners stay key frames."
        }
        Algorithm::Uniform => "Every n-th frame: the baseline any method must beat.",
        Algorithm::Simplify => {
            "Starts from the ends and adds the frame with the largest recovery error, one at a time."
        }
        Algorithm::Optimal => {
            "The least total recovery error possible at this count (dynamic programming; slow to precompute on long takes)."
        }
        Algorithm::NearOptimal => {
            "The optimum on a grid of frames, then refined frame by frame: within 2 % of the optimum, one precompute per file."
        }
        Algorithm::Window => {
            "One pass: a key frame wherever the recovery error would pass a tolerance."
        }
        Algorithm::CMeans => {
            "The thesis' sequential C-means on the poses, as many clusters as key frames; each cluster's member nearest its mean is a key frame (time plays no part, as in Cluster 1)."
        }
    }
}
