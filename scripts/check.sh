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

step "clippy (native, all targets)"
cargo clippy --workspace --all-targets --locked -- -D warnings

step "clippy (wasm32: the core has no file system, threads or GPU)"
cargo clippy -p mokey-core --target wasm32-unknown-unknown --locked -- -D warnings

step "tests"
cargo test --workspace --locked

step "doc tests and docs build"
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps --locked --quiet

step "benchmarks compile"
cargo bench --workspace --no-run --locked --quiet
