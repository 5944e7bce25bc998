#!/usr/bin/env python3
"""BVH and C3D read time against Python peers, in the same run (issue 4).

  python3 scripts/bench-peers-formats.py bvh|c3d

BVH: the CMU walk (`pybvh/cmu_12_01_walk.bvh`) with its motion rows repeated
to ~50 000 frames, against the `bvh` package (bvh-python: tokenising, then
every channel value as a float). C3D: the Vicon walk
(`opensim-core/test_walking.c3d`, float, 40 points, 12 analog channels) with
its frames repeated to 32 240 (40 copies; POINT:FRAMES is 16-bit signed),
against ezc3d (C++ under Python) and py-c3d (`c3d`, NumPy). The peers run in
an already-started Python; mokey runs as a whole process (`mokey info
--json`: read, forward kinematics or the missing count, the tree), so the
ratio is conservative. Tiled files live in target/bench-peers/.
"""
import json
import os
import struct
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
os.chdir(ROOT)
WORK = "target/bench-peers"
os.makedirs(WORK, exist_ok=True)
MOKEY = "target/release/mokey"


def need(module, package=None):
    try:
        return __import__(module)
    except ImportError:
        subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", package or module], check=True)
        return __import__(module)


def best(f, n=3):
    times = []
    for _ in range(n):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    return min(times)


def mokey_run(path):
    out = subprocess.run([MOKEY, "info", path, "--json"], check=True, capture_output=True)
    return json.loads(out.stdout)


def report(path, frames, peers, mokey_s):
    mb = os.path.getsize(path) / 1e6
    print(f"file: {path}: {mb:.1f} MB, {frames} frames")
    for name, secs in peers:
        print(f"  {name:38s} {secs * 1e3:8.1f} ms  {mb / secs:7.1f} MB/s")
    print(f"  {'mokey info --json (whole process)':38s} {mokey_s * 1e3:8.1f} ms  {mb / mokey_s:7.1f} MB/s")
    for name, secs in peers:
        print(f"  mokey is {secs / mokey_s:.1f}x faster than {name}")


def bench_bvh():
    bvh = need("bvh")
    src = "tests/fixtures/pybvh/cmu_12_01_walk.bvh"
    path = f"{WORK}/cmu_12_01_walk_tiled.bvh"
    text = open(src, newline="").read()
    head, motion = text.split("MOTION", 1)
    lines = [l for l in motion.splitlines() if l.strip()]
    rows = lines[2:]
    frame_time = lines[1].split(":", 1)[1].strip()
    copies = 50_000 // len(rows) + 1
    with open(path, "w", newline="") as out:
        out.write(f"{head}MOTION\nFrames: {copies * len(rows)}\nFrame Time: {frame_time}\n")
        for _ in range(copies):
            out.write("\n".join(rows) + "\n")

    def peer():
        mocap = bvh.Bvh(open(path).read())
        values = [[float(v) for v in frame] for frame in mocap.frames]
        assert len(values) == copies * len(rows)

    info = mokey_run(path)
    report(path, info["frames"], [("bvh-python (parse + floats)", best(peer, 2))], best(lambda: mokey_run(path)))


def bench_c3d():
    ezc3d = need("ezc3d")
    c3d = need("c3d")
    import numpy as np

    src = "tests/fixtures/opensim-core/test_walking.c3d"
    path = f"{WORK}/test_walking_tiled.c3d"
    b = bytearray(open(src, "rb").read())
    start = (struct.unpack("<H", b[16:18])[0] - 1) * 512
    first, last = struct.unpack("<HH", b[6:10])
    frames = last - first + 1
    copies = 40
    out = b[:start] + b[start:] * copies
    total = frames * copies
    out[8:10] = struct.pack("<H", first + total - 1)
    # POINT:FRAMES and TRIAL:ACTUAL_END_FIELD to match.
    at, groups = 512 + 4, {}
    while True:
        n, gid = struct.unpack("bb", out[at : at + 2])
        if n == 0:
            break
        name = bytes(out[at + 2 : at + 2 + abs(n)]).decode()
        nxt = at + 2 + abs(n)
        off = struct.unpack("<h", out[nxt : nxt + 2])[0]
        if gid < 0:
            groups[-gid] = name
        else:
            data = nxt + 4 + out[nxt + 3]
            key = f"{groups.get(gid)}:{name}"
            if key == "POINT:FRAMES":
                out[data : data + 2] = struct.pack("<h", total)
            if key == "TRIAL:ACTUAL_END_FIELD":
                out[data : data + 4] = struct.pack("<HH", (first + total - 1) & 0xFFFF, (first + total - 1) >> 16)
        if off <= 0:
            break
        at = nxt + off
    open(path, "wb").write(out)

    def peer_ezc3d():
        data = ezc3d.c3d(path)["data"]["points"]
        assert data.shape[2] == total

    def peer_pyc3d():
        with open(path, "rb") as handle:
            reader = c3d.Reader(handle)
            points = np.stack([p for _, p, _ in reader.read_frames()])
        assert len(points) == total

    info = mokey_run(path)
    assert info["frames"] == total, info["frames"]
    peers = [(f"ezc3d {ezc3d.__version__} (C++), points + analogs", best(peer_ezc3d)), (f"py-c3d {c3d.__version__} (NumPy), read_frames", best(peer_pyc3d, 1))]
    report(path, info["frames"], peers, best(lambda: mokey_run(path)))


subprocess.run(["cargo", "build", "--release", "--quiet", "--bin", "mokey"], check=True)
{"bvh": bench_bvh, "c3d": bench_c3d}[sys.argv[1]]()
