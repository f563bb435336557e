#!/usr/bin/env bash
# Quick start, command 2: builds if needed and runs the whole test suite with ctest.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${LARMOR_BUILD_DIR:-$root/build}
"$root/scripts/install-deps.sh"
LARMOR_BUILD_DIR=$build "$root/scripts/build.sh"
ctest --test-dir "$build" --output-on-failure -j "$(nproc)"
