#!/usr/bin/env bash
# The sanitizer half of CI (.ci/run runs it after scripts/test.sh): the one clang build with
# AddressSanitizer, UndefinedBehaviorSanitizer and the libFuzzer targets
# (scripts/build-sanitize.sh, in build-sanitize/), then under it
#   1. the tests that parse input and those that drive the stages' inner loops (the
#      executables listed below: every test in them), and
#   2. the fuzz smoke: every fuzz target replays its corpus and fuzzes briefly (ctest -L fuzz).
# The whole suite under the sanitizers does not fit CI's 25 minutes on 2 cores beside the
# normal build; `scripts/test-sanitize.sh --all` builds and runs all of it.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${LARMOR_SANITIZE_BUILD_DIR:-$root/build-sanitize}
"$root/scripts/install-deps.sh"

# Parsing: pipelines and --set (test_framework, with the run's faults), the SDK's CSV and
# tables (test_core), the readers (test_telemetry), the bad-input corpus (test_bad_inputs),
# the coefficient files (test_models), the star catalogue (test_star_catalogue).
# Inner loops: pulse detection (test_star_detection), the camera's star extraction and image
# loading (test_star_camera_extraction), the magnetometer's per-spin solutions and spin phase
# (test_spin), the physics kernels (test_physics), the vector fit with Ceres' covariance
# (test_currents_vector_sheets).
executables=(
  test_framework test_core test_telemetry test_bad_inputs test_models test_star_catalogue
  test_star_detection test_star_camera_extraction test_spin test_physics
  test_currents_vector_sheets
)
if [[ ${1:-} == --all ]]; then
  LARMOR_SANITIZE_BUILD_DIR=$build "$root/scripts/build-sanitize.sh"
  selection=()
else
  LARMOR_SANITIZE_BUILD_DIR=$build "$root/scripts/build-sanitize.sh" \
    --target larmor "${executables[@]}" larmor_fuzz_targets
  # Every gtest suite of the chosen executables (a test's ctest name is SUITE.NAME).
  suites=()
  for executable in "${executables[@]}"; do
    file=$(find "$build/tests" -type f -name "$executable" -perm -u+x | head -1)
    [[ -n $file ]] || { echo "error: $executable was not built in $build" >&2; exit 1; }
    while IFS= read -r line; do
      [[ $line == [!\ ]*. ]] && suites+=("${line%.}")
    done < <("$file" --gtest_list_tests)
  done
  pattern=$(printf '%s\n' "${suites[@]}" | sort -u | sed 's/[][\.*^$/]/\\&/g' | paste -sd'|')
  selection=(-R "^($pattern)\\.")
fi

export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:strict_string_checks=1:detect_stack_use_after_return=1:check_initialization_order=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
ctest --test-dir "$build" --output-on-failure -j "$(nproc)" -LE fuzz "${selection[@]}"
ctest --test-dir "$build" --output-on-failure -j "$(nproc)" -L fuzz
