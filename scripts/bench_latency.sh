#!/usr/bin/env bash
# One-way PointCloud hop latency between two real processes for 100 ... 65 536 points:
# iceoryx2 with event wake-up, iceoryx2 busy-polling, and a Unix-socket copying baseline, all in
# one run. Prints a table (p50/p90/p99/p99.9/max and baseline/iceoryx2 ratios) and writes JSON.
#
#   scripts/bench_latency.sh [OUT.json] [extra args for `rpo bench latency`, e.g. --messages 20000]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
out=${1:-$root/target/bench/latency.json}
[ $# -gt 0 ] && shift
mkdir -p "$(dirname "$out")"
(cd "$root" && cargo build --release --bin rpo --quiet)
"$root/target/release/rpo" bench latency --out "$out" "$@"
