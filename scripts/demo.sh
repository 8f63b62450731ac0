#!/usr/bin/env bash
# The main job on the bundled defaults: builds the release binaries, captures the camera's cloud
# of the demo's start scene (out/cloud.ply, out/cloud_full.ply), then runs `rpo demo`: plans a
# pull -> grasp-reorient -> pull of a box onto another face from the cloud alone, executes the
# plan in the simulator and prints each step. Uses a running process set (scripts/launch.sh) or
# starts the missing processes itself.
#
#   scripts/demo.sh [OUT_DIR] [--sampler learned|uniform|heuristic] [--budget-s S] [--config FILE] [--set key=value ...]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
out=$root/out
if [ $# -gt 0 ] && [ "${1#-}" = "$1" ]; then out=$1; shift; fi
config=()
demo=()
while [ $# -gt 0 ]; do
  case "$1" in
    --config|--set) config+=("$1" "$2"); shift 2 ;;
    *) demo+=("$1"); shift ;;
  esac
done
mkdir -p "$out"
(cd "$root" && cargo build --release --bins --quiet)
rpo="${CARGO_TARGET_DIR:-$root/target}/release/rpo"
"$rpo" "${config[@]+"${config[@]}"}" camera capture-demo \
  --out "$out/cloud.ply" --out-full "$out/cloud_full.ply" >/dev/null
echo "wrote $out/cloud.ply and $out/cloud_full.ply" >&2
"$rpo" "${config[@]+"${config[@]}"}" demo --out "$out/demo.json" "${demo[@]+"${demo[@]}"}"
