#!/usr/bin/env bash
# Installs the Debian 12 packages Larmor builds against, when any is missing.
set -euo pipefail
packages=(
  cmake g++ make pkg-config
  libeigen3-dev libgeographiclib-dev libceres-dev libopencv-dev libyaml-cpp-dev liberfa-dev
  libboost-dev libfmt-dev libcli11-dev nlohmann-json3-dev libssl-dev
  libgtest-dev libbenchmark-dev
  casacore-dev casacore-data-igrf morse-simulator-data acm
  xplanet libcfitsio-dev
  libplplot-dev plplot-driver-cairo fonts-dejavu-core
  chromium
)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]} == 0)); then
  exit 0
fi
echo "installing: ${missing[*]}"
if [[ $(id -u) -ne 0 ]]; then
  sudo=sudo
else
  sudo=
fi
$sudo apt-get update -qq
DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
