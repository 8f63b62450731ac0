#!/usr/bin/env bash
# Physics fidelity per skill: feasible privileged samples (the data generator's own start states
# and parameters that pass planning) executed with physics; the fraction within 5 mm and 3 deg of
# the intended T, error percentiles, the cause of each miss, and the speed / table-penetration
# bounds. Prints a block per skill and a summary table; writes JSON (and a per-sample JSON-lines
# dump next to it).
#
#   scripts/bench_fidelity.sh [OUT.json] [extra args for `rpo bench fidelity`, e.g. --skill grasp --samples 200 --seed 3]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
out=${1:-$root/target/bench/fidelity.json}
[ $# -gt 0 ] && shift
mkdir -p "$(dirname "$out")"
(cd "$root" && cargo build --release --bin rpo --quiet)
"${CARGO_TARGET_DIR:-$root/target}/release/rpo" bench fidelity --out "$out" --dump "${out%.json}.samples.jsonl" "$@"
