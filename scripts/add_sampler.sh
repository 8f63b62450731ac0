#!/usr/bin/env bash
# Attaches more sampler workers to a running process set (started with scripts/launch.sh); the
# planner discovers them from their hellos and sends them work at once.
#
#   scripts/add_sampler.sh KIND [N] [--config FILE] [--set key=value ...]
#
# KIND: a sampler kind (`sampler --help` lists them). N: how many (default 1). They run detached, with their logs and
# pids next to the set's (its private run folder, see scripts/launch.sh); `scripts/launch.sh stop`
# stops them with the rest. Binaries: $RPO_BIN_DIR (default target/release).
set -euo pipefail

root=$(cd "$(dirname "$0")/.." && pwd)
# shellcheck source=lib/procs.sh
. "$root/scripts/lib/procs.sh"
bin_dir=${RPO_BIN_DIR:-${CARGO_TARGET_DIR:-$root/target}/release}
ready_timeout_s=${RPO_READY_TIMEOUT_S:-60}

if [ $# -lt 1 ] || [ "$1" = -h ] || [ "$1" = --help ]; then
  sed -n '2,9p' "$0" | sed 's/^# \{0,1\}//'
  [ $# -ge 1 ] && exit 0 || exit 2
fi
kind=$1; shift
count=1
if [ $# -gt 0 ] && [[ "$1" =~ ^[0-9]+$ ]]; then count=$1; shift; fi
if [ "$count" -lt 1 ]; then echo "error: N must be at least 1" >&2; exit 2; fi
args=("$@")

for b in sampler rpo; do
  [ -x "$bin_dir/$b" ] || { echo "error: $bin_dir/$b missing (cargo build --release --bins)" >&2; exit 1; }
done
# The sampler binary knows the kinds: an unknown one is refused here, before anything starts.
if ! why=$("$bin_dir/sampler" --kind "$kind" --version 2>&1 >/dev/null); then
  echo "error: unknown sampler kind '$kind' ($(printf '%s' "$why" | sed -n 's/.*possible values: \([^]]*\)\].*/\1/p'))" >&2
  exit 2
fi
status=$("$bin_dir/rpo" "${args[@]+"${args[@]}"}" status) || exit 2
prefix=$(printf '%s' "$status" | sed -n 's/.*"prefix":"\([^"]*\)".*/\1/p')
planners=$(printf '%s' "$status" | sed -n 's/.*"planner":\([0-9]*\).*/\1/p')
if [ "${planners:-0}" = 0 ]; then
  echo "error: no planner is running under prefix '$prefix'; start the set first: scripts/launch.sh --detach" >&2
  exit 1
fi
run_dir=$(run_dir_for "$prefix") || exit 1

for _ in $(seq 1 "$count"); do
  i=0
  while [ -e "$run_dir/sampler-$kind-added-$i.pid" ]; do i=$((i + 1)); done
  name="sampler-$kind-added-$i"
  log="$run_dir/$name.log"
  : > "$log"
  nohup "$bin_dir/sampler" --kind "$kind" "${args[@]+"${args[@]}"}" >"$log" 2>&1 &
  pid=$!
  write_pid_file "$run_dir/$name.pid" "$pid" sampler
  deadline=$((SECONDS + ready_timeout_s))
  until grep -qx ready "$log"; do
    if ! kill -0 "$pid" 2>/dev/null || [ $SECONDS -ge $deadline ]; then
      echo "error: $name did not become ready; last lines of $log:" >&2
      tail -n 5 "$log" >&2
      kill -TERM "$pid" 2>/dev/null || true
      rm -f "$run_dir/$name.pid"
      exit 1
    fi
    sleep 0.05
  done
  echo "$name ready (pid $pid, log $log)" >&2
done
