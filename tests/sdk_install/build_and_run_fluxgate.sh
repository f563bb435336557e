#!/bin/sh
# build_and_run_fluxgate.sh PREFIX SOURCE_DIR WORK_DIR CXX_COMPILER CMAKE SHARED_DATA [LAUNCHER]
#
# The fluxgate example as an outside instrument team builds it: with the SDK installed in PREFIX
# (install_sdk.sh, the fixture), configure and build sdk/examples/fluxgate against that prefix
# only, then run its pipeline with the installed larmor and --plugin-path on the real ELFIN-A
# day and IGRF-14 from SHARED_DATA, into WORK_DIR/run (read by test_fluxgate_elfin). Exits 77
# (skipped) when SHARED_DATA lacks the files. LAUNCHER (e.g. ccache) is passed to the build.
set -u

if [ $# -lt 6 ] || [ $# -gt 7 ]; then
  echo "usage: $0 PREFIX SOURCE_DIR WORK_DIR CXX_COMPILER CMAKE SHARED_DATA [LAUNCHER]" >&2
  exit 2
fi
prefix=$1
source_dir=$2
work_dir=$3
cxx_compiler=$4
cmake=$5
shared_data=$6
launcher=${7:-}

project_dir=$source_dir/sdk/examples/fluxgate
project_build=$work_dir/build-fluxgate
run_dir=$work_dir/run
elfin=$shared_data/real/elfin
igrf14=$shared_data/fieldmodels/igrf14coeffs.txt

. "$(dirname "$0")/common.sh"

for file in "$elfin/ela_fgs_20220112_raw.csv" "$elfin/ela_state_20220112_sciencezones.csv" \
  "$elfin/ela_att_20220112.csv" "$igrf14"; do
  if [ ! -f "$file" ]; then
    echo "SKIP: $file is missing (the shared test data are not beside the tree)"
    exit 77
  fi
done
[ -x "$prefix/bin/larmor" ] || fail "no installed larmor in $prefix (the sdk_install_prefix fixture)"

rm -rf "$work_dir"
mkdir -p "$work_dir" || fail "cannot create $work_dir"

echo "== 1. build $project_dir against $prefix"
launcher_option=
[ -n "$launcher" ] && launcher_option="-DCMAKE_CXX_COMPILER_LAUNCHER=$launcher"
"$cmake" -S "$project_dir" -B "$project_build" -DCMAKE_PREFIX_PATH="$prefix" \
  -DCMAKE_CXX_COMPILER="$cxx_compiler" -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF $launcher_option \
  >"$work_dir/configure.log" 2>&1 ||
  fail "configuring the fluxgate project against the installed SDK failed" "$work_dir/configure.log"
grep -q "Larmor_DIR:PATH=$prefix" "$project_build/CMakeCache.txt" ||
  fail "the fluxgate project did not find the Larmor package in $prefix" "$project_build/CMakeCache.txt"
"$cmake" --build "$project_build" -j 2 >"$work_dir/build.log" 2>&1 ||
  fail "building the fluxgate project failed" "$work_dir/build.log"
[ -f "$project_build/plugins/larmor_fluxgate.so" ] ||
  fail "the build did not produce plugins/larmor_fluxgate.so"

echo "== 2. run elfin-zones.yaml with $prefix/bin/larmor"
"$prefix/bin/larmor" run "$project_dir/elfin-zones.yaml" --plugin-path "$project_build/plugins" \
  --set counts.path="$elfin/ela_fgs_20220112_raw.csv" \
  --set orbit.path="$elfin/ela_state_20220112_sciencezones.csv" \
  --set attitude.path="$elfin/ela_att_20220112.csv" \
  --set model.path="$igrf14" \
  --out "$run_dir" --print calibration.zones >"$work_dir/run.log" 2>&1 ||
  fail "the fluxgate pipeline failed" "$work_dir/run.log"
for product in calibration.zones.csv zones.zones.csv gei.evidence.csv field.field.csv; do
  [ -f "$run_dir/$product" ] || fail "the run wrote no $run_dir/$product" "$work_dir/run.log"
done
cat "$work_dir/run.log"

echo "== 3. the same fit without the mission's attitude"
"$prefix/bin/larmor" run "$source_dir/tests/sdk_install/fluxgate-no-mission.yaml" \
  --plugin-path "$project_build/plugins" \
  --set counts.path="$elfin/ela_fgs_20220112_raw.csv" \
  --set orbit.path="$elfin/ela_state_20220112_sciencezones.csv" \
  --set model.path="$igrf14" \
  --out "$work_dir/no-mission-run" >"$work_dir/no-mission-run.log" 2>&1 ||
  fail "the pipeline without the mission's attitude failed" "$work_dir/no-mission-run.log"
# The fitted columns of calibration.zones, in both runs, by name (quoted text, which may hold
# commas, replaced first).
fitted_columns() {
  sed 's/"[^"]*"/text/g' "$1" | awk -F, '
    /^#/ { next }
    !header {
      header = 1
      for (c = 1; c <= NF; ++c)
        if ($c ~ /^(spin_axis_gei_[xyz]|sigma_spin_axis_deg|spin_period_s|B_residual_rms_nT|G[123]_counts_per_nT|O[123]_nT|th[123]_deg|ph[123]_deg)$/)
          keep[++n] = c
      next
    }
    { line = ""; for (k = 1; k <= n; ++k) line = line $(keep[k]) ","; print line }'
}
fitted_columns "$run_dir/calibration.zones.csv" >"$work_dir/fit-with-mission.txt"
fitted_columns "$work_dir/no-mission-run/calibration.zones.csv" >"$work_dir/fit-without-mission.txt"
[ -s "$work_dir/fit-with-mission.txt" ] || fail "no fitted columns in $run_dir/calibration.zones.csv"
cmp -s "$work_dir/fit-with-mission.txt" "$work_dir/fit-without-mission.txt" ||
  fail "the fit changes when the mission's attitude is connected" "$work_dir/fit-without-mission.txt"

echo "== 4. bad input: flagged rows, a missing column"
# 60 s of the real file with a non-number at data row 5 (line 6) and row 10's time stamp set
# back to row 9's (line 11).
bad_counts=$work_dir/bad_counts.csv
head -n 601 "$elfin/ela_fgs_20220112_raw.csv" | awk -F, -v OFS=, '
  NR == 6 { $2 = "x" }
  NR == 10 { previous_stamp = $1 }
  NR == 11 { $1 = previous_stamp }
  { print }' >"$bad_counts"
"$prefix/bin/larmor" run "$source_dir/tests/sdk_install/fluxgate-bad-input.yaml" \
  --plugin-path "$project_build/plugins" --set counts.path="$bad_counts" \
  --out "$work_dir/bad-run" >"$work_dir/bad-run.log" 2>&1 ||
  fail "the run with two bad rows failed instead of flagging them" "$work_dir/bad-run.log"
grep -q "bad_counts.csv:6: bx_raw: not a finite number: 'x'; row flagged bad_row" \
  "$work_dir/bad-run.log" || fail "the bad field is not named file:line:field" "$work_dir/bad-run.log"
grep -q "bad_counts.csv:11: time_utc .* not after the previous good row's" "$work_dir/bad-run.log" ||
  fail "the repeated time stamp is not named file:line" "$work_dir/bad-run.log"
grep -q "600 rows, 1 flagged bad_row, 1 flagged not_increasing (excluded)" "$work_dir/bad-run.log" ||
  fail "the bad rows are not counted in the log" "$work_dir/bad-run.log"
grep -q "598 samples" "$work_dir/bad-run.log" ||
  fail "the zone does not exclude the two flagged rows" "$work_dir/bad-run.log"
no_column=$work_dir/no_bz_column.csv
cut -d, -f1-3 "$bad_counts" >"$no_column"
if "$prefix/bin/larmor" run "$source_dir/tests/sdk_install/fluxgate-bad-input.yaml" \
  --plugin-path "$project_build/plugins" --set counts.path="$no_column" \
  --out "$work_dir/no-column-run" >"$work_dir/no-column-run.log" 2>&1; then
  fail "a file without bz_raw was accepted" "$work_dir/no-column-run.log"
fi
grep -q "no_bz_column.csv:1: missing required column 'bz_raw'" "$work_dir/no-column-run.log" ||
  fail "the missing column is not named file:line:column" "$work_dir/no-column-run.log"
echo "PASS: built the fluxgate plugin against the installed SDK and reduced the ELFIN-A day"
