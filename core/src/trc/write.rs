//! The TRC writer: the layout OpenSim's `TRCFileAdapter` reads.

use std::fmt::Write as _;

use crate::motion::Motion;
use crate::skeleton::Skeleton;

/// How numbers and extras are written.
#[derive(Clone, Copy, Debug, Default)]
pub struct WriteOptions<'a> {
    /// Digits after the decimal point; `None` writes the shortest text that
    /// reads back to the same `f64`, so `read(write(m)) == m` exactly.
    pub decimals: Option<usize>,
    /// Write the thesis' `Child Parent` lines into the header (§8.1). Plain
    /// TRC readers such as OpenSim do not expect them there: by default the
    /// hierarchy goes into a `NAME.trc.hierarchy` sidecar instead (see
    /// [`Skeleton::to_hierarchy_text`]).
    pub embedded_hierarchy: Option<&'a Skeleton>,
}

/// Writes a motion as TRC text: five header lines, a blank line, then one
/// tab-separated row per frame with blank fields for missing samples; LF.
#[must_use]
pub fn write(motion: &Motion, options: &WriteOptions<'_>) -> String {
    let frames = motion.frame_count();
    let markers = motion.marker_count();
    let mut out = String::with_capacity(64 + frames * (16 + markers * 30));
    let h = &motion.trc_header;
    let rate = motion.frame_rate_hz;
    let name = if h.source_name.is_empty() {
        "mokey.trc"
    } else {
        h.source_name.as_str()
    };
    // Writing into a String cannot fail.
    let _ = writeln!(out, "PathFileType\t4\t(X/Y/Z)\t{name}");
    out.push_str(
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n",
    );
    let first_frame = motion.frame_numbers.first().copied().unwrap_or(1);
    let _ = writeln!(
        out,
        "{rate}\t{}\t{frames}\t{markers}\t{}\t{}\t{}\t{}",
        h.camera_rate_hz.unwrap_or(rate),
        motion.units.name,
        h.orig_data_rate_hz.unwrap_or(rate),
        h.orig_data_start_frame.unwrap_or(first_frame),
        h.orig_num_frames
            .unwrap_or_else(|| i64::try_from(frames).unwrap_or(i64::MAX)),
    );
    if let Some(skeleton) = options.embedded_hierarchy {
        out.push_str(&skeleton.to_hierarchy_text());
    }
    out.push_str("Frame#\tTime");
    for name in &motion.marker_names {
        let _ = write!(out, "\t{name}\t\t");
    }
    out.push_str("\n\t");
    for m in 1..=markers {
        let _ = write!(out, "\tX{m}\tY{m}\tZ{m}");
    }
    out.push_str("\n\n");
    for f in 0..frames {
        let _ = write!(out, "{}\t", motion.frame_numbers[f]);
        number(&mut out, motion.times_secs[f], options.decimals);
        for p in motion.frame(f) {
            if crate::motion::is_present(*p) {
                for v in [p.x, p.y, p.z] {
                    out.push('\t');
                    number(&mut out, v, options.decimals);
                }
            } else {
                out.push_str("\t\t\t");
            }
        }
        out.push('\n');
    }
    out
}

fn number(out: &mut String, v: f64, decimals: Option<usize>) {
    let _ = match decimals {
        Some(d) => write!(out, "{v:.d$}"),
        None => write!(out, "{v}"),
    };
}
