#!/usr/bin/env bash
# Soak test: launches one process set (scripts/launch.sh --detach, a prefix of its own), sends it
# N small planning requests with `rpo soak` (default 2000), and reports every process's RSS at
# the start, at 10 % and at the end, and the iceoryx2 shared-memory files (/dev/shm,
# /tmp/iceoryx2) before, during and after a clean stop. Targets: RSS growth <= 5 % per process
# between 10 % and the end; none of the set's files left after the stop. Exit 1 if either fails
# or a request failed.
#
#   scripts/soak.sh [N] [--set key=value ...]     e.g. scripts/soak.sh 500
#   SOAK_ARGS="--budget-s 0.2 --execute-every 0" scripts/soak.sh 2000
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"

n=2000
if [ $# -gt 0 ] && [[ $1 =~ ^[0-9]+$ ]]; then n=$1; shift; fi
if { [ $# -gt 0 ] && [[ ! $1 == --* ]]; } || [ "$n" -lt 1 ]; then
  echo "soak.sh: the request count must be a whole number of at least 1, got '${1:-$n}'" >&2
  exit 2
fi
prefix="soak$$"
sets=(--set "ipc.service_prefix=\"$prefix\"" "$@")
bin=${RPO_BIN_DIR:-target/release}
if [ -z "${RPO_BIN_DIR:-}" ]; then cargo build --release --bins -q; fi

work=$(mktemp -d)
export RPO_RUN_DIR="$work/run"
stopped=0
cleanup() {
  if [ "$stopped" = 0 ]; then scripts/launch.sh stop "${sets[@]}" >/dev/null 2>&1 || true; fi
  rm -rf "$work"
}
trap cleanup EXIT

# Files of iceoryx2 on this machine (every user of it, not only this set).
all_files() { find /dev/shm /tmp/iceoryx2 -type f 2>/dev/null | sort; }
# This set's files: those of its services (by the service hash in their names) and its nodes.
own_files() {
  local hashes
  hashes=$(grep -l "^service_name = \"$prefix/" /tmp/iceoryx2/services/*.service 2>/dev/null \
    | sed 's|.*/iox2_\([0-9a-f]*\)\.service|\1|' | sort -u; cat "$work/hashes" 2>/dev/null || true)
  printf '%s\n' "$hashes" | sort -u | grep . > "$work/hashes.new" || true
  mv "$work/hashes.new" "$work/hashes"
  {
    [ -s "$work/hashes" ] && all_files | grep -F -f "$work/hashes"
    grep -rlF "$prefix/" /tmp/iceoryx2/nodes 2>/dev/null
  } | sort -u || true
}
# "name rss_kb" of every process of the set.
rss() {
  local f pid name
  for f in "$RPO_RUN_DIR"/*.pid; do
    name=$(basename "$f" .pid)
    [ "$name" = supervisor ] && continue
    read -r pid _ < "$f"
    printf '%s %s\n' "$name" "$(awk '/^VmRSS:/ {print $2}' "/proc/$pid/status" 2>/dev/null || echo 0)"
  done | sort
}

all_before=$(all_files | wc -l)
scripts/launch.sh --detach "${sets[@]}" 2>"$work/launch.err" || { cat "$work/launch.err" >&2; exit 1; }
own_running=$(own_files | wc -l)
rss > "$work/rss.start"

"$bin/rpo" "${sets[@]}" soak --requests "$n" ${SOAK_ARGS:-} > "$work/soak.out" 2> "$work/soak.err" &
client=$!
while kill -0 "$client" 2>/dev/null; do
  if [ ! -s "$work/rss.10" ] && grep -q '^soak: 10%' "$work/soak.out" 2>/dev/null; then
    rss > "$work/rss.10"
  fi
  sleep 0.05
done
status=0
wait "$client" || status=$?
[ -s "$work/rss.10" ] || rss > "$work/rss.10"
rss > "$work/rss.end"
own_during=$(own_files | wc -l)

scripts/launch.sh stop "${sets[@]}" >/dev/null 2>&1
stopped=1
sleep 0.5
own_after=$(own_files)
own_left=$(printf '%s' "$own_after" | grep -c . || true)
all_after=$(all_files | wc -l)

grep -v '^soak: [0-9]*%' "$work/soak.out" || true
if [ "$status" != 0 ]; then tail -3 "$work/soak.err" >&2; fi
echo
echo "| process | RSS start MiB | RSS at 10 % MiB | RSS end MiB | growth 10 % -> end |"
echo "|---|---:|---:|---:|---:|"
over=0
while read -r name start; do
  at10=$(awk -v p="$name" '$1 == p {print $2}' "$work/rss.10")
  end=$(awk -v p="$name" '$1 == p {print $2}' "$work/rss.end")
  growth=$(awk -v a="${at10:-0}" -v b="${end:-0}" 'BEGIN { if (a > 0) printf "%+.1f %%", 100 * (b - a) / a; else print "-" }')
  awk -v a="${at10:-0}" -v b="${end:-0}" 'BEGIN { exit !(a > 0 && b > 1.05 * a) }' && over=1
  printf '| %s | %.1f | %.1f | %.1f | %s |\n' "$name" \
    "$(awk -v k="$start" 'BEGIN{print k/1024}')" "$(awk -v k="${at10:-0}" 'BEGIN{print k/1024}')" \
    "$(awk -v k="${end:-0}" 'BEGIN{print k/1024}')" "$growth"
done < "$work/rss.start"
echo
echo "| iceoryx2 files | before launch | set running | end of soak | after stop |"
echo "|---|---:|---:|---:|---:|"
echo "| this set's | - | $own_running | $own_during | $own_left |"
echo "| all on the machine | $all_before | - | - | $all_after |"
if [ "$own_left" != 0 ]; then
  echo
  echo "left after the stop:"
  printf '%s\n' "$own_after" | head -20
fi
echo
fail=0
if [ "$status" != 0 ]; then echo "soak: the client failed (exit $status)"; fail=1; fi
if [ "$over" = 1 ]; then echo "soak: a process grew more than 5 % between 10 % and the end"; fail=1; fi
if [ "$own_left" != 0 ]; then echo "soak: $own_left shared-memory file(s) of the set left after a clean stop"; fail=1; fi
[ "$fail" = 0 ] && echo "soak: RSS within 5 % from 10 % to the end, no shared-memory file left"
exit "$fail"
