#!/usr/bin/env bash
# Starts the pipeline's process set, waits until each process is ready, prints where the logs
# are, and stops everything on Ctrl-C (or later with `scripts/launch.sh stop`).
#
#   scripts/launch.sh [--detach] [--config FILE] [--set key=value ...]   start (foreground by default)
#   scripts/launch.sh stop [--config FILE] [--set key=value ...]         stop a detached set
#
# Processes: simulator, camera, planner, `registration.workers` registration workers and one
# sampler per entry of `sampler.workers` (e.g. --set 'sampler.workers=["uniform","heuristic"]');
# $RPO_PROCESSES (e.g. "simulator camera") starts only those binaries instead. More samplers can
# join a running set: scripts/add_sampler.sh KIND [N]. Binaries: $RPO_BIN_DIR (default:
# target/release, built if missing). Logs and pids: a private (0700) folder, $RPO_RUN_DIR (default
# rpo-run-<uid>-<prefix>-<hash> under $XDG_RUNTIME_DIR or /tmp; a folder is used only if this
# script made it), removed again on a clean stop. The set
# is supervised (detached too): a process that dies is restarted after a back-off, and one that
# dies 5 times within 60 s stops the set. Stale iceoryx2 resources are removed before every start.
set -euo pipefail

root=$(cd "$(dirname "$0")/.." && pwd)
# shellcheck source=lib/procs.sh
. "$root/scripts/lib/procs.sh"
bin_dir=${RPO_BIN_DIR:-${CARGO_TARGET_DIR:-$root/target}/release}
processes=${RPO_PROCESSES:-}
ready_timeout_s=${RPO_READY_TIMEOUT_S:-60}

action=start
detach=0
args=()
while [ $# -gt 0 ]; do
  case "$1" in
    stop) action=stop ;;
    --detach) detach=1 ;;
    -h|--help) sed -n '2,16p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) args+=("$1") ;;
  esac
  shift
done

need_build=0
for p in simulator camera planner registration sampler rpo; do [ -x "$bin_dir/$p" ] || need_build=1; done
if [ "$need_build" = 1 ]; then
  if [ -n "${RPO_BIN_DIR:-}" ]; then echo "error: binaries missing in $bin_dir" >&2; exit 1; fi
  echo "building release binaries (first run only) ..." >&2
  (cd "$root" && cargo build --release --bins --quiet)
fi

status=$("$bin_dir/rpo" "${args[@]+"${args[@]}"}" status) || exit 2
# One "name binary [args...]" line per process to start.
if [ -n "$processes" ]; then
  plan=$(for p in $processes; do echo "$p $p"; done)
else
  plan=$("$bin_dir/rpo" "${args[@]+"${args[@]}"}" status --launch-plan) || exit 2
fi
names=$(printf '%s\n' "$plan" | awk '{print $1}')
prefix=$(printf '%s' "$status" | sed -n 's/.*"prefix":"\([^"]*\)".*/\1/p')
run_dir=$(run_dir_for "$prefix") || exit 1
poll_s=0.2
crash_window_s=60
crash_loop=5

# Stops the supervisor (so it restarts nothing), then every process whose pid file still names
# it, TERM then KILL; on a clean stop (every process was still running) removes what it made in
# the run folder and the folder, else keeps it for its logs.
stop_all() {
  local pids=() clean=1 pid f
  if pid=$(owned_pid "$run_dir/supervisor.pid"); then
    kill -TERM "$pid" 2>/dev/null || true
    for _ in $(seq 1 50); do owned_pid "$run_dir/supervisor.pid" >/dev/null || break; sleep 0.1; done
  fi
  rm -f "$run_dir/supervisor.pid"
  for f in "$run_dir"/*.pid; do
    [ -e "$f" ] || continue
    if pid=$(owned_pid "$f"); then kill -TERM "$pid" 2>/dev/null || true; pids+=("$f")
    else clean=0; fi
  done
  for _ in $(seq 1 50); do
    local left=0
    for f in "${pids[@]+"${pids[@]}"}"; do owned_pid "$f" >/dev/null && left=1; done
    [ "$left" = 0 ] && break
    sleep 0.1
  done
  for f in "${pids[@]+"${pids[@]}"}"; do
    if pid=$(owned_pid "$f"); then echo "process $pid did not stop on SIGTERM; killing it" >&2; kill -KILL "$pid" 2>/dev/null || true; fi
  done
  rm -f "$run_dir"/*.pid
  "$bin_dir/rpo" "${args[@]+"${args[@]}"}" cleanup >/dev/null || true
  if [ "$clean" = 1 ] && ! grep -qs ' died' "$run_dir/supervisor.log"; then
    remove_run_dir "$run_dir" || echo "kept $run_dir: it holds files the scripts did not make" >&2
  else
    echo "logs kept in $run_dir" >&2
  fi
  echo "stopped (prefix $prefix)" >&2
}

if [ "$action" = stop ]; then stop_all; exit 0; fi

for f in "$run_dir"/*.pid; do
  [ -e "$f" ] || continue
  if pid=$(owned_pid "$f"); then
    echo "error: a process set is already running under prefix '$prefix' (pid $pid, see $run_dir); stop it with: scripts/launch.sh stop" >&2
    exit 1
  fi
  rm -f "$f"
done
"$bin_dir/rpo" "${args[@]+"${args[@]}"}" cleanup >/dev/null

# Starts process $1 (binary $2, extra words $3) and waits for its ready line; fails if it exits
# first or stays silent.
start_proc() {
  local p=$1 binary=$2 extra=$3 log pid deadline n0
  log="$run_dir/$p.log"
  touch "$log"
  n0=$(wc -l < "$log")
  # shellcheck disable=SC2086 # the plan's extra arguments are words
  "$bin_dir/$binary" $extra "${args[@]+"${args[@]}"}" >>"$log" 2>&1 &
  pid=$!
  write_pid_file "$run_dir/$p.pid" "$pid" "$binary"
  deadline=$((SECONDS + ready_timeout_s))
  until tail -n +"$((n0 + 1))" "$log" | grep -qx ready; do
    if ! kill -0 "$pid" 2>/dev/null || [ $SECONDS -ge $deadline ]; then
      echo "error: $p did not become ready; last lines of $log:" >&2
      tail -n 5 "$log" >&2
      return 1
    fi
    sleep 0.05
  done
  echo "$p ready (pid $pid, log $log)" >&2
}

# A sleep that a trapped signal cuts short (bash runs a trap only between commands; `wait`
# returns as soon as one arrives).
nap() {
  sleep "$1" &
  local s=$!
  wait "$s" 2>/dev/null || kill "$s" 2>/dev/null || true
}

# Watches every process of the plan every $poll_s: one that died (its pid file no longer names a
# live process) is restarted after a back-off (0.25 s, doubling); $crash_loop deaths of one
# process within $crash_window_s stop the set. Once $stopping is set (the detached supervisor's
# SIGTERM from `stop`) it starts nothing more and returns; a restart under way still writes its
# pid file first, so `stop` finds and stops that process too.
stopping=0
supervise() {
  declare -A deaths=()
  while true; do
    while read -r p binary extra; do
      [ -n "$p" ] || continue
      [ "$stopping" = 1 ] && return 0
      owned_pid "$run_dir/$p.pid" >/dev/null && continue
      local now recent=() t
      now=$(date +%s)
      echo "supervisor: $p died, noticed at unix time $(date +%s.%N)" >&2
      for t in ${deaths[$p]:-}; do [ $((now - t)) -le $crash_window_s ] && recent+=("$t"); done
      recent+=("$now")
      deaths[$p]="${recent[*]}"
      if [ "${#recent[@]}" -ge "$crash_loop" ]; then
        echo "error: $p is in a crash loop: it died ${#recent[@]} times within $crash_window_s s; see $run_dir/$p.log" >&2
        rm -f "$run_dir/supervisor.pid"
        stop_all
        exit 1
      fi
      nap "$(awk -v n="${#recent[@]}" 'BEGIN { d = 0.25 * 2 ^ (n - 1); print (d > 8 ? 8 : d) }')"
      [ "$stopping" = 1 ] && return 0
      printf '=== restart %s ===\n' "$(date +%s.%N)" >> "$run_dir/$p.log"
      start_proc "$p" "$binary" "$extra" || true
    done <<< "$plan"
    nap "$poll_s"
  done
}

on_exit() { stop_all; }
trap 'on_exit; exit 130' INT TERM

while read -r p binary extra; do
  [ -n "$p" ] || continue
  : > "$run_dir/$p.log"
  if ! start_proc "$p" "$binary" "$extra"; then stop_all; exit 1; fi
done <<< "$plan"

echo "process set running under prefix '$prefix'; logs in $run_dir" >&2
if [ "$detach" = 1 ]; then
  ( trap - INT; trap 'stopping=1' TERM; trap '' HUP; supervise ) >>"$run_dir/supervisor.log" 2>&1 < /dev/null &
  write_pid_file "$run_dir/supervisor.pid" "$!"
  hint="stop it with: $(printf '%q' "$0") stop"
  for a in "${args[@]+"${args[@]}"}"; do hint+=" $(printf '%q' "$a")"; done
  echo "$hint" >&2
  exit 0
fi
echo "press Ctrl-C to stop" >&2
supervise
