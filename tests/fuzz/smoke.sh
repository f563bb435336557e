#!/usr/bin/env bash
# The smoke test of one fuzz target (tests/fuzz/CMakeLists.txt):
#   smoke.sh TARGET SEED_CORPUS WORK_CORPUS SECONDS [DICTIONARY]
# First replays every file of the seed corpus (the regression-* files of earlier findings
# among them) once, then fuzzes for SECONDS from the seeds into WORK_CORPUS (kept between runs,
# under the build folder). Any crash, sanitizer report, per-input timeout or memory limit
# fails the test; libFuzzer saves the input in WORK_CORPUS/artifacts/.
set -euo pipefail
target=$1 seeds=$2 work=$3 seconds=$4 dictionary=${5:-}
mkdir -p "$work/corpus" "$work/artifacts"
limits=(-timeout=10 -rss_limit_mb=2048 -artifact_prefix="$work/artifacts/")
shopt -s nullglob
seed_files=("$seeds"/*)
if ((${#seed_files[@]} > 0)); then
  "$target" "${limits[@]}" "${seed_files[@]}"
fi
options=(-max_total_time="$seconds" -print_final_stats=1)
[[ -n $dictionary ]] && options+=(-dict="$dictionary")
"$target" "${limits[@]}" "${options[@]}" "$work/corpus" "$seeds"
