#!/usr/bin/env bash
# Fresh machine -> demo: installs the Debian packages, builds, runs `crackscan demo`.
set -euo pipefail
cd "$(dirname "$0")/.."
# LibTorch's OpenMP busy-waits by default, which is many times slower on a shared 2-core machine.
export OMP_WAIT_POLICY="${OMP_WAIT_POLICY:-PASSIVE}"
bash scripts/install-deps.sh
bash scripts/build.sh
./build/src/app/crackscan demo --out "${1:-crackscan-demo}"
