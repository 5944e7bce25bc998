#!/usr/bin/env bash
# The same code natively and as wasm32 (WASI, under node) in one run, with
# the ratio per step. Needs node ≥ 20 (its node:wasi module).
#
#   scripts/bench-wasm.sh        the pipeline on 10 478 × 40 frames
#                                (benches/src/bin/pipeline-timing.rs)
#   scripts/bench-wasm.sh near   the app's default on the four experiment
#                                motions: its table, then each rate change
#                                (benches/src/bin/near-timing.rs;
#                                MOKEY_RECOVERY and MOKEY_RUNS pass to both)
set -euo pipefail
cd "$(dirname "$0")/.."
bin=pipeline-timing
args=()
if [ "${1:-}" = "near" ]; then
  bin=near-timing
  args=(near)
fi
rustup target add wasm32-wasip1 >/dev/null
cargo build --release --quiet -p mokey-benches --bin "$bin"
cargo build --release --quiet -p mokey-benches --bin "$bin" --target wasm32-wasip1
# node 20's experimental WASI segfaults when the process exits, and after a
# long run it lost the last lines; the wasm writes its lines to a file, and
# the pipeline's steps run one process each (by name, as the native binary
# lists them), so a crash takes nothing with it.
out=$(mktemp)
run_wasm() {
  # In a subshell, so the crash is reported by the subshell, whose stderr
  # is silenced, and not by this one; `|| true`, because the subshell
  # inherits `set -e` and would otherwise stop the script with node's 139.
  (node --no-warnings -e '
const fs = require("fs"); const { WASI } = require("node:wasi");
const fd = fs.openSync(process.argv[1], "a");
const env = {}; for (const k of ["MOKEY_RECOVERY", "MOKEY_RUNS"]) if (process.env[k]) env[k] = process.env[k];
const wasi = new WASI({ version: "preview1", args: ["x", ...process.argv.slice(3)], env, stdout: fd });
const m = new WebAssembly.Module(fs.readFileSync(process.argv[2]));
const i = new WebAssembly.Instance(m, wasi.getImportObject());
wasi.start(i);
fs.closeSync(fd);' "$out" "target/wasm32-wasip1/release/$bin.wasm" "$@" 2>/dev/null || true) 2>/dev/null
}
# The pipeline's steps run natively and as wasm in turn, one step at a
# time, so that a machine that drifts (a busy neighbour, a slower minute)
# moves both sides of a ratio alike; the app's default runs as one process
# each way.
if [ "$bin" = near-timing ]; then
  native=$("target/release/$bin" "${args[@]}")
  run_wasm "${args[@]}"
else
  native=""
  for step in $(PIPELINE_TIMING_RUNS=0 "target/release/$bin"); do
    native+="$("target/release/$bin" "$step")"$'\n'
    run_wasm "$step"
  done
  native=${native%$'\n'}
fi
wasm=$(cat "$out")
rm -f "$out"
if [ "$bin" = near-timing ]; then
  # Lines: motion recovery algorithm step ms [mean x].
  printf "%-10s %-7s %-26s %10s %10s %7s\n" motion recovery step native_ms wasm_ms ratio
  paste -d' ' <(echo "$native" | awk '{print $1,$2,$4,$5}') <(echo "$wasm" | awk '{print $5}') |
    while read -r m r step n w; do
      printf "%-10s %-7s %-26s %10s %10s %7.2f\n" "$m" "$r" "$step" "$n" "$w" "$(echo "$w / $n" | bc -l)"
    done
  exit 0
fi
printf "%-16s %12s %12s %8s\n" step native_ms wasm_ms ratio
paste <(echo "$native") <(echo "$wasm") | while read -r name n _ _ _ w _ _; do
  printf "%-16s %12s %12s %8.2f\n" "$name" "$n" "$w" "$(echo "$w / $n" | bc -l)"
done
