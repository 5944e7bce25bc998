#!/usr/bin/env bash
# `mokey batch` over a library (issue 27): every fixture, linked again and
# again into target/bench-batch/ until the folder holds MEGABYTES (default
# 1024), run on one core and then on two, in the same run. Prints frames/s
# per core, the scaling from 1 to 2 cores and each run's peak memory
# (/usr/bin/time), which must stay near the largest file's need, not the
# folder's. Hard links: nothing large is written or committed.
#
#   scripts/bench-batch.sh [MEGABYTES] [extract flags…]
set -euo pipefail
cd "$(dirname "$0")/.."

megabytes=${1:-1024}
shift || true
cargo build --release -p mokey-cli --locked --quiet
lib=target/bench-batch/library
rm -rf "$lib"
mkdir -p "$lib"
files=$(find tests/fixtures -type f \( -name '*.trc' -o -name '*.c3d' -o -name '*.bvh' -o -name '*.htr' \))
per=$(du -cb $files | tail -1 | cut -f1)
copies=$(( (megabytes * 1024 * 1024 + per - 1) / per ))
for k in $(seq 1 "$copies"); do
  for f in $files; do
    to="$lib/$k/${f#tests/fixtures/}"
    mkdir -p "$(dirname "$to")"
    ln "$f" "$to"
  done
done
echo "library: $(find "$lib" -type f | wc -l) files, $(find "$lib" -type f -printf '%s\n' | awk '{s += $1} END {printf "%.0f MB", s / 1e6}') ($copies copies of the fixtures)"
for jobs in 1 2; do
  /usr/bin/time -f "peak %M KB" -o target/bench-batch/time-$jobs \
    target/release/mokey batch "$lib" --csv target/bench-batch/jobs-$jobs.csv --jobs "$jobs" --json "$@" \
    > target/bench-batch/summary-$jobs.json
  python3 - "$jobs" <<'PY'
import json, sys
j = sys.argv[1]
s = json.load(open(f"target/bench-batch/summary-{j}.json"))
peak = open(f"target/bench-batch/time-{j}").read().strip()
print(f"--jobs {j}: {s['files']} files ({s['failed']} failed), {s['frames']} frames in {s['seconds']:.1f} s: "
      f"{s['frames_per_second']:.0f} frames/s, {s['frames_per_second'] / int(j):.0f} per core; {peak}")
PY
done
python3 - <<'PY'
import json
one, two = (json.load(open(f"target/bench-batch/summary-{j}.json")) for j in (1, 2))
print(f"scaling from 1 to 2 cores: {one['seconds'] / two['seconds']:.2f}×")
PY
