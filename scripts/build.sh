#!/usr/bin/env bash
# Configures (once) and builds Larmor in build/ (override with LARMOR_BUILD_DIR).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${LARMOR_BUILD_DIR:-$root/build}
if [[ ! -f $build/CMakeCache.txt ]]; then
  cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DLARMOR_BUILD_TESTS=ON
fi
cmake --build "$build" -j "$(nproc)"
