#!/usr/bin/env bash
# The main job on the bundled defaults: builds the release binaries, launches the world
# processes (simulator, camera), resets a default cuboid on the table and writes the camera's
# fused, segmented cloud of it (100-point model cloud and the full cloud) as PLY files.
#
#   scripts/demo.sh [OUT_DIR] [--config FILE] [--set key=value ...]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
out=${1:-$root/out}
[ $# -gt 0 ] && shift
mkdir -p "$out"
(cd "$root" && cargo build --release --bins --quiet)
rpo="$root/target/release/rpo"
"$rpo" "$@" camera capture --out "$out/cloud.ply" --out-full "$out/cloud_full.ply"
echo "wrote $out/cloud.ply and $out/cloud_full.ply" >&2
