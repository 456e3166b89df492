#!/usr/bin/env bash
# GPU regression check of ojax.shortest_path: the baseline tree and the new tree measured
# alternately (baseline, new, baseline, new, ...) by benchmarks/gpu_search_regression.py,
# each run in its own process on the same warm GPU, then the table of medians and ratios.
#
#   benchmarks/gpu_search_regression.sh BASELINE_DIR [NEW_DIR] [-- extra arguments]
#
# NEW_DIR defaults to this checkout. ROUNDS (default 2) runs of each tree; the JSON of every
# run, the runs' log and the table (search_compare.md) go to $OUT (default
# results/gpu_search_regression). Extra arguments go to every run (e.g. --n 12 --batch 4).
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
base="${1:?usage: $0 BASELINE_DIR [NEW_DIR] [-- extra arguments]}"
shift
new="$here"
if [ $# -gt 0 ] && [ "$1" != "--" ]; then
  new="$1"
  shift
fi
[ "${1:-}" = "--" ] && shift
rounds="${ROUNDS:-2}"
out="${OUT:-$here/results/gpu_search_regression}"
py="${PYTHON:-python}"
script="$here/benchmarks/gpu_search_regression.py"
mkdir -p "$out"
export PYTHONUNBUFFERED=1
files=()
for r in $(seq 1 "$rounds"); do
  for which in baseline new; do
    if [ "$which" = baseline ]; then dir="$base"; else dir="$new"; fi
    f="$out/search_${which}_${r}.json"
    echo "== run $r: $which ($dir)" | tee -a "$out/search_runs.log"
    "$py" "$script" --tree "$dir" --label "$which" --json "$f" "$@" 2>&1 | tee -a "$out/search_runs.log"
    files+=("$f")
  done
done
"$py" "$script" --compare "${files[@]}" | tee "$out/search_compare.md"
