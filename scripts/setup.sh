#!/usr/bin/env bash
# Quick start, command 1: installs what is missing, builds, and runs the main job (the
# per-spin field of the example flight) into a run folder under runs/.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${LARMOR_BUILD_DIR:-$root/build}
"$root/scripts/install-deps.sh"
LARMOR_BUILD_DIR=$build "$root/scripts/build.sh"
cd "$root"
"$build/bin/larmor" run pipelines/per-spin-field.yaml "$@"
