#!/usr/bin/env bash
# Fuzzes crackscan's readers of outside data with libFuzzer + ASan/UBSan (docs/fuzzing.md).
#   scripts/fuzz.sh SECONDS [TARGET...]      (default: every target but options_fuzz)
# Configures and builds build-fuzz/ (clang, -DCRACKSCAN_FUZZ=ON, LibTorch for the checkpoint and
# model readers, no tests or benchmarks), makes the corpora (fuzz/seeds/, files written by
# crackscan's writers, configs/, models/, excerpts of ../shared/data), runs each target for SECONDS
# and prints per target: executions, CPU seconds, crashes found (inputs kept under
# build-fuzz/artifacts/<target>/).
# Environment: CRACKSCAN_FUZZ_BUILD_DIR (build-fuzz), CRACKSCAN_FUZZ_TORCH (ON; OFF: configure
# without LibTorch and leave out its targets), CRACKSCAN_JOBS (nproc), CRACKSCAN_FUZZ_NICE (10),
# CRACKSCAN_FUZZ_MAX_LEN (65536 bytes), CRACKSCAN_FUZZ_PARALLEL (1: one target after the other;
# N: N at a time), CRACKSCAN_FUZZ_NO_BUILD (1: run the binaries as built), CRACKSCAN_BUILD_LOCK (a file to flock around the build, e.g. on a shared
# machine), CRACKSCAN_SHARED_DIR (../shared).
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)
if [ $# -lt 1 ] || ! [[ "$1" =~ ^[0-9]+$ ]]; then
  echo "usage: scripts/fuzz.sh SECONDS [TARGET...]" >&2
  exit 2
fi
SECS=$1
shift
BUILD=${CRACKSCAN_FUZZ_BUILD_DIR:-build-fuzz}
TORCH=${CRACKSCAN_FUZZ_TORCH:-ON}
JOBS=${CRACKSCAN_JOBS:-$(nproc)}
NICE=${CRACKSCAN_FUZZ_NICE:-10}
MAX_LEN=${CRACKSCAN_FUZZ_MAX_LEN:-65536}
PARALLEL=${CRACKSCAN_FUZZ_PARALLEL:-1}
SHARED=${CRACKSCAN_SHARED_DIR:-$ROOT/../shared}
# options_fuzz (crackscan_pipeline: every stage library built with the sanitizers) only when named.
ALL_TARGETS=(pcd_fuzz ply_fuzz tum_fuzz imu_csv_fuzz calibration_fuzz kalibr_fuzz scene_fuzz bag_fuzz
             las_fuzz)
TORCH_TARGETS=(checkpoint_fuzz pickle_fuzz model_json_fuzz)
[ "$TORCH" = ON ] && ALL_TARGETS+=("${TORCH_TARGETS[@]}")
TARGETS=("$@")
[ ${#TARGETS[@]} -eq 0 ] && TARGETS=("${ALL_TARGETS[@]}")
# The seed makers of the targets asked for (fuzz_make_torch_seeds needs LibTorch).
SEED_MAKERS=()
for t in "${TARGETS[@]}"; do
  m=fuzz_make_seeds
  [[ " ${TORCH_TARGETS[*]} " == *" $t "* ]] && m=fuzz_make_torch_seeds
  [[ " ${SEED_MAKERS[*]-} " == *" $m "* ]] || SEED_MAKERS+=("$m")
done

# clang is a developer tool, not in install-deps.sh.
if ! command -v clang++ >/dev/null; then
  SUDO=""
  [ "$(id -u)" -ne 0 ] && SUDO=sudo
  $SUDO apt-get install -y --no-install-recommends clang
fi

locked() {
  if [ -n "${CRACKSCAN_BUILD_LOCK:-}" ]; then flock "$CRACKSCAN_BUILD_LOCK" "$@"; else "$@"; fi
}
# Configured once; again when CRACKSCAN_FUZZ_TORCH differs from the cached CRACKSCAN_WITH_TORCH.
if [ "${CRACKSCAN_FUZZ_NO_BUILD:-0}" != 1 ] &&
   ! grep -q "^CRACKSCAN_WITH_TORCH:BOOL=$TORCH\$" "$BUILD/CMakeCache.txt" 2>/dev/null; then
  locked cmake -S . -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_FLAGS="-O1 -g" \
    -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ -DCRACKSCAN_FUZZ=ON \
    -DCRACKSCAN_WITH_TORCH="$TORCH" -DCRACKSCAN_BUILD_TESTS=OFF -DCRACKSCAN_BUILD_BENCHMARKS=OFF \
    -DCRACKSCAN_REPORT_VIEWER=OFF -DPython3_EXECUTABLE=/usr/bin/python3
fi
[ "${CRACKSCAN_FUZZ_NO_BUILD:-0}" = 1 ] ||
  locked nice -n "$NICE" ninja -C "$BUILD" -j"$JOBS" "${SEED_MAKERS[@]}" "${TARGETS[@]}"

export CRACKSCAN_FUZZ_TMP="${TMPDIR:-/tmp}/crackscan-fuzz.$$"
[ -d /dev/shm ] && CRACKSCAN_FUZZ_TMP="/dev/shm/crackscan-fuzz.$$"
mkdir -p "$CRACKSCAN_FUZZ_TMP"
trap 'rm -rf "$CRACKSCAN_FUZZ_TMP"' EXIT

# Corpora: build-fuzz/corpus/<target> grows across runs; the seeds are made afresh for each run
# in the scratch folder (runs side by side do not share them) and only read.
SEEDS="$CRACKSCAN_FUZZ_TMP/seeds"
mkdir -p "$SEEDS"
for m in "${SEED_MAKERS[@]}"; do ASAN_OPTIONS=detect_leaks=0 "$BUILD/fuzz/$m" "$SEEDS/written" >/dev/null; done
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
add model_json_fuzz models/*.json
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

export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:allocator_may_return_null=0}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}

ARTIFACTS="$BUILD/artifacts"
LOGS="$BUILD/logs"
run_target() {  # run_target TARGET: fuzzes it, writes its row to build-fuzz/logs/TARGET.row
  local t=$1 d before after execs cpu
  local corpus="$BUILD/corpus/$t"
  mkdir -p "$corpus" "$ARTIFACTS/$t" "$LOGS"
  local dirs=("$corpus")
  for d in "fuzz/seeds/$t" "$SEEDS/written/$t" "$SEEDS/extra/$t"; do [ -d "$d" ] && dirs+=("$d"); done
  before=$(find "$ARTIFACTS/$t" -type f | wc -l)
  /usr/bin/time -f '%U %S' -o "$LOGS/$t.time" nice -n "$NICE" "$BUILD/fuzz/$t" -max_total_time="$SECS" \
    -rss_limit_mb=2048 -timeout=10 -max_len="$MAX_LEN" -print_final_stats=1 \
    -artifact_prefix="$ARTIFACTS/$t/" "${dirs[@]}" >"$LOGS/$t.log" 2>&1 || true
  execs=$(grep -a -o 'stat::number_of_executed_units: *[0-9]*' "$LOGS/$t.log" | grep -o '[0-9]*$' | tail -1)
  cpu=$(awk 'END{printf "%.0f", $1 + $2}' "$LOGS/$t.time" 2>/dev/null || echo "?")
  after=$(find "$ARTIFACTS/$t" -type f | wc -l)
  printf '%-18s %12s %10s %8s  %s\n' "$t" "${execs:-?}" "$cpu" "$((after - before))" \
    "$ARTIFACTS/$t/ (log $LOGS/$t.log)" >"$LOGS/$t.row"
}

printf '%-18s %12s %10s %8s  %s\n' target executions cpu_s crashes artifacts
running=0
for t in "${TARGETS[@]}"; do
  rm -f "$LOGS/$t.row"
  run_target "$t" &
  running=$((running + 1))
  if [ "$running" -ge "$PARALLEL" ]; then
    wait -n || true
    running=$((running - 1))
  fi
done
wait
status=0
for t in "${TARGETS[@]}"; do
  if [ -f "$LOGS/$t.row" ]; then
    cat "$LOGS/$t.row"
    [ "$(awk '{print $4}' "$LOGS/$t.row")" != "0" ] && status=1
  else
    printf '%-18s %12s %10s %8s  %s\n' "$t" "?" "?" "?" "no result"
    status=1
  fi
done
exit $status
