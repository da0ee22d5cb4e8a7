#!/usr/bin/env bash
# Fresh machine -> demo: installs the Debian packages, builds, runs `crackscan demo`.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
./build/src/app/crackscan demo --out "${1:-crackscan-demo}"
