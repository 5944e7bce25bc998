//! Writing an HTR file: the figure's hierarchy, base positions and each
//! segment's rows, the no-data mark where a gap starts.

use std::fmt::Write as _;

use crate::articulated::{Articulated, EulerOrder};

/// What the writer cannot take from the figure.
#[derive(Clone, Copy, Debug)]
pub struct WriteOptions {
    pub order: EulerOrder,
    /// `GlobalAxisofGravity`: 0 = X, 1 = Y, 2 = Z.
    pub gravity_axis: usize,
}

impl Default for WriteOptions {
    fn default() -> Self {
        Self {
            order: EulerOrder::ZYX,
            gravity_axis: 1,
        }
    }
}

/// Writes a figure as HTR: every joint a segment, its rest translation as
/// the base position (base rotation zero), each frame's translation less
/// the rest and its rotation as Euler angles in degrees, SF 1. Bone lengths
/// are the distance to the first child (0 for leaves, so reading it back
/// adds no tips). Numbers are the shortest text that reads back to the same
/// `f64`.
#[must_use]
pub fn write(figure: &Articulated, options: &WriteOptions) -> String {
    write_with_gaps(figure, options, &[])
}

/// [`write()`], with Motion Analysis' no-data mark (9999999 in every value)
/// for each (frame, joint) of `no_data`, sorted: where the source had no
/// data, the file says so rather than holding a value.
#[must_use]
pub fn write_with_gaps(
    figure: &Articulated,
    options: &WriteOptions,
    no_data: &[(usize, usize)],
) -> String {
    let n = figure.joint_count();
    let axis = ["X", "Y", "Z"];
    let mut out = String::new();
    let _ = writeln!(
        out,
        "#Hierarchical Translation and Rotation (.htr) file, written by Mokey"
    );
    let _ = writeln!(out, "[Header]");
    let _ = writeln!(out, "FileType htr");
    let _ = writeln!(out, "DataType HTRS");
    let _ = writeln!(out, "FileVersion 1");
    let _ = writeln!(out, "NumSegments {n}");
    let _ = writeln!(out, "NumFrames {}", figure.frames);
    let _ = writeln!(out, "DataFrameRate {}", figure.rate_hz);
    let _ = writeln!(out, "EulerRotationOrder {}", options.order.name());
    let _ = writeln!(out, "CalibrationUnits {}", figure.units.name);
    let _ = writeln!(out, "RotationUnits Degrees");
    let _ = writeln!(
        out,
        "GlobalAxisofGravity {}",
        axis[options.gravity_axis.min(2)]
    );
    let _ = writeln!(out, "BoneLengthAxis Y");
    let _ = writeln!(out, "ScaleFactor 1");
    let _ = writeln!(out, "[SegmentNames&Hierarchy]");
    let _ = writeln!(out, "#CHILD\tPARENT");
    for i in 0..n {
        let parent = figure.parents[i].map_or("GLOBAL", |p| figure.names[p].as_str());
        let _ = writeln!(out, "{}\t{parent}", figure.names[i]);
    }
    let _ = writeln!(out, "[BasePosition]");
    let _ = writeln!(out, "#SegmentName\tTx\tTy\tTz\tRx\tRy\tRz\tBoneLength");
    for i in 0..n {
        let r = figure.rest[i];
        let bone = (0..n)
            .find(|&c| figure.parents[c] == Some(i))
            .map_or(0.0, |c| figure.rest[c].length());
        let _ = writeln!(
            out,
            "{}\t{}\t{}\t{}\t0\t0\t0\t{bone}",
            figure.names[i], r.x, r.y, r.z
        );
    }
    let _ = writeln!(out, "#Beginning of Data. Separated by tabs");
    for i in 0..n {
        let _ = writeln!(out, "[{}]", figure.names[i]);
        let _ = writeln!(out, "#Fr\tTx\tTy\tTz\tRx\tRy\tRz\tSF");
        for f in 0..figure.frames {
            if no_data.binary_search(&(f, i)).is_ok() {
                let _ = writeln!(out, "{}{}", f + 1, "\t9999999".repeat(7));
                continue;
            }
            let t = figure.translations[f * n + i] - figure.rest[i];
            let a = options.order.angles(figure.rotations[f * n + i]);
            let _ = writeln!(
                out,
                "{}\t{}\t{}\t{}\t{}\t{}\t{}\t1",
                f + 1,
                t.x,
                t.y,
                t.z,
                a[0].to_degrees(),
                a[1].to_degrees(),
                a[2].to_degrees()
            );
        }
    }
    let _ = writeln!(out, "[EndOfFile]");
    out
}
