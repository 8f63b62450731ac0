#!/usr/bin/env bash
# Runs the whole test suite: builds every binary (integration tests launch them as real
# processes), then runs unit and integration tests with cargo-nextest (cargo test if absent).
set -euo pipefail
cd "$(dirname "$0")/.."
# --tests too: the same feature set as the test build, so nextest reuses these artifacts.
cargo build --workspace --bins --tests
if cargo nextest --version >/dev/null 2>&1; then
  cargo nextest run --workspace --no-fail-fast "$@"
else
  cargo test --workspace --no-fail-fast "$@"
fi
