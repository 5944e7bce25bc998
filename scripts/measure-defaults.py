#!/usr/bin/env python3
"""Measures the defaults of `mokey extract` on the real fixtures: the root
low-pass cutoff for Cluster 4, the centre update (mean or a learning rate η),
and slerp against linear recovery. Prints the mean recovery error (mm)
averaged over the fixtures at 5 % and 10 % key frames for each choice.

Run from the repository root after `cargo build --release`:
    python3 scripts/measure-defaults.py
"""
import json
import statistics
import subprocess

MOKEY = "target/release/mokey"
FIXTURES = [
    "opensim-core/walk_free_01.trc",
    "opensim-core/hist_walk1.trc",
    "opensim-core/init100.trc",
    "opensim-core/dataWithNaNsWithSpaces.trc",
    "pose2sim/S00_P00_T01_BalancingTrial_0-100.trc",
    "trc-data-reader/test_file_03.trc",
]


def extract(fixture, *args):
    out = subprocess.run(
        [MOKEY, "extract", f"tests/fixtures/{fixture}", "--json", *args],
        check=True, capture_output=True, text=True,
    )
    return json.loads(out.stdout)


def table(title, choices, make_args):
    print(f"\n{title}")
    print(f"{'choice':>16} {'5%':>9} {'10%':>9}")
    for choice in choices:
        cells = []
        for rate in ("0.05", "0.1"):
            errors = [extract(f, "--rate", rate, *make_args(choice))["mean_error_mm"] for f in FIXTURES]
            cells.append(statistics.mean(errors))
        print(f"{str(choice):>16} {cells[0]:9.2f} {cells[1]:9.2f}")


table("Cluster 4: root low-pass cutoff (Hz; 0 = none), linear recovery",
      [0, 2, 4, 6, 10, 15], lambda hz: ["--algorithm", "cluster4", "--smoothing", str(hz)])
table("Cluster 3: centre update (mean, or learning rate eta)",
      ["mean", 0.05, 0.2, 0.5, 1.0], lambda c: ["--algorithm", "cluster3"] + ([] if c == "mean" else ["--eta", str(c)]))
table("Recovery, for each algorithm (mean error at 5 % / 10 %)", [], lambda _: [])
for algorithm in ("cluster3", "cluster4", "uniform", "simplify", "optimal"):
    table(f"  {algorithm}", ["linear", "slerp"], lambda r, a=algorithm: ["--algorithm", a, "--recovery", r])

# Cluster 4's weights: A (curvature, 1/m) and B (|torsion|, 1/m) against θ in
# degrees. The SPEC's defaults are the thesis' A = 5, B = 3.
print("\nCluster 4: curvature weight A, torsion weight B (mean error, mm)")
print(f"{'A':>6} {'B':>6} {'5%':>9} {'10%':>9}")
for a in (0, 0.1, 0.5, 1, 5):
    for b in (0, 0.1, 1, 3):
        cells = []
        for rate in ("0.05", "0.1"):
            errors = [extract(f, "--rate", rate, "--algorithm", "cluster4", "--curvature-weight", str(a), "--torsion-weight", str(b))["mean_error_mm"] for f in FIXTURES]
            cells.append(statistics.mean(errors))
        print(f"{a:>6} {b:>6} {cells[0]:9.2f} {cells[1]:9.2f}")
