#!/usr/bin/env bash
# Runs every fuzz target of rpo-fuzz for many cases (default 1 000 000 each, release build) and
# prints one table: cases, cases/s, panics, broken properties, aborts (a process killed by a
# signal: an allocation refused by the fuzz allocator, a stack overflow) and the first finding.
# Each target runs in its own processes, split into FUZZ_JOBS shards of consecutive cases, so
# an abort costs only its shard. Exit 1 if anything was found.
#
#   scripts/fuzz.sh                          # all targets, 1 000 000 cases each, seed 0
#   FUZZ_CASES=20000 scripts/fuzz.sh         # a quick pass
#   FUZZ_TARGETS="npz ply" FUZZ_JOBS=2 scripts/fuzz.sh
#   target/release/rpo-fuzz --target npz --seed 0 --case 1234   # replay a finding
set -euo pipefail
cd "$(dirname "$0")/.."

cases=${FUZZ_CASES:-1000000}
seed=${FUZZ_SEED:-0}
jobs=${FUZZ_JOBS:-1}
case $cases in '' | *[!0-9]*) echo "fuzz.sh: FUZZ_CASES must be a whole number, got '$cases'" >&2; exit 2 ;; esac
case $jobs in '' | 0 | *[!0-9]*) echo "fuzz.sh: FUZZ_JOBS must be a positive whole number, got '$jobs'" >&2; exit 2 ;; esac
case $seed in '' | *[!0-9]*) echo "fuzz.sh: FUZZ_SEED must be a whole number, got '$seed'" >&2; exit 2 ;; esac

cargo build --release -q -p rpo-fuzz
bin=target/release/rpo-fuzz
targets=${FUZZ_TARGETS:-$("$bin" --list | awk '{print $1}')}

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

echo "fuzz: $cases cases per target, seed $seed, $jobs shard(s) per target"
echo
echo "| target | cases | cases/s | panics | broken properties | aborts | first finding |"
echo "|---|---:|---:|---:|---:|---:|---|"
found=0
for t in $targets; do
  per=$(( (cases + jobs - 1) / jobs ))
  start=$(date +%s.%N)
  pids=()
  for (( k = 0; k < jobs; k++ )); do
    first=$(( k * per ))
    n=$(( cases - first < per ? cases - first : per ))
    (( n > 0 )) || continue
    "$bin" --target "$t" --cases "$n" --seed "$seed" --first-case "$first" \
      >"$work/$t.$k.out" 2>"$work/$t.$k.err" &
    pids+=("$!:$k")
  done
  aborts=0
  for entry in "${pids[@]}"; do
    pid=${entry%%:*}
    k=${entry##*:}
    status=0
    wait "$pid" || status=$?
    # 0: clean, 1: findings (in the table), 2: usage; above 128: killed by a signal.
    if (( status > 128 )); then
      aborts=$(( aborts + 1 ))
      echo "abort in shard $k (cases from $(( k * per ))): $(grep -m1 . "$work/$t.$k.err" || echo "signal $(( status - 128 ))")" \
        >>"$work/$t.aborts"
    elif (( status == 2 )); then
      cat "$work/$t.$k.err" >&2
      exit 2
    fi
  done
  end=$(date +%s.%N)
  # Sum the shards' rows: | name | cases | rate | panics | broken | first finding |
  row=$(cat "$work/$t".*.out 2>/dev/null | awk -F'|' -v t="$t" '
    $2 ~ " "t" " { c += $3; p += $5; b += $6; f = $7; if (first == "" && f !~ /^ *- *$/) first = f }
    END { gsub(/^ +| +$/, "", first); printf "%d|%d|%d|%s", c, p, b, (first == "" ? "-" : first) }')
  IFS='|' read -r done_cases panics broken first <<<"$row"
  if (( aborts > 0 )) && [[ $first == "-" ]]; then
    first=$(head -1 "$work/$t.aborts")
  fi
  rate=$(awk -v n="$done_cases" -v a="$start" -v b="$end" 'BEGIN { printf "%.0f", n / (b - a) }')
  echo "| $t | $done_cases | $rate | $panics | $broken | $aborts | $first |"
  if (( panics + broken + aborts > 0 )); then
    found=1
  fi
done
echo
if (( found )); then
  echo "fuzz: findings above; replay one with $bin --target NAME --seed $seed --case N"
  exit 1
fi
echo "fuzz: no panic, no abort, no broken property"
