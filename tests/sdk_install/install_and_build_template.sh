#!/bin/sh
# install_and_build_template.sh PREFIX SOURCE_DIR WORK_DIR CXX_COMPILER CMAKE
#
# The out-of-tree plugin path, end to end: with the SDK installed in PREFIX (install_sdk.sh, the
# fixture), build the plugin template against that prefix, run the template pipeline on the
# example flight with the installed larmor, and check that the scaled heights are 0.001 x the
# trajectory's height_m.
set -u

if [ $# -ne 5 ]; then
  echo "usage: $0 PREFIX SOURCE_DIR WORK_DIR CXX_COMPILER CMAKE" >&2
  exit 2
fi
prefix=$1
source_dir=$2
work_dir=$3
cxx_compiler=$4
cmake=$5

template_dir=$source_dir/sdk/templates/plugin
template_build=$work_dir/template-build
run_dir=$work_dir/run
flight_dir=$source_dir/tests/data/example-flight

. "$(dirname "$0")/common.sh"

rm -rf "$work_dir"
mkdir -p "$work_dir" || fail "cannot create $work_dir"

[ -x "$prefix/bin/larmor" ] || fail "no installed larmor in $prefix (the sdk_install_prefix fixture)"

echo "== 1. build $template_dir against $prefix"
"$cmake" -S "$template_dir" -B "$template_build" -DCMAKE_PREFIX_PATH="$prefix" \
  -DCMAKE_CXX_COMPILER="$cxx_compiler" -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF \
  >"$work_dir/template-configure.log" 2>&1 ||
  fail "configuring the plugin template against the installed SDK failed" \
    "$work_dir/template-configure.log"
grep -q "$prefix" "$template_build/CMakeCache.txt" ||
  fail "the template did not find the Larmor package in $prefix"
"$cmake" --build "$template_build" -j 2 >"$work_dir/template-build.log" 2>&1 ||
  fail "building the plugin template failed" "$work_dir/template-build.log"
[ -f "$template_build/plugins/larmor_template.so" ] ||
  fail "the template build did not produce plugins/larmor_template.so"

echo "== 2. run the template pipeline with $prefix/bin/larmor"
"$prefix/bin/larmor" describe template.scale_column --plugin-path "$template_build/plugins" \
  >"$work_dir/describe.log" 2>&1 ||
  fail "the installed larmor cannot describe template.scale_column" "$work_dir/describe.log"
"$prefix/bin/larmor" run "$template_dir/pipeline.yaml" --plugin-path "$template_build/plugins" \
  --set flight.path="$flight_dir" --out "$run_dir" >"$work_dir/run.log" 2>&1 ||
  fail "the template pipeline failed" "$work_dir/run.log"

echo "== 3. check the scaled heights"
scaled=$run_dir/scale.scaled.csv
[ -f "$scaled" ] || fail "the run wrote no $scaled" "$work_dir/run.log"
# Both files may start with '#' comment lines; rows are matched in order and by t_s.
awk -F, '
  function column_of(name,    c) {
    for (c = 1; c <= NF; ++c) if ($c == name) return c
    printf "FAIL: %s has no column %s\n", FILENAME, name > "/dev/stderr"; failed = 1; exit 1
  }
  function absolute(x) { return x < 0 ? -x : x }
  FNR == 1 { file += 1; header = 0 }
  /^#/ { next }
  !header { header = 1; t[file] = column_of("t_s"); h[file] = column_of("height_m"); next }
  file == 1 { n_in += 1; t_in[n_in] = $t[1]; height_in[n_in] = $h[1]; next }
  {
    n_out += 1
    if (n_out > n_in) { printf "FAIL: more scaled rows than trajectory rows\n" > "/dev/stderr"; failed = 1; exit 1 }
    expected = 0.001 * height_in[n_out]
    if ($t[2] + 0 != t_in[n_out] + 0 || absolute($h[2] - expected) > 1e-12 * (1 + absolute(expected))) {
      printf "FAIL: row %d (t_s = %s): height_m = %s, expected 0.001 x %s = %.17g\n",
             n_out, $t[2], $h[2], height_in[n_out], expected > "/dev/stderr"
      failed = 1; exit 1
    }
  }
  END {
    if (failed) exit 1
    if (n_in == 0 || n_out != n_in) {
      printf "FAIL: %d scaled rows for %d trajectory rows\n", n_out, n_in > "/dev/stderr"; exit 1
    }
    printf "ok: %d rows of height_m scaled by 0.001\n", n_out
  }
' "$flight_dir/trajectory.csv" "$scaled" || fail "the scaled trajectory is wrong: $scaled"

echo "PASS: installed SDK, built the plugin template against it and ran its pipeline"
