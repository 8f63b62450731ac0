#!/usr/bin/env bash
# Latency benchmarks, all in one run:
# 1. One-way PointCloud hop latency between two real processes for 100 ... 65 536 points:
#    iceoryx2 with event wake-up, iceoryx2 busy-polling, and a Unix-socket copying baseline
#    (p50/p90/p99/p99.9/max and baseline/iceoryx2 ratios; JSON in OUT_DIR/latency.json).
# 2. Candidate throughput of 1 and 2 sampler workers kept busy through the worker pool.
# 3. Every hop of real planning tasks (camera -> planner, planner -> sampler -> planner,
#    planner -> registration -> planner, planner -> simulator -> planner) and the breakdown of
#    the tasks' wall time into transport vs compute per stage, from `rpo eval` (heuristic
#    sampler, budget 10 s each) on generated PG, GP and PGP problems for $RPO_BENCH_OBJECTS
#    objects (default 4, so 12 problems).
#
#   scripts/bench_latency.sh [OUT_DIR] [extra args for `rpo bench latency`, e.g. --messages 20000]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
out=${1:-$root/target/bench}
[ $# -gt 0 ] && shift
mkdir -p "$out"
(cd "$root" && cargo build --release --bins --quiet)
rpo="${CARGO_TARGET_DIR:-$root/target}/release/rpo"
prefix="bench_latency_$$"
echo "== transport: one PointCloud hop ==" >&2
"$rpo" bench latency --out "$out/latency.json" "$@"
echo >&2
echo "== candidate throughput through the worker pool ==" >&2
"$rpo" --set "ipc.service_prefix=$prefix" bench samplers --kind heuristic --skill pull_right --workers 1,2 --seconds 5
echo >&2
echo "== hops of real planning tasks ==" >&2
n=${RPO_BENCH_OBJECTS:-4}
"$rpo" problems --skeleton pg --skeleton gp --skeleton pgp --objects "$n" --per-object 1 \
  --seed 0 --out "$out/task_problems.json"
# CPU time the host took from this machine (steal) inflates every wake-up; report it beside the
# figures it distorts.
steal() { awk '/^cpu /{s=0; for(i=2;i<=NF;i++) s+=$i; print $9, s}' /proc/stat 2>/dev/null; }
before=$(steal)
"$rpo" --set "ipc.service_prefix=$prefix" eval --problems "$out/task_problems.json" \
  --sampler heuristic --budget-s 10 --out "$out/task_results.json" >/dev/null
after=$(steal)
"$rpo" bench task --results "$out/task_results.json"
if [ -n "$before" ] && [ -n "$after" ]; then
  echo "$before $after" | awk '{ d = $4 - $2; if (d > 0) printf "\nhost steal during the tasks: %.1f %% of CPU time\n", 100 * ($3 - $1) / d }'
fi
