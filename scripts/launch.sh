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
# target/release, built if missing). Logs and pids: $RPO_RUN_DIR (default /tmp/rpo-run-<prefix>).
# Stale iceoryx2 resources of dead processes are removed before every start.
set -euo pipefail

root=$(cd "$(dirname "$0")/.." && pwd)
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
    -h|--help) sed -n '2,14p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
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
run_dir=${RPO_RUN_DIR:-/tmp/rpo-run-${prefix//\//_}}
mkdir -p "$run_dir"

alive() { kill -0 "$1" 2>/dev/null; }

stop_all() {
  local pids=()
  for f in "$run_dir"/*.pid; do
    [ -e "$f" ] || continue
    pid=$(cat "$f")
    if alive "$pid"; then kill -TERM "$pid" 2>/dev/null || true; pids+=("$pid"); fi
  done
  for _ in $(seq 1 50); do
    local left=0
    for pid in "${pids[@]+"${pids[@]}"}"; do alive "$pid" && left=1; done
    [ "$left" = 0 ] && break
    sleep 0.1
  done
  for pid in "${pids[@]+"${pids[@]}"}"; do
    if alive "$pid"; then echo "process $pid did not stop on SIGTERM; killing it" >&2; kill -KILL "$pid" 2>/dev/null || true; fi
  done
  rm -f "$run_dir"/*.pid
  "$bin_dir/rpo" "${args[@]+"${args[@]}"}" cleanup >/dev/null || true
  echo "stopped (prefix $prefix)" >&2
}

if [ "$action" = stop ]; then stop_all; exit 0; fi

for f in "$run_dir"/*.pid; do
  [ -e "$f" ] || continue
  if alive "$(cat "$f")"; then
    echo "error: a process set is already running under prefix '$prefix' (pid $(cat "$f"), see $run_dir); stop it with: scripts/launch.sh stop" >&2
    exit 1
  fi
  rm -f "$f"
done
"$bin_dir/rpo" "${args[@]+"${args[@]}"}" cleanup >/dev/null

started=()
on_exit() { if [ ${#started[@]} -gt 0 ]; then stop_all; fi; }
trap 'on_exit; exit 130' INT TERM

while read -r p binary extra; do
  [ -n "$p" ] || continue
  log="$run_dir/$p.log"
  : > "$log"
  # shellcheck disable=SC2086 # the plan's extra arguments are words
  "$bin_dir/$binary" $extra "${args[@]+"${args[@]}"}" >"$log" 2>&1 &
  pid=$!
  echo "$pid" > "$run_dir/$p.pid"
  started+=("$p")
  deadline=$((SECONDS + ready_timeout_s))
  until grep -qx ready "$log"; do
    if ! alive "$pid" || [ $SECONDS -ge $deadline ]; then
      echo "error: $p did not become ready; last lines of $log:" >&2
      tail -n 5 "$log" >&2
      stop_all
      exit 1
    fi
    sleep 0.05
  done
  echo "$p ready (pid $pid, log $log)" >&2
done <<< "$plan"

echo "process set running under prefix '$prefix'; logs in $run_dir" >&2
if [ "$detach" = 1 ]; then
  echo "stop it with: scripts/launch.sh stop${args[*]:+ ${args[*]}}" >&2
  exit 0
fi
echo "press Ctrl-C to stop" >&2
while true; do
  for p in $names; do
    pid=$(cat "$run_dir/$p.pid" 2>/dev/null || echo 0)
    if ! alive "$pid"; then
      echo "error: $p (pid $pid) exited; see $run_dir/$p.log" >&2
      stop_all
      exit 1
    fi
  done
  sleep 1
done
