#!/usr/bin/env bash
# Reproduces the README's Results (`docs/architecture.md` §12): the single-step grasp ablation
# (Fig. 4), the cylinders (Fig. 5), and Table I (problems built by construction, then every
# sampler through the real processes). Each experiment writes JSON, a markdown table and PNG
# charts into OUT_DIR/<experiment>/ and keeps what it finished: rerun with --resume to continue,
# or --fresh to start over (a folder with earlier results is refused without either).
#
#   scripts/reproduce.sh [OUT_DIR] [--quick | --smoke] [--resume | --fresh] [--debug] [--config FILE] [--set key=value ...]
#
# OUT_DIR: default results/. Full size: 20 test cuboids x 30 starts, 16 cylinders x 30 starts,
# the first 100 of 120 problem slots per skeleton (PG, GP, PGP; a few slots fail to build) at
# budgets of 10 s and 30 s (about 1.5 h on 2 cores).
# --quick: a few minutes (4 cuboids x 5 starts, 4 cylinders x 5 starts, 2 problems per
# skeleton at 5 s). --smoke: the smallest form, a minute or two (what CI runs). --debug: use
# the debug binaries (no release build). The planning service prefix is rpo-repro-<pid>.
set -euo pipefail

root=$(cd "$(dirname "$0")/.." && pwd)
out=$root/results
if [ $# -gt 0 ] && [ "${1#-}" = "$1" ]; then out=$1; shift; fi
size=full
resume=()
profile=release
config=()
while [ $# -gt 0 ]; do
  case "$1" in
    -h|--help) sed -n '2,15p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    --quick) size=quick; shift ;;
    --smoke) size=smoke; shift ;;
    --resume) resume=(--resume); shift ;;
    --fresh) resume=(--fresh); shift ;;
    --debug) profile=debug; shift ;;
    --config|--set) config+=("$1" "$2"); shift 2 ;;
    *) echo "error: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done

case $size in
  full)  objects=20; starts=30; radii=0.025,0.03,0.035,0.04; heights=0.06,0.08,0.1,0.12
         pobjects=20; per_object=6; per_skeleton=100; budgets=10,30; arms=() ;;
  quick) objects=4; starts=5; radii=0.03,0.04; heights=0.08,0.12
         pobjects=2; per_object=1; per_skeleton=2; budgets=5; arms=() ;;
  smoke) objects=1; starts=2; radii=0.035; heights=0.1
         pobjects=1; per_object=1; per_skeleton=1; budgets=2; arms=(--arm uniform --arm learned) ;;
esac

if [ "$profile" = release ]; then
  (cd "$root" && cargo build --release --bins --quiet)
else
  # The test build's feature set, so that after scripts/test.sh nothing is compiled again.
  (cd "$root" && cargo build --workspace --bins --tests --quiet)
fi
rpo="${CARGO_TARGET_DIR:-$root/target}/$profile/rpo"
mkdir -p "$out"
prefix=(--set "ipc.service_prefix=rpo-repro-$$")
run() { "$rpo" "${config[@]+"${config[@]}"}" "${prefix[@]}" "$@"; }
timed() {
  local name=$1; shift
  local start=$SECONDS
  echo "== $name: rpo $*" >&2
  run "$@"
  echo "== $name: $((SECONDS - start)) s" >&2
  echo "$name $((SECONDS - start))" >> "$out/wall_times.txt"
}

: > "$out/wall_times.txt"
timed single-step experiment single-step --skill grasp --objects "$objects" --starts "$starts" \
  --seed 0 "${arms[@]+"${arms[@]}"}" --out "$out/single-step" "${resume[@]+"${resume[@]}"}"
timed cylinders experiment cylinders --radii "$radii" --heights "$heights" --starts "$starts" \
  --seed 0 "${arms[@]+"${arms[@]}"}" --out "$out/cylinders" "${resume[@]+"${resume[@]}"}"
problems=$out/multi-step-problems.json
if [ ! -f "$problems" ] || [ "${resume[*]-}" != --resume ]; then
  timed problems problems --skeleton pg --skeleton gp --skeleton pgp --objects "$pobjects" \
    --per-object "$per_object" --seed 0 --out "$problems"
fi
timed multi-step experiment multi-step --problems "$problems" --per-skeleton "$per_skeleton" \
  --budgets "$budgets" --seed 0 --out "$out/multi-step" "${resume[@]+"${resume[@]}"}"
echo "reproduce: results in $out (wall times in $out/wall_times.txt)" >&2
