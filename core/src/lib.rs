//! Mokey's core: motion capture in, skeletons, key frames and recovered motion out.
//!
//! The core parses from bytes and never touches a file system, a window or a
//! GPU, so the same code runs in the command line, the desktop app and the
//! browser. See `README.md` beside this crate for the module map.

pub mod anchor;
pub mod articulated;
pub mod axes;
pub mod bvh;
pub mod c3d;
pub mod channels;
pub mod contact;
pub mod cost;
pub mod cubic;
pub mod diagnostics;
pub mod export;
pub mod extract;
pub mod geometry;
pub mod htr;
pub mod keyfile;
pub mod load;
pub mod measure;
pub mod motion;
pub mod pipeline;
pub mod pose;
pub mod presence;
pub mod quat;
pub mod recover;
pub mod refine;
pub mod search;
pub mod segment;
pub mod similar;
pub mod skeleton;
pub mod tolerance;
pub mod trc;
pub mod weights;
pub mod window;

pub use diagnostics::{Location, ParseError, Warning, WarningCode};
pub use load::{Format, LoadError, LoadOptions, Loaded, Mode, load};
pub use motion::{Motion, Units};
pub use skeleton::{HierarchyEntry, Skeleton, SkeletonError, SkeletonSource, parse_hierarchy};
