#!/usr/bin/env bash
# Times `mokey info` on a large TRC against pandas.read_csv reading the same
# file, in the same run, and prints the ratio (issue 2's goal: ≥ 4×, as a
# whole mokey process against pandas inside an already-running Python, with
# mokey's peak memory under 2× the file size).
#
# The file is built by tiling the data rows of a real fixture, text as
# written, until it passes the target size (default 75 MB). Nothing large is
# committed; it lives in target/bench-peers/.
#
#   scripts/bench-peers.sh [FIXTURE.trc] [MEGABYTES]
#   scripts/bench-peers.sh bvh   # BVH against the `bvh` package (issue 4)
#   scripts/bench-peers.sh c3d   # C3D against ezc3d and py-c3d (issue 4)
set -euo pipefail
cd "$(dirname "$0")/.."

case "${1:-}" in
bvh | c3d)
  exec python3 scripts/bench-peers-formats.py "$1"
  ;;
esac

fixture=${1:-tests/fixtures/opensim-core/test_walking.trc}
megabytes=${2:-75}
work=target/bench-peers
mkdir -p "$work"
big="$work/$(basename "${fixture%.trc}")_${megabytes}MB.trc"

python3 -c 'import pandas' 2>/dev/null || python3 -m pip install --quiet pandas
# GNU time measures mokey's peak memory from a small parent (a child forked
# from a Python that holds a DataFrame would inherit its pages).
[ -x /usr/bin/time ] || { apt-get update -qq && apt-get install -y -qq time; }
cargo build --release --quiet --bin mokey

python3 - "$fixture" "$big" "$megabytes" <<'PY'
import os, sys
src, dst, mb = sys.argv[1], sys.argv[2], float(sys.argv[3])
if os.path.exists(dst) and os.path.getsize(dst) >= mb * 1e6:
    sys.exit(0)
lines = open(src, newline="").read().split("\n")
names_at = next(i for i, l in enumerate(lines) if l.startswith("Frame#"))
head, rows = lines[: names_at + 2], [l for l in lines[names_at + 2 :] if l.strip()]
rate = float(lines[2].split("\t")[0])
with open(dst, "w", newline="") as out:
    out.write("\n".join(head) + "\n\n")
    size, frame = 0, 0
    while size < mb * 1e6:
        for r in rows:
            fields = r.split("\t")
            fields[0], fields[1] = str(frame + 1), f"{frame / rate:.6f}"
            line = "\t".join(fields) + "\n"
            out.write(line)
            size += len(line)
            frame += 1
PY

python3 - "$big" <<'PY'
import json, os, subprocess, sys, time
import pandas as pd

path = sys.argv[1]
size = os.path.getsize(path)
mokey = "target/release/mokey"

def best(f, n=3):
    times = []
    for _ in range(n):
        t = time.perf_counter(); f(); times.append(time.perf_counter() - t)
    return min(times)

# pandas: the C engine, single-threaded, inside this running interpreter,
# skipping the five header lines and the blank line as pyomeca/Pose2Sim do.
def pandas_read():
    df = pd.read_csv(path, sep="\t", skiprows=6, header=None, engine="c")
    assert len(df) > 0
pandas_s = best(pandas_read)

def mokey_run():
    out = subprocess.run([mokey, "info", path, "--json"], check=True, capture_output=True)
    info = json.loads(out.stdout)
    assert info["frames"] > 0
    return info
info = mokey_run()
mokey_s = best(mokey_run)
def mokey_one_thread():
    subprocess.run([mokey, "info", path, "--json", "--threads", "1"], check=True, capture_output=True)
mokey1_s = best(mokey_one_thread)
timed = subprocess.run(["/usr/bin/time", "-f", "%M", mokey, "info", path, "--json"],
                       check=True, capture_output=True, text=True)
peak_kib = int(timed.stderr.strip().splitlines()[-1])

mb = size / 1e6
print(f"file: {path}: {mb:.1f} MB, {info['frames']} frames, {info['markers']} markers")
print(f"pandas.read_csv (C engine, in-process): {pandas_s*1e3:8.1f} ms  {mb/pandas_s:7.1f} MB/s  (pandas {pd.__version__})")
print(f"mokey info --json --threads 1:          {mokey1_s*1e3:8.1f} ms  {mb/mokey1_s:7.1f} MB/s")
print(f"mokey info --json (whole process):      {mokey_s*1e3:8.1f} ms  {mb/mokey_s:7.1f} MB/s")
print(f"ratio, one thread: mokey is {pandas_s/mokey1_s:.2f}x faster than pandas (goal >= 4x)")
print(f"ratio, every core ({os.cpu_count()}): mokey is {pandas_s/mokey_s:.2f}x faster than pandas")
print(f"mokey peak memory: {peak_kib/1024:.1f} MiB = {peak_kib*1024/size:.2f}x the file (goal < 2x)")
PY
