#!/usr/bin/env bash
# Installs every Debian (bookworm) package that crackscan's build, tests and demo need.
# Idempotent: packages already present are skipped by apt.
set -euo pipefail
PACKAGES=(
  build-essential cmake ninja-build pkg-config git
  libeigen3-dev libopencv-dev libopencv-contrib-dev libpcl-dev
  libtorch-dev libceres-dev libyaml-cpp-dev libcli11-dev libspdlog-dev libfmt-dev
  nlohmann-json3-dev libtbb-dev librosbag-dev librosbag-storage-dev libroscpp-core-dev libsensor-msgs-dev libstd-msgs-dev
  libgtest-dev libgmock-dev libbenchmark-dev libqhull-dev python3
  libjs-three libdxflib-dev  # report viewer (three.js inlined at build time), crack-map DXF
  chromium python3-ezdxf snakemake  # tests: report in headless Chromium, DXF cross-check, campaign workflow
  python3-torch python3-torchvision  # tests: parity of the torchvision backbone import (seg_import_test)
)
missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#PACKAGES[@]} packages present"
  exit 0
fi
SUDO=""
[ "$(id -u)" -ne 0 ] && SUDO="sudo"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
