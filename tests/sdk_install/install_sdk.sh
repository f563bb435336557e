#!/bin/sh
# install_sdk.sh BUILD_DIR PREFIX CMAKE
#
# The shared fixture of the out-of-tree tests: installs BUILD_DIR into PREFIX the way a user
# would (cmake --install) and checks that the package, the headers, the host and the in-tree
# plugins are there and that the installed host finds its installed plugins.
set -u

if [ $# -ne 3 ]; then
  echo "usage: $0 BUILD_DIR PREFIX CMAKE" >&2
  exit 2
fi
build_dir=$1
prefix=$2
cmake=$3
log_dir=$(dirname "$prefix")

. "$(dirname "$0")/common.sh"

rm -rf "$prefix"
mkdir -p "$log_dir" || fail "cannot create $log_dir"

echo "== cmake --install $build_dir --prefix $prefix"
"$cmake" --install "$build_dir" --prefix "$prefix" >"$log_dir/install.log" 2>&1 ||
  fail "installing the build tree failed (is everything built?)" "$log_dir/install.log"
config=$(find "$prefix" -path '*/cmake/Larmor/LarmorConfig.cmake' | head -n 1)
[ -n "$config" ] || fail "no lib*/cmake/Larmor/LarmorConfig.cmake under $prefix"
package_dir=$(dirname "$config")
for file in LarmorConfigVersion.cmake LarmorTargets.cmake LarmorPlugin.cmake; do
  [ -f "$package_dir/$file" ] || fail "the installed package lacks $package_dir/$file"
done
for header in sdk.hpp geo/earth_rotation.hpp geo/sun.hpp geo/fieldmodel.hpp physics/cone.hpp \
  stats.hpp; do
  [ -f "$prefix/include/larmor/$header" ] || fail "the SDK header larmor/$header was not installed"
done
[ -x "$prefix/bin/larmor" ] || fail "the larmor host was not installed in $prefix/bin"
for plugin in telemetry magnetometer fieldmodels; do
  find "$prefix" -name "larmor_$plugin.so" | grep -q . ||
    fail "the $plugin plugin was not installed under $prefix"
done
"$prefix/bin/larmor" plugins -v >"$log_dir/plugins.log" 2>&1 ||
  fail "the installed larmor cannot list its plugins" "$log_dir/plugins.log"
installed_plugin_dir=$(dirname "$(find "$prefix" -name larmor_telemetry.so | head -n 1)")
grep -q '^telemetry\.flight_folder' "$log_dir/plugins.log" ||
  fail "the installed larmor does not search its installed plugin folder $installed_plugin_dir" \
    "$log_dir/plugins.log"
grep -q '^fieldmodels\.file' "$log_dir/plugins.log" ||
  fail "the installed larmor has no fieldmodels.file" "$log_dir/plugins.log"
echo "PASS: installed the SDK, the host and the plugins into $prefix"
