#!/usr/bin/env bash
# Configures and builds crackscan into ./build (Release). Used by demo.sh, test.sh and CI.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR="${CRACKSCAN_BUILD_DIR:-build}"
GENERATOR=()
command -v ninja >/dev/null && GENERATOR=(-G Ninja)
if [ ! -f "$BUILD_DIR/CMakeCache.txt" ]; then
  cmake -S . -B "$BUILD_DIR" "${GENERATOR[@]}" -DCMAKE_BUILD_TYPE=Release \
    -DPython3_EXECUTABLE=/usr/bin/python3 ${CRACKSCAN_CMAKE_ARGS:-}
fi
cmake --build "$BUILD_DIR" -j"${CRACKSCAN_JOBS:-$(nproc)}"
