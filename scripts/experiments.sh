#!/usr/bin/env bash
# The thesis' experiments on the four fixture motions (issue 6).
#
#   scripts/experiments.sh          regenerate docs/experiments/ (full grid,
#                                   ~10 min on a 2-core machine)
#   scripts/experiments.sh --quick  the reduced grid into
#                                   target/experiments-quick/ (what CI runs),
#                                   then check that the summary tables of
#                                   README.md and docs/experiments/ match it
set -euo pipefail
cd "$(dirname "$0")/.."

summary() { sed -n '/<!-- summary -->/,/<!-- \/summary -->/p' "$1"; }

if [ "${1:-}" = "--quick" ]; then
  out=target/experiments-quick
  cargo run --release --locked --quiet --bin mokey -- report --quick --out "$out"
  for page in README.md docs/experiments/README.md; do
    if ! diff <(summary "$out/README.md") <(summary "$page"); then
      echo "experiments: the summary table of $page differs from a fresh run (above); rerun scripts/experiments.sh and copy its table"
      exit 1
    fi
  done
  echo "experiments: the summary tables match a fresh run"
else
  cargo run --release --locked --quiet --bin mokey -- report --out docs/experiments
fi
