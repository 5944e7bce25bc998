#!/usr/bin/env python3
"""Writes tests/fixtures/c3d_expectations.json: what each C3D fixture holds,
as ezc3d (an independent C++ reader, through its Python package) reads it,
so the Rust C3D reader is checked against a second implementation.

Run from the repository root: python3 scripts/c3d-expectations.py
(installs ezc3d with pip if it is missing).
"""
import json
import pathlib
import subprocess
import sys

try:
    import ezc3d
except ImportError:
    subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "ezc3d"], check=True)
    import ezc3d
import numpy as np

ROOT = pathlib.Path(__file__).resolve().parent.parent
FIXTURES = ROOT / "tests" / "fixtures"

out = {}
for path in sorted(FIXTURES.glob("*/*.c3d")):
    c = ezc3d.c3d(str(path))
    points = c["data"]["points"]  # 4 × markers × frames, NaN where residual < 0
    params = c["parameters"]["POINT"]
    _, markers, frames = points.shape
    rng = np.random.default_rng(7)
    samples = []
    for _ in range(25):
        f = int(rng.integers(frames))
        m = int(rng.integers(markers))
        xyz = points[:3, m, f]
        samples.append(
            {"frame": f, "marker": m, "xyz": None if np.isnan(xyz).any() else [float(v) for v in xyz]}
        )
    # The presence mask, frame-major, as alternating runs of present and
    # missing samples, present first (Mokey's own form).
    absent = np.isnan(points[:3]).any(axis=0).T.reshape(-1)  # frames × markers
    runs = [0]
    for a in absent:
        if (len(runs) % 2 == 0) != bool(a):
            runs.append(0)
        runs[-1] += 1
    out[str(path.relative_to(FIXTURES))] = {
        "frames": int(frames),
        "markers": int(markers),
        "rate": float(params["RATE"]["value"][0]),
        "units": params["UNITS"]["value"][0].strip(),
        # ezc3d counts frames from 0; the file's own numbering starts at 1.
        "first_frame": int(c["header"]["points"]["first_frame"]) + 1,
        "labels": [l.strip() for l in params["LABELS"]["value"]][:markers],
        "missing": int(np.isnan(points[0]).sum()),
        "analog_per_frame": int(c["header"]["analogs"]["size"]) and int(
            c["parameters"]["ANALOG"]["USED"]["value"][0]
            * round(c["header"]["analogs"]["frame_rate"] / params["RATE"]["value"][0])
        ),
        "samples": samples,
        "missing_runs": runs,
    }
(FIXTURES / "c3d_expectations.json").write_text(json.dumps(out, indent=1) + "\n")
print(f"wrote {len(out)} files")
