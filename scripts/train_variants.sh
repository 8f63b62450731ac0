#!/usr/bin/env bash
# Reproduces the grasp model variants of the single-step ablation (README, Results; the paper's
# Fig. 4) in OUT_DIR (default config/models/variants, where `rpo experiment single-step` looks):
# GAT-joint-mask, GAT-conditional-mask, GAT-independent-mask, GAT-joint-direct-T and
# PointNet++-joint-mask, each by one recipe: the bundled grasp model's dataset (`rpo datagen
# --skill grasp --records 5000 --seed 101`, made if missing), training seed 1, 15 epochs, one
# thread (deterministic). About 8 minutes per variant on this 2-core machine.
#
#   scripts/train_variants.sh [OUT_DIR] [--epochs E] [--work DIR]
set -euo pipefail

root=$(cd "$(dirname "$0")/.." && pwd)
# shellcheck source=lib/procs.sh
. "$root/scripts/lib/procs.sh"
out=$root/config/models/variants
if [ $# -gt 0 ] && [ "${1#-}" = "$1" ]; then out=$1; shift; fi
epochs=15
work=${XDG_CACHE_HOME:-$HOME/.cache}/rpo/train-models
while [ $# -gt 0 ]; do
  case "$1" in
    -h|--help) sed -n '2,9p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    --epochs) epochs=$2; shift 2 ;;
    --work) work=$2; shift 2 ;;
    *) echo "error: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done

private_dir "$work" || exit 2
(cd "$root" && cargo build --release --bins --quiet)
rpo="${CARGO_TARGET_DIR:-$root/target}/release/rpo"
data=$work/grasp-5000-seed101
if [ ! -f "$data/manifest.json" ]; then
  "$rpo" datagen --skill grasp --records 5000 --seed 101 --full-points-max 100 --out "$data"
fi
mkdir -p "$out"
start=$SECONDS
for variant in joint/mask/gat conditional/mask/gat independent/mask/gat joint/direct_t/gat joint/mask/pointnet2; do
  name=$(echo "$variant" | tr '/' '-')
  rm -f "$out/$name".checkpoint.*
  RAYON_NUM_THREADS=1 "$rpo" train --skill grasp --data "$data" --seed 1 --epochs "$epochs" \
    --variant "$variant" --out "$out/$name"
  rm -f "$out/$name".checkpoint.*
done
echo "train_variants: $out in $((SECONDS - start)) s" >&2
