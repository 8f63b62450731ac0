#!/usr/bin/env bash
# Robot and skill stack timings with success rates: FK, Jacobian, IK (random and near seeds,
# 10 000 reachable targets), collision check, a pull's feasibility check and its physics
# execution. Prints a table and writes JSON.
#
#   scripts/bench_robot.sh [OUT.json] [extra args for `rpo bench robot`, e.g. --targets 2000]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
out=${1:-$root/target/bench/robot.json}
[ $# -gt 0 ] && shift
mkdir -p "$(dirname "$out")"
(cd "$root" && cargo build --release --bin rpo --quiet)
"${CARGO_TARGET_DIR:-$root/target}/release/rpo" bench robot --out "$out" "$@"
