#!/usr/bin/env bash
# Quick start, command 1: installs what is missing, builds, and runs the main job: the 1978
# flight, simulated with the star sensor's attitude as truth and reduced from both instruments'
# raw data (pipelines/poker-flat-1978.yaml), into a run folder under runs/; prints the summary
# and the comparison of the two instruments, and last (larmor run prints it for every document
# a run writes) the path of the reduction report, report.html in the run folder.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${LARMOR_BUILD_DIR:-$root/build}
"$root/scripts/install-deps.sh"
LARMOR_BUILD_DIR=$build "$root/scripts/build.sh"
cd "$root"
"$build/bin/larmor" run pipelines/poker-flat-1978.yaml --print summary.summary \
  --print summary.comparison "$@"
