#!/usr/bin/env bash
# The worker-pool kill test at full size: the whole set with two uniform sampler workers, an
# `rpo eval` of N one-step pull problems (default 50, budget 10 s each), and one sampler killed
# with SIGKILL once half of the problems have their result. Prints how many problems got a
# result, how many planned, how many failed for want of a worker, and the jobs re-sent.
#
#   scripts/kill_test.sh [N] [OUT_DIR]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
n=${1:-50}
out=${2:-$root/target/kill_test}
mkdir -p "$out"
(cd "$root" && cargo build --release --bins --quiet)
rpo="${CARGO_TARGET_DIR:-$root/target}/release/rpo"
prefix="kill_test_$$"
workers='sampler.workers=["uniform","uniform"]'
export RPO_RUN_DIR="$out/run"
rm -rf "$RPO_RUN_DIR"

stop() { "$root/scripts/launch.sh" stop --set "ipc.service_prefix=$prefix" >/dev/null 2>&1 || true; }
trap stop EXIT
"$root/scripts/launch.sh" --detach --set "ipc.service_prefix=$prefix" --set "$workers"

per_object=$(( (n + 9) / 10 ))
"$rpo" problems --skeleton pull_right --objects 10 --per-object "$per_object" --seed 0 \
  --out "$out/problems.json"
results="$out/results.json"
rm -f "$results"
"$rpo" --set "ipc.service_prefix=$prefix" --set "$workers" eval --problems "$out/problems.json" \
  --limit "$n" --sampler uniform --samplers 2 --budget-s 10 --out "$results" >/dev/null &
eval_pid=$!

count() {
  python3 -c 'import json,sys
try: print(len(json.load(open(sys.argv[1]))["results"]))
except Exception: print(0)' "$results"
}
half=$(( n / 2 ))
deadline=$(( $(date +%s) + 30 * n ))
while [ "$(count)" -lt "$half" ]; do
  if ! kill -0 "$eval_pid" 2>/dev/null; then echo "rpo eval ended early" >&2; exit 1; fi
  if [ "$(date +%s)" -gt "$deadline" ]; then echo "no progress: $(count) results" >&2; exit 1; fi
  sleep 0.5
done
victim=$(cat "$RPO_RUN_DIR/sampler-uniform-0.pid")
kill -KILL "$victim"
echo "killed sampler-uniform-0 (pid $victim) after $(count) of $n problems" >&2
status=0
wait "$eval_pid" || status=$?

python3 - "$results" "$n" "$status" <<'EOF'
import json, sys
doc = json.load(open(sys.argv[1]))
n, status = int(sys.argv[2]), int(sys.argv[3])
rs = doc["results"]
planned = sum(r["planned"] for r in rs)
starved = [r["id"] for r in rs if "no sampler worker" in (r["reason"] or "")
           or "planner:" in (r["reason"] or "")]
resent = sum(r.get("timings", {}).get("resent_jobs", 0) for r in rs)
print(f"| problems | results | planned | failed for want of a worker | jobs re-sent | rpo eval exit |")
print(f"|---:|---:|---:|---:|---:|---:|")
print(f"| {n} | {len(rs)} | {planned} | {len(starved)} | {resent} | {status} |")
sys.exit(0 if len(rs) == n and not starved and status == 0 else 1)
EOF
