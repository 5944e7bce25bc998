#!/usr/bin/env bash
# The same pipeline natively and as wasm32 (WASI, under node) in one run,
# with the ratio per step. Needs node ≥ 20 (its node:wasi module).
set -euo pipefail
cd "$(dirname "$0")/.."
rustup target add wasm32-wasip1 >/dev/null
cargo build --release --quiet -p mokey-benches --bin pipeline-timing
cargo build --release --quiet -p mokey-benches --bin pipeline-timing --target wasm32-wasip1
native=$(target/release/pipeline-timing)
# node 20's experimental WASI can crash on exit; the wasm writes its lines
# to a file, so nothing is lost with the process.
out=$(mktemp)
node --no-warnings -e '
const fs = require("fs"); const { WASI } = require("node:wasi");
const fd = fs.openSync(process.argv[1], "w");
const wasi = new WASI({ version: "preview1", args: [], env: {}, stdout: fd });
const m = new WebAssembly.Module(fs.readFileSync("target/wasm32-wasip1/release/pipeline-timing.wasm"));
const i = new WebAssembly.Instance(m, wasi.getImportObject());
wasi.start(i);
fs.closeSync(fd);' "$out" 2>/dev/null || true
wasm=$(cat "$out")
rm -f "$out"
printf "%-16s %12s %12s %8s\n" step native_ms wasm_ms ratio
paste <(echo "$native") <(echo "$wasm") | while read -r name n _ _ _ w _ _; do
  printf "%-16s %12s %12s %8.2f\n" "$name" "$n" "$w" "$(echo "$w / $n" | bc -l)"
done
