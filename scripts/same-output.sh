#!/usr/bin/env bash
# Shows that a change left every CLI output as it was: runs two `mokey`
# binaries (an earlier commit's and this one's) over every fixture with the
# same commands and compares what they print and write, byte for byte, the
# timings (`elapsed_ms`) aside. Used for the house re-laid (issue 24): a
# refactor must change nothing a user sees.
#
#   scripts/same-output.sh OLD_MOKEY NEW_MOKEY
#
# To build the earlier binary without touching this checkout:
#   git worktree add /tmp/base COMMIT && (cd /tmp/base && cargo build --release -p mokey-cli)
#   cargo build --release -p mokey-cli
#   scripts/same-output.sh /tmp/base/target/release/mokey target/release/mokey
#
# Per fixture: `info --json`; `extract --json` with the default and six other
# requests (cluster1 by θ, cluster3 and cluster4 by rate with refinement,
# the window, uniform with slerp, simplify by count), the default also
# writing its key-frame file, recovered TRC and key-row TRC; `recover` of
# that key-frame file; `convert` to TRC; `sweep --json` on the short ones.
# Exit status 1 and the differing files listed when anything differs.
set -euo pipefail
old=$(realpath "$1")
new=$(realpath "$2")
cd "$(dirname "$0")/.."
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# Timings differ run to run; nothing else may.
mask() { sed -E 's/"elapsed_ms": ?[0-9.e+-]+/"elapsed_ms":_/g'; }

run_all() { # BIN OUT
  local bin=$1 out=$2 f s status
  mkdir -p "$out"
  while read -r f; do
    s=$(echo "$f" | tr '/' '_')
    status=0
    "$bin" info --json "$f" >"$out/$s.info.json" 2>&1 || status=$?
    echo "status $status" >>"$out/$s.info.json"
    local i=0
    while read -r args; do
      i=$((i + 1))
      status=0
      # shellcheck disable=SC2086
      "$bin" extract --json "$f" $args 2>&1 | mask >"$out/$s.extract$i.json" || status=$?
      echo "status $status" >>"$out/$s.extract$i.json"
    done <<'EOF'
--algorithm cluster1 --threshold 10
--algorithm cluster3 --rate 0.05 --refine
--algorithm cluster4 --rate 0.1 --refine
--algorithm window --rate 0.05
--algorithm uniform --rate 0.05 --recovery slerp
--algorithm simplify --count 12
EOF
    status=0
    "$bin" extract --json "$f" -o "$out/$s.mkf" --recovered-trc "$out/$s.recovered.trc" \
      --keyframes-trc "$out/$s.keys.trc" 2>&1 | mask >"$out/$s.extract0.json" || status=$?
    echo "status $status" >>"$out/$s.extract0.json"
    if [ -f "$out/$s.mkf" ]; then
      "$bin" recover "$out/$s.mkf" --output "$out/$s.recover.trc" >"$out/$s.recover.txt" 2>&1 || true
    fi
    "$bin" convert "$f" "$out/$s.convert.trc" >"$out/$s.convert.txt" 2>&1 || true
    if [ "$(stat -c %s "$f")" -lt 400000 ]; then
      "$bin" sweep --json "$f" --algorithms cluster3,window,uniform,optimal --rates 0.05,0.1 \
        2>&1 | mask >"$out/$s.sweep.json" || true
    fi
  done < <(find tests/fixtures -type f \( -name '*.trc' -o -name '*.c3d' -o -name '*.bvh' -o -name '*.htr' \) | sort)
  # The files name where they were written; make the two runs' folders one.
  sed -i "s|$out|OUT|g" "$out"/*.json "$out"/*.txt
}

run_all "$old" "$work/old"
run_all "$new" "$work/new"
n=$(find "$work/old" -type f | wc -l)
if diff -rq "$work/old" "$work/new"; then
  echo "same-output: $n outputs over $(find tests/fixtures -type f \( -name '*.trc' -o -name '*.c3d' -o -name '*.bvh' -o -name '*.htr' \) | wc -l) fixtures, byte-identical (elapsed_ms aside)"
else
  echo "same-output: outputs differ (above)"
  exit 1
fi
