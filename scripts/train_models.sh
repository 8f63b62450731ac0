#!/usr/bin/env bash
# Reproduces the learned sampler's models (`docs/architecture.md` §8): for grasp, pull_right and
# push_right, `rpo datagen` on train-split sizes with a fixed seed, then `rpo train` with a fixed
# seed on one thread (deterministic), into OUT_DIR/grasp, OUT_DIR/pull, OUT_DIR/push
# (.safetensors, .json, .png; the checkpoints are removed once a run finishes). The left arm's
# pull and push are served by mirroring the right arm's models in y.
#
#   scripts/train_models.sh [OUT_DIR] [--records N] [--epochs E] [--work DIR] [--config FILE] [--set key=value ...]
#
# OUT_DIR: default config/models (what [sampler.learned] names). --records: records per skill
# (default 5000). --epochs: most epochs (default 40; training stops earlier on a stalled
# validation loss). --work: where the datasets go (default ~/.cache/rpo/train-models, private: 0700, yours).
set -euo pipefail

root=$(cd "$(dirname "$0")/.." && pwd)
# shellcheck source=lib/procs.sh
. "$root/scripts/lib/procs.sh"
out=$root/config/models
if [ $# -gt 0 ] && [ "${1#-}" = "$1" ]; then out=$1; shift; fi
records=5000
epochs=40
work=${XDG_CACHE_HOME:-$HOME/.cache}/rpo/train-models
config=()
while [ $# -gt 0 ]; do
  case "$1" in
    -h|--help) sed -n '2,13p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    --records) records=$2; shift 2 ;;
    --epochs) epochs=$2; shift 2 ;;
    --work) work=$2; shift 2 ;;
    --config|--set) config+=("$1" "$2"); shift 2 ;;
    *) echo "error: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done

private_dir "$work" || exit 2
(cd "$root" && cargo build --release --bins --quiet)
rpo="${CARGO_TARGET_DIR:-$root/target}/release/rpo"
mkdir -p "$out"
start=$SECONDS
# skill, model name, datagen seed, training seed
for row in "grasp grasp 101 1" "pull_right pull 102 2" "push_right push 103 3"; do
  read -r skill name data_seed train_seed <<<"$row"
  data=$work/$skill-$records-seed$data_seed
  if [ ! -f "$data/manifest.json" ]; then
    "$rpo" "${config[@]+"${config[@]}"}" datagen --skill "$skill" --records "$records" \
      --seed "$data_seed" --full-points-max 100 --out "$data"
  fi
  rm -f "$out/$name.checkpoint.json" "$out/$name.checkpoint.safetensors" "$out/$name.checkpoint.run.json"
  RAYON_NUM_THREADS=1 "$rpo" train --skill "$skill" --data "$data" --seed "$train_seed" \
    --epochs "$epochs" --out "$out/$name"
  rm -f "$out/$name.checkpoint.json" "$out/$name.checkpoint.safetensors" "$out/$name.checkpoint.run.json"
done
echo "train_models: $out/{grasp,pull,push} in $((SECONDS - start)) s" >&2
