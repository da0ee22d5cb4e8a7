#!/usr/bin/env bash
# Fresh machine -> tests: installs the Debian packages, builds, runs the whole unit-test suite.
set -euo pipefail
cd "$(dirname "$0")/.."
# LibTorch's OpenMP busy-waits by default, which is many times slower on a shared 2-core machine.
export OMP_WAIT_POLICY="${OMP_WAIT_POLICY:-PASSIVE}"
bash scripts/install-deps.sh
bash scripts/build.sh
cd build
ctest --output-on-failure -j"${CRACKSCAN_JOBS:-$(nproc)}" --timeout 600
