#!/usr/bin/env bash
# Chaos test of the supervised process set: an `rpo eval` of one-step pull problems while a
# random core process or worker of its set is SIGKILLed every few seconds. Checks that every
# problem got exactly one result (none lost, none twice), that each dead core process was
# noticed within 1 s (the supervisor's "noticed at" line against the kill's time), and that the
# set relaunches after a crash of `rpo eval` itself with no manual cleanup.
#
#   scripts/chaos.sh [ROUNDS] [OUT_DIR]      (default 20 rounds, target/chaos)
#
# Env: RPO_BIN_DIR (default target/release, else target/debug), CHAOS_PERIOD_S (default 3),
# CHAOS_RELAUNCHES (crash-and-relaunch checks, default 3).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
rounds=${1:-20}
out=${2:-$root/target/chaos}
period=${CHAOS_PERIOD_S:-3}
relaunches=${CHAOS_RELAUNCHES:-3}
bin_dir=${RPO_BIN_DIR:-}
if [ -z "$bin_dir" ]; then
  bin_dir=${CARGO_TARGET_DIR:-$root/target}/release
  [ -x "$bin_dir/rpo" ] || bin_dir=${CARGO_TARGET_DIR:-$root/target}/debug
fi
rpo="$bin_dir/rpo"
for b in rpo simulator camera planner registration sampler; do
  [ -x "$bin_dir/$b" ] || { echo "error: $bin_dir/$b missing (cargo build --release --bins)" >&2; exit 1; }
done
mkdir -p "$out"
prefix="chaos_$$"
set_prefix="ipc.service_prefix=$prefix"
problems="$out/problems.json"
results="$out/results.json"
kills="$out/kills.txt"
: > "$kills"
rm -f "$results"

n_problems=$(( rounds * period / 2 + 10 ))
per_object=$(( (n_problems + 3) / 4 ))
"$rpo" problems --skeleton pull_right --objects 4 --per-object "$per_object" --seed 7 \
  --out "$problems" 2>/dev/null
total=$(python3 -c 'import json,sys; print(len(json.load(open(sys.argv[1]))["problems"]))' "$problems")

"$rpo" --set "$set_prefix" --set physics.settle_s=0.3 eval --problems "$problems" \
  --sampler heuristic --samplers 2 --budget-s 10 --out "$results" \
  >"$out/eval.out" 2>"$out/eval.err" &
eval_pid=$!
cleanup() { kill -TERM "$eval_pid" 2>/dev/null || true; }
trap cleanup EXIT

# Wait until the set is up (the first result).
count() {
  python3 -c 'import json,sys
try: print(len(json.load(open(sys.argv[1]))["results"]))
except Exception: print(0)' "$results"
}
until [ "$(count)" -ge 1 ]; do
  kill -0 "$eval_pid" 2>/dev/null || { echo "rpo eval ended early:" >&2; tail -5 "$out/eval.err" >&2; exit 1; }
  sleep 0.2
done

victims=(planner simulator camera registration sampler)
for r in $(seq 1 "$rounds"); do
  kill -0 "$eval_pid" 2>/dev/null || break
  name=${victims[$((RANDOM % ${#victims[@]}))]}
  # The victim: a process of this set running that binary (its command line names the prefix).
  pid=$(pgrep -f -- "/$name .*ipc.service_prefix=$prefix" | head -1 || true)
  if [ -n "$pid" ]; then
    t=$(date +%s.%N)
    kill -KILL "$pid" 2>/dev/null && echo "$r $name $pid $t" >> "$kills"
  fi
  sleep "$period"
done
status=0
wait "$eval_pid" || status=$?
trap - EXIT

python3 - "$results" "$total" "$status" "$kills" "$out/eval.err" <<'PY'
import json, sys, re
results, total, status, kills, err = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4], sys.argv[5]
rs = json.load(open(results))["results"]
ids = [r["id"] for r in rs]
dups = len(ids) - len(set(ids))
noticed = [(m.group(1), float(m.group(2))) for m in
           re.finditer(r"supervisor: (\S+) died \([^)]*\), noticed at unix time ([0-9.]+)", open(err).read())]
lat = []
core_kills = 0
for line in open(kills):
    r, name, pid, t = line.split()
    t = float(t)
    if name in ("planner", "simulator", "camera"):
        core_kills += 1
    after = [n for (who, n) in noticed if who.startswith(name) and n >= t - 0.01]
    if after:
        lat.append((name, min(after) - t))
kills_n = sum(1 for _ in open(kills))
lost = total - len(set(ids))
retried = open(err).read().count("running it once more")
failed_interrupted = sum(1 for r in rs if "interrupted twice" in (r["reason"] or ""))
print("| rounds (kills) | core kills | problems | results | lost | duplicates | retried | failed after retry | max detection s | rpo eval exit |")
print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
mx = max((l for _, l in lat), default=float("nan"))
print(f"| {kills_n} | {core_kills} | {total} | {len(rs)} | {lost} | {dups} | {retried} | {failed_interrupted} | {mx:.3f} | {status} |")
for name, l in lat:
    print(f"  {name}: noticed after {l:.3f} s")
ok = lost == 0 and dups == 0 and status == 0 and len(lat) == kills_n and all(l <= 1.0 for _, l in lat)
sys.exit(0 if ok else 1)
PY
verdict=$?

# Relaunch after a crash of rpo eval itself (SIGKILL: nothing of it runs its cleanup).
relaunched=0
for i in $(seq 1 "$relaunches"); do
  rm -f "$out/crash.json"
  "$rpo" --set "$set_prefix" --set physics.settle_s=0.3 eval --problems "$problems" --limit 2 \
    --sampler heuristic --budget-s 10 --out "$out/crash.json" >/dev/null 2>&1 &
  p=$!
  sleep 4
  kill -KILL "$p" 2>/dev/null || true
  wait "$p" 2>/dev/null || true
  # Its children got SIGTERM when it died; let them finish exiting.
  sleep 2
  if "$rpo" --set "$set_prefix" --set physics.settle_s=0.3 eval --problems "$problems" --limit 1 \
      --sampler heuristic --budget-s 10 --out "$out/relaunch.json" >/dev/null 2>"$out/relaunch.err"; then
    relaunched=$((relaunched + 1))
  else
    tail -3 "$out/relaunch.err" >&2
  fi
done
echo "relaunch after a crash of rpo eval: $relaunched/$relaunches"
"$rpo" --set "$set_prefix" cleanup >/dev/null 2>&1 || true
[ "$verdict" = 0 ] && [ "$relaunched" = "$relaunches" ]
