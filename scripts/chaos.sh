#!/usr/bin/env bash
# Chaos test of the supervised process set: one `rpo eval` of pull-then-grasp problems (heuristic
# sampler, 10 s budget: a problem plans and executes in one to ten seconds, so the eval outlasts
# the rounds) while a random core process or worker of its set is SIGKILLed every few seconds,
# ROUNDS kills in all. A process is not picked again once it was killed CHAOS_MAX_PER_MIN times
# within 60 s (the supervisor stops the run at 5 deaths within 60 s: a crash loop is not what this
# tests). Checks that all ROUNDS kills happened during the eval, that every problem got exactly
# one result (none lost, none twice), that each death was noticed within 1 s (the supervisor's
# "noticed at" line against the kill's time) and the process restarted, and that the set
# relaunches after a crash of `rpo eval` itself with no manual cleanup.
#
#   scripts/chaos.sh [ROUNDS] [OUT_DIR]      (default 20 rounds, target/chaos)
#
# Env: RPO_BIN_DIR (default target/release, else target/debug), CHAOS_PERIOD_S (default 5),
# CHAOS_MAX_PER_MIN (default 3), CHAOS_RELAUNCHES (crash-and-relaunch checks, default 3).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
rounds=${1:-20}
out=${2:-$root/target/chaos}
period=${CHAOS_PERIOD_S:-5}
max_per_min=${CHAOS_MAX_PER_MIN:-3}
relaunches=${CHAOS_RELAUNCHES:-3}
case "$rounds" in ''|*[!0-9]*|0) echo "error: ROUNDS must be a whole number >= 1, got '$rounds'" >&2; exit 2 ;; esac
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

# About one problem per 2 s of the kill phase, and ten more; construction drops about a third.
n_problems=$(( rounds * period / 2 + 10 ))
per_object=$(( (n_problems + 7) / 8 ))
"$rpo" problems --skeleton pg --objects 8 --per-object "$per_object" --seed 7 \
  --out "$problems" >"$out/problems.out" 2>&1 || { cat "$out/problems.out" >&2; exit 1; }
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
# Kills of `name` within the last 60 s.
recent_kills() {
  awk -v n="$1" -v now="$(date +%s.%N)" '$2 == n && $4 > now - 60 { c++ } END { print c + 0 }' "$kills"
}
r=0
while [ "$r" -lt "$rounds" ]; do
  kill -0 "$eval_pid" 2>/dev/null || break
  name=${victims[$((RANDOM % ${#victims[@]}))]}
  # The victim: a process of this set running that binary (its command line names the prefix);
  # none while it is being restarted.
  pid=$(pgrep -f -- "/$name .*ipc.service_prefix=$prefix" | head -1 || true)
  if [ -z "$pid" ] || [ "$(recent_kills "$name")" -ge "$max_per_min" ]; then
    sleep 0.2
    continue
  fi
  t=$(date +%s.%N)
  if kill -KILL "$pid" 2>/dev/null; then
    r=$((r + 1))
    echo "$r $name $pid $t" >> "$kills"
    sleep "$period"
  fi
done
status=0
wait "$eval_pid" || status=$?
trap - EXIT

verdict=0
python3 - "$results" "$total" "$status" "$kills" "$out/eval.err" "$rounds" <<'PY' || verdict=$?
import json, sys, re
results, total, status, kills, err = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4], sys.argv[5]
rounds = int(sys.argv[6])
rs = json.load(open(results))["results"]
text = open(err).read()
ids = [r["id"] for r in rs]
counts = {i: ids.count(i) for i in set(ids)}
once = sum(1 for c in counts.values() if c == 1)
dups = sum(c - 1 for c in counts.values() if c > 1)
lost = total - len(counts)
noticed = [(m.group(1), float(m.group(2))) for m in
           re.finditer(r"supervisor: (\S+) died \(.*?\), noticed at unix time ([0-9.]+)", text)]
restarted = len(re.findall(r"supervisor: \S+ restarted \(pid", text))
lat = []
core_kills = 0
kills_n = 0
for line in open(kills):
    kills_n += 1
    r, name, pid, t = line.split()
    t = float(t)
    if name in ("planner", "simulator", "camera"):
        core_kills += 1
    after = [n for (who, n) in noticed if who.startswith(name) and n >= t - 0.01]
    if after:
        lat.append((name, min(after) - t))
retried = text.count("running it once more")
failed_interrupted = sum(1 for r in rs if "interrupted" in (r["reason"] or ""))
print("| rounds (kills) | core kills | problems | exactly one result | lost | duplicated | noticed | restarted | retried | failed after retry | max detection s | rpo eval exit |")
print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
mx = max((l for _, l in lat), default=float("nan"))
print(f"| {kills_n}/{rounds} | {core_kills} | {total} | {once} | {lost} | {dups} | {len(lat)}/{kills_n} | "
      f"{min(restarted, kills_n)}/{kills_n} | {retried} | {failed_interrupted} | {mx:.3f} | {status} |")
for name, l in lat:
    print(f"  {name}: noticed after {l:.3f} s")
ok = (kills_n == rounds and once == total and lost == 0 and dups == 0 and status == 0
      and len(lat) == kills_n and all(l <= 1.0 for _, l in lat) and restarted >= kills_n)
if kills_n < rounds:
    print(f"rpo eval ended after {kills_n} of {rounds} rounds", file=sys.stderr)
sys.exit(0 if ok else 1)
PY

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
