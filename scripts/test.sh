#!/usr/bin/env bash
# Fresh machine -> tests: installs the Debian packages, builds, runs the whole unit-test suite.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
cd build
ctest --output-on-failure -j"${CRACKSCAN_JOBS:-$(nproc)}" --timeout 600
