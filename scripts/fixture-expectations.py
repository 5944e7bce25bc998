#!/usr/bin/env python3
"""Writes tests/fixtures/expectations.json: what each TRC fixture holds, read
from its text by this independent Python reading (not by Mokey's reader), so
the Rust tests check the reader against a second implementation.

Run from the repository root: python3 scripts/fixture-expectations.py
"""
import json
import math
import pathlib

ROOT = pathlib.Path(__file__).resolve().parent.parent
FIXTURES = ROOT / "tests" / "fixtures"


def fields(line):
    if "\t" in line:
        return [f.strip(" ") for f in line.split("\t")]
    return line.split()


def value(text):
    """None for missing (blank, NaN in any case), else the float."""
    if text == "" or text.lower().lstrip("+-") == "nan":
        return None
    v = float(text)
    return v if math.isfinite(v) else None


def read(path):
    lines = path.read_bytes().decode("latin-1").replace("\r", "").split("\n")
    keys = lines[1].split()
    vals = [v.strip() for v in (lines[2].split("\t") if "\t" in lines[2] else lines[2].split())]
    header = dict(zip(keys, vals))
    names_at = next(i for i, l in enumerate(lines) if l.split() and l.split()[0] == "Frame#")
    names = [f for f in fields(lines[names_at])[2:] if f]
    k = names_at + 1
    nxt = [f for f in fields(lines[k]) if f]
    if nxt and all(f[0] in "XYZxyz" and f[1:].isdigit() for f in nxt):
        k += 1
    rows = []
    for n, line in enumerate(lines[k:], start=k + 1):
        if line.strip() == "":
            continue
        rows.append((n, fields(line)))
    markers = len(names)
    missing = 0
    zeros = 0
    samples = {}
    # The presence mask over the samples, frame-major, as alternating runs
    # of present and missing samples, present first (Mokey's own form).
    runs = [0]
    for r, (n, f) in enumerate(rows):
        for m in range(markers):
            triple = f[2 + 3 * m : 5 + 3 * m]
            vals3 = [value(t) for t in triple] if len(triple) == 3 else [None]
            absent = any(v is None for v in vals3)
            if (len(runs) % 2 == 0) != absent:
                runs.append(0)
            runs[-1] += 1
            if absent:
                missing += 1
            else:
                if vals3 == [0.0, 0.0, 0.0]:
                    zeros += 1
                samples[(r, m)] = (n, triple)
    picks = []
    for r0, m0 in [(0, 0), (len(rows) // 2, markers // 2), (len(rows) - 1, markers - 1)]:
        # The first present sample at or after (r0, m0), in file order.
        for r in range(r0, len(rows)):
            found = next(
                (m for m in range(m0 if r == r0 else 0, markers) if (r, m) in samples), None
            )
            if found is not None:
                line, triple = samples[(r, found)]
                picks.append({"frame": r, "marker": names[found], "line": line, "text": triple})
                break
    return {
        "frames": len(rows),
        "markers": markers,
        "names_first": names[0],
        "names_last": names[-1],
        "rate": float(header["DataRate"]),
        "units": header.get("Units", "").strip(),
        "missing": missing,
        "zero_samples": zeros,
        "first_frame_number": int(float(rows[0][1][0])),
        "first_time": float(rows[0][1][1]),
        "last_time": float(rows[-1][1][1]),
        "samples": picks,
        "missing_runs": runs,
    }


def main():
    out = {}
    for path in sorted(FIXTURES.glob("*/*.trc")):
        out[str(path.relative_to(FIXTURES))] = read(path)
    target = FIXTURES / "expectations.json"
    target.write_text(json.dumps(out, indent=1, ensure_ascii=False) + "\n")
    print(f"wrote {target.relative_to(ROOT)}: {len(out)} fixtures")


if __name__ == "__main__":
    main()
