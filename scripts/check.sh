#!/usr/bin/env bash
# Exactly what CI runs (after .ci/run has installed the toolchain): formatting,
# clippy with warnings as errors natively and for wasm32 (the core must build
# for the browser), and every test. Run it before you commit.
set -euo pipefail
cd "$(dirname "$0")/.."

step() { printf '\n== %s\n' "$*"; }

# The channel, components and wasm32 target of rust-toolchain.toml, installed
# if missing (some machines set RUSTUP_AUTO_INSTALL=0, so cargo will not).
if command -v rustup >/dev/null 2>&1; then
  rustup toolchain install >/dev/null
fi

step "cargo fmt --check"
cargo fmt --all -- --check

step "layout: no import circle in the core, no file over the limit"
python3 scripts/check-layout.py

step "clippy (native, all targets)"
cargo clippy --workspace --all-targets --locked -- -D warnings

step "clippy (wasm32: the core has no file system, threads or GPU)"
cargo clippy -p mokey-core --target wasm32-unknown-unknown --locked -- -D warnings

step "clippy (wasm32: the web app)"
cargo clippy -p mokey-app --lib --target wasm32-unknown-unknown --locked -- -D warnings

step "the core builds without the app"
cargo tree -p mokey-core -e normal --prefix none | grep -Eq '^(eframe|egui|wgpu) ' \
  && { echo "mokey-core depends on the app's crates"; exit 1; } || true

step "tests"
cargo test --workspace --locked

step "doc tests and docs build"
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps --locked --quiet

step "experiments (reduced grid; the README's table must match it)"
bash scripts/experiments.sh --quick

step "glTF exports: the Khronos validator and three.js's playback (npm, pinned)"
bash scripts/gltf-check.sh

# In the test profile, beside the tests' own build: this shows the benches
# link without a second, release build of every dependency (which once ran a
# fresh CI machine out of disk). scripts/bench*.sh run them optimised.
step "benchmarks compile"
cargo build --workspace --benches --locked --quiet

# The real browser test: the served release build of the web app in
# Debian's chromium (installed if missing). MOKEY_SKIP_BROWSER=1 skips it on
# a machine without apt; CI always runs it.
if [ "${MOKEY_SKIP_BROWSER:-0}" != 1 ]; then
  step "browser test (web build, chromium, playwright-core)"
  bash scripts/browser-test.sh
fi
