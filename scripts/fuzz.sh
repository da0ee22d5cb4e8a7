#!/usr/bin/env bash
# Fuzzes crackscan's readers of outside data with libFuzzer + ASan/UBSan (docs/fuzzing.md).
#   scripts/fuzz.sh SECONDS [TARGET...]      (default: every target but options_fuzz)
# Configures and builds build-fuzz/ (clang, -DCRACKSCAN_FUZZ=ON, no LibTorch, tests or benchmarks),
# makes the corpora (fuzz/seeds/, files written by crackscan's writers, configs/, excerpts of
# ../shared/data), runs each target for SECONDS and prints per target: executions, CPU seconds,
# crashes found (inputs kept under build-fuzz/artifacts/<target>/).
# Environment: CRACKSCAN_FUZZ_BUILD_DIR (build-fuzz), CRACKSCAN_JOBS (nproc), CRACKSCAN_FUZZ_NICE
# (10), CRACKSCAN_FUZZ_MAX_LEN (65536 bytes), CRACKSCAN_BUILD_LOCK (a file to flock around the
# build, e.g. on a shared machine), CRACKSCAN_SHARED_DIR (../shared).
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)
if [ $# -lt 1 ] || ! [[ "$1" =~ ^[0-9]+$ ]]; then
  echo "usage: scripts/fuzz.sh SECONDS [TARGET...]" >&2
  exit 2
fi
SECS=$1
shift
ALL_TARGETS=(pcd_fuzz ply_fuzz tum_fuzz imu_csv_fuzz calibration_fuzz kalibr_fuzz scene_fuzz bag_fuzz las_fuzz)
TARGETS=("$@")
[ ${#TARGETS[@]} -eq 0 ] && TARGETS=("${ALL_TARGETS[@]}")
BUILD=${CRACKSCAN_FUZZ_BUILD_DIR:-build-fuzz}
JOBS=${CRACKSCAN_JOBS:-$(nproc)}
NICE=${CRACKSCAN_FUZZ_NICE:-10}
MAX_LEN=${CRACKSCAN_FUZZ_MAX_LEN:-65536}
SHARED=${CRACKSCAN_SHARED_DIR:-$ROOT/../shared}

# clang is a developer tool, not in install-deps.sh.
if ! command -v clang++ >/dev/null; then
  SUDO=""
  [ "$(id -u)" -ne 0 ] && SUDO=sudo
  $SUDO apt-get install -y --no-install-recommends clang
fi

locked() {
  if [ -n "${CRACKSCAN_BUILD_LOCK:-}" ]; then flock "$CRACKSCAN_BUILD_LOCK" "$@"; else "$@"; fi
}
if [ ! -f "$BUILD/CMakeCache.txt" ]; then
  locked cmake -S . -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_FLAGS="-O1 -g" \
    -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ -DCRACKSCAN_FUZZ=ON \
    -DCRACKSCAN_WITH_TORCH=OFF -DCRACKSCAN_BUILD_TESTS=OFF -DCRACKSCAN_BUILD_BENCHMARKS=OFF \
    -DCRACKSCAN_REPORT_VIEWER=OFF -DPython3_EXECUTABLE=/usr/bin/python3
fi
locked nice -n "$NICE" ninja -C "$BUILD" -j"$JOBS" fuzz_make_seeds "${TARGETS[@]}"

# Corpora: build-fuzz/corpus/<target> grows across runs; seeds are read from the other folders.
SEEDS="$BUILD/seeds"
rm -rf "$SEEDS"
mkdir -p "$SEEDS"
ASAN_OPTIONS=detect_leaks=0 "$BUILD/fuzz/fuzz_make_seeds" "$SEEDS/written" >/dev/null
add() {  # add TARGET FILE...: copies files into the target's extra seed folder
  local t=$1; shift
  mkdir -p "$SEEDS/extra/$t"
  for f in "$@"; do [ -f "$f" ] && cp "$f" "$SEEDS/extra/$t/$(echo "${f#$ROOT/}" | tr '/' '_')"; done
  return 0
}
add calibration_fuzz configs/calibration/*.yaml
add kalibr_fuzz fuzz/seeds/calibration_fuzz/*
add calibration_fuzz fuzz/seeds/kalibr_fuzz/*
add scene_fuzz configs/scenes/*.yaml configs/scenes/family/*.yaml
add options_fuzz configs/examples/*.yaml
if [ -d "$SHARED/data" ]; then
  # Real clouds: ascii ones cut to 16 points (header kept), others as they are (libFuzzer reads
  # at most MAX_LEN bytes of each).
  while IFS= read -r -d '' f; do
    name=$(echo "${f#$SHARED/}" | tr '/' '_')
    mkdir -p "$SEEDS/extra/pcd_fuzz"
    if grep -a -m1 -q '^DATA ascii' "$f"; then
      awk 'BEGIN{n=-1} /^DATA/{print; n=0; next} n<0{ if ($1=="WIDTH"||$1=="POINTS") print $1, 16; else print; next } n<16{print; n++}' \
        "$f" >"$SEEDS/extra/pcd_fuzz/$name"
    else
      cp "$f" "$SEEDS/extra/pcd_fuzz/$name"
    fi
  done < <(find "$SHARED/data" -name '*.pcd' -size -8M -print0 2>/dev/null | head -z -n 8)
fi

ARTIFACTS="$BUILD/artifacts"
LOGS="$BUILD/logs"
mkdir -p "$ARTIFACTS" "$LOGS"
export CRACKSCAN_FUZZ_TMP="${TMPDIR:-/tmp}/crackscan-fuzz.$$"
[ -d /dev/shm ] && CRACKSCAN_FUZZ_TMP="/dev/shm/crackscan-fuzz.$$"
mkdir -p "$CRACKSCAN_FUZZ_TMP"
trap 'rm -rf "$CRACKSCAN_FUZZ_TMP"' EXIT
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:allocator_may_return_null=0}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}

printf '%-18s %12s %10s %8s  %s\n' target executions cpu_s crashes artifacts
status=0
for t in "${TARGETS[@]}"; do
  bin="$BUILD/fuzz/$t"
  corpus="$BUILD/corpus/$t"
  mkdir -p "$corpus" "$ARTIFACTS/$t"
  dirs=("$corpus")
  for d in "fuzz/seeds/$t" "$SEEDS/written/$t" "$SEEDS/extra/$t"; do [ -d "$d" ] && dirs+=("$d"); done
  before=$(find "$ARTIFACTS/$t" -type f | wc -l)
  log="$LOGS/$t.log"
  /usr/bin/time -f '%U %S' -o "$LOGS/$t.time" nice -n "$NICE" "$bin" -max_total_time="$SECS" \
    -rss_limit_mb=2048 -timeout=10 -max_len="$MAX_LEN" -print_final_stats=1 \
    -artifact_prefix="$ARTIFACTS/$t/" "${dirs[@]}" >"$log" 2>&1 || true
  execs=$(grep -a -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' | tail -1)
  cpu=$(awk 'END{printf "%.0f", $1 + $2}' "$LOGS/$t.time" 2>/dev/null || echo "?")
  after=$(find "$ARTIFACTS/$t" -type f | wc -l)
  found=$((after - before))
  [ "$found" -gt 0 ] && status=1
  printf '%-18s %12s %10s %8s  %s\n' "$t" "${execs:-?}" "$cpu" "$found" "$ARTIFACTS/$t/ (log $log)"
done
exit $status
