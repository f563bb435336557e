#!/usr/bin/env bash
# Runs the libFuzzer targets of tests/fuzz one after another, each for SECONDS, and prints a
# table of what each did:
#   scripts/fuzz.sh SECONDS [TARGET...]     (targets by name, e.g. trajectory; default: all)
# The targets come from the clang build of scripts/build-sanitize.sh (LARMOR_SANITIZE_BUILD_DIR,
# default build-sanitize/; build them first: scripts/build-sanitize.sh --target fuzz_trajectory
# ...). Each fuzzes from its seed corpus tests/fuzz/corpus/TARGET into a working corpus
# BUILD/fuzz-long/TARGET/corpus, kept between runs, with its dictionary when it has one; the
# log and any crash, timeout or out-of-memory input land in BUILD/fuzz-long/TARGET/. A finding
# stops that target (libFuzzer stops at the first) and makes the script exit 1 after the table.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${LARMOR_SANITIZE_BUILD_DIR:-$root/build-sanitize}
if [[ $# -lt 1 || ! $1 =~ ^[0-9]+$ ]]; then
  echo "usage: scripts/fuzz.sh SECONDS [TARGET...]" >&2
  exit 2
fi
seconds=$1
shift
targets=("$@")
if ((${#targets[@]} == 0)); then
  for source in "$root"/tests/fuzz/fuzz_*.cpp; do
    name=$(basename "$source" .cpp)
    [[ $name == fuzz_support ]] || targets+=("${name#fuzz_}")
  done
fi

rows=()
failed=0
for name in "${targets[@]}"; do
  binary=$build/fuzz/fuzz_$name
  if [[ ! -x $binary ]]; then
    echo "fuzz.sh: $binary is not built (scripts/build-sanitize.sh --target fuzz_$name)" >&2
    exit 2
  fi
  work=$build/fuzz-long/$name
  mkdir -p "$work/corpus" "$work/artifacts"
  rm -f "$work"/artifacts/*
  options=(-max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1
           -artifact_prefix="$work/artifacts/")
  dictionary=$root/tests/fuzz/dictionaries/$name.dict
  [[ -f $dictionary ]] && options+=(-dict="$dictionary")
  echo "fuzz.sh: $name for ${seconds} s" >&2
  start=$(date +%s)
  status=0
  "$binary" "${options[@]}" "$work/corpus" "$root/tests/fuzz/corpus/$name" >"$work/log" 2>&1 ||
    status=$?
  elapsed=$(($(date +%s) - start))
  executions=$(sed -n 's/^stat::number_of_executed_units: *//p' "$work/log" | tail -1)
  coverage=$(grep -oE 'cov: [0-9]+ ft: [0-9]+' "$work/log" | tail -1 || true)
  cov=$(awk '{print $2}' <<<"$coverage")
  ft=$(awk '{print $4}' <<<"$coverage")
  corpus=$(find "$work/corpus" -type f | wc -l)
  crashes=$(find "$work/artifacts" -type f \( -name 'crash-*' -o -name 'leak-*' \
    -o -name 'deadly-*' \) | wc -l)
  timeouts=$(find "$work/artifacts" -type f -name 'timeout-*' | wc -l)
  ooms=$(find "$work/artifacts" -type f \( -name 'oom-*' -o -name 'slow-unit-*' \) | wc -l)
  if ((status != 0 && crashes + timeouts + ooms == 0)); then crashes=1; fi
  ((status == 0)) || failed=1
  rows+=("$(printf '%-20s %7s %12s %7s %7s %7s %8s %9s' "$name" "$elapsed" "${executions:-0}" \
    "${cov:-?}" "${ft:-?}" "$corpus" "$crashes" "$timeouts/$ooms")")
done

printf '%-20s %7s %12s %7s %7s %7s %8s %9s\n' target seconds executions cov ft corpus \
  crashes "tmo/oom"
printf '%s\n' "${rows[@]}"
if ((failed)); then
  echo "fuzz.sh: findings: see $build/fuzz-long/TARGET/log and artifacts/" >&2
  exit 1
fi
