#!/usr/bin/env bash
# Configures (once) and builds the clang build with AddressSanitizer, UndefinedBehaviorSanitizer
# and the libFuzzer targets in build-sanitize/ (override with LARMOR_SANITIZE_BUILD_DIR).
# Arguments are passed to `cmake --build` (e.g. --target test_framework). -O1 and line tables
# only (-g1): sanitizer reports keep file:line, and the build is the cheaper one for CI.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${LARMOR_SANITIZE_BUILD_DIR:-$root/build-sanitize}
if [[ ! -f $build/CMakeCache.txt ]]; then
  cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" \
    -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ \
    -DLARMOR_SANITIZE=ON -DLARMOR_FUZZ=ON -DLARMOR_BUILD_TESTS=ON
fi
cmake --build "$build" -j "$(nproc)" "$@"
