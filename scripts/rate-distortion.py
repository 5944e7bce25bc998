#!/usr/bin/env python3
"""Writes docs/rate-distortion.md: mean / max recovery error (mm) at 2, 5,
10 and 20 % key frames for every algorithm and both recovery modes on real
fixtures, from `mokey sweep --json`. Run from the repository root after
`cargo build --release`:  python3 scripts/rate-distortion.py
"""
import json
import pathlib
import subprocess

FIXTURES = [
    "opensim-core/walk_free_01.trc",
    "opensim-core/init100.trc",
    "opensim-core/hist_walk1.trc",
    "pose2sim/S00_P00_T01_BalancingTrial_0-100.trc",
    "trc-data-reader/test_file_03.trc",
]
ALGORITHMS = "cluster1,cluster2,cluster3,cluster4,window,uniform,simplify,near-optimal,optimal"
RATES = ["0.02", "0.05", "0.1", "0.2"]

out = ["# Rate against distortion on the fixtures", "",
       "Written by `scripts/rate-distortion.py` from `mokey sweep --json` with the",
       "default parameters (A = 5, B = 3, root low-pass 2 Hz, centre = mean).",
       "Each cell: mean / max per-frame error in mm; `k+r` = key frames + reference",
       "frames where an algorithm makes reference frames. The optimum's count is its",
       "key frames only, so clusterings with many reference frames (extra anchors)",
       "can undercut it — compare at equal anchors for those (see tests).", ""]
for fixture in FIXTURES:
    for recovery in ["linear", "slerp"]:
        res = subprocess.run(["target/release/mokey", "sweep", f"tests/fixtures/{fixture}",
                              "--algorithms", ALGORITHMS, "--rates", ",".join(RATES),
                              "--recovery", recovery, "--json"],
                             check=True, capture_output=True, text=True)
        data = json.loads(res.stdout)
        out.append(f"## {fixture} — {data['frames']} frames, {recovery} recovery")
        out.append("")
        out.append("| algorithm | " + " | ".join(f"{float(r)*100:g} %" for r in RATES) + " |")
        out.append("|---|" + "---|" * len(RATES))
        for algorithm in ALGORITHMS.split(","):
            cells = []
            for r in RATES:
                row = next(x for x in data["rows"] if x["algorithm"] == algorithm and abs(x["target_rate"] - float(r)) < 1e-12)
                extra = f" ({row['keyframes']}+{row['reference_frames']})" if row["reference_frames"] else ""
                cells.append(f"{row['mean_error_mm']:.2f} / {row['max_error_mm']:.1f}{extra}")
            out.append(f"| {algorithm} | " + " | ".join(cells) + " |")
        out.append("")
path = pathlib.Path("docs/rate-distortion.md")
path.write_text("\n".join(out) + "\n")
print(f"wrote {path}")
