#!/usr/bin/env bash
# Builds the web app and (with `serve`) serves it on 127.0.0.1.
#
#   scripts/web.sh serve [PORT]   build, then serve dist/ (default port 8080)
#   scripts/web.sh build          build dist/ only (what CI's browser test uses)
#
# Installs what it needs from the registries when missing, pinned:
# the wasm32 target (rust-toolchain.toml) and wasm-bindgen-cli 0.2.130 (it
# must equal the wasm-bindgen in Cargo.lock), into target/tools so nothing
# outside the clone changes. The page opens with a bundled walk playing.
set -euo pipefail
cd "$(dirname "$0")/.."

what=${1:-serve}
port=${2:-8080}
bindgen_version=0.2.130
tools=target/tools
export PATH="$PWD/$tools/bin:$PATH"

rustup toolchain install --profile minimal >/dev/null 2>&1 || true
rustup target add wasm32-unknown-unknown >/dev/null
if ! wasm-bindgen --version 2>/dev/null | grep -q "$bindgen_version"; then
  echo "installing wasm-bindgen-cli $bindgen_version into $tools (a few minutes, once)"
  cargo install --quiet --root "$tools" wasm-bindgen-cli --version "$bindgen_version"
fi

start=$(date +%s)
cargo build --profile web --target wasm32-unknown-unknown -p mokey-app --lib
rm -rf dist
mkdir -p dist/pkg
wasm-bindgen --target web --no-typescript --out-dir dist/pkg \
  target/wasm32-unknown-unknown/web/mokey_app.wasm
cp index.html worker.js dist/
# The bundled examples, fetched by the page (the first one opens playing).
mkdir -p dist/examples
for f in opensim-core/hist_walk1.trc mass-snu/backflip.bvh kineticstoolkit/kinematics_tennis_serve.c3d; do
  cp "tests/fixtures/$f" dist/examples/
done
raw=$(stat -c %s dist/pkg/mokey_app_bg.wasm)
gz=$(gzip -9 -c dist/pkg/mokey_app_bg.wasm | wc -c)
echo "built dist/ in $(($(date +%s) - start)) s: wasm $((raw / 1024)) KiB, $((gz / 1024)) KiB gzipped"

if [ "$what" = serve ]; then
  echo "serving http://127.0.0.1:$port/ (Ctrl-C to stop)"
  exec python3 -m http.server --bind 127.0.0.1 --directory dist "$port"
fi
