#!/usr/bin/env bash
# Kill-and-resume check (docs/reliability.md): one uninterrupted reference `crackscan run` on the
# demo scene, then N times: start the same run, SIGKILL it after a random (seeded) delay,
# `crackscan run --resume` it to the end, and compare the final outputs byte for byte with the
# reference (those of docs/results/determinism.md: cloud.ply, cloud.las, cracks.csv,
# cracks.geojson, cracks.json).
#
#   bash scripts/kill-resume.sh N [WORK_DIR]
#
# Every run (reference and trials) writes into the same folder WORK_DIR/run, so the run folder's
# own path that cracks.json names in its image references is the same; the reference outputs are
# kept in WORK_DIR/reference. Environment: CRACKSCAN (binary, default build/src/app/crackscan),
# KR_SEED (seed of the kill delays, default 1), KR_LATE (0-99: draw the delays from the last
# (100 - KR_LATE) % of the reference time only, to hit the short late stages; default 0), KR_SIM (a `crackscan simulate --preset demo`
# folder to reuse; simulated into WORK_DIR/sim when unset). Heavy: run it under the run lock,
#   flock /tmp/crackscan-run.lock bash scripts/kill-resume.sh 20 /work/runs/bad-recordings/kill-resume
# Prints "K of N identical" and exits 1 unless K = N.
set -euo pipefail
cd "$(dirname "$0")/.."
N="${1:?usage: kill-resume.sh N [WORK_DIR]}"
WORK="${2:-kill-resume}"
BIN="$(realpath "${CRACKSCAN:-build/src/app/crackscan}")"
SEED="${KR_SEED:-1}"
LATE="${KR_LATE:-0}"
export OMP_WAIT_POLICY="${OMP_WAIT_POLICY:-PASSIVE}"
FILES=(cloud.ply cloud.las cracks.csv cracks.geojson cracks.json)
mkdir -p "$WORK"
WORK="$(realpath "$WORK")"
LOG="$WORK/log"
mkdir -p "$LOG"

SIM="${KR_SIM:-$WORK/sim}"
if [[ ! -f "$SIM/recording.bag" ]]; then
  echo "simulating the demo scene into $SIM"
  "$BIN" simulate --preset demo --out "$SIM" >"$LOG/simulate.log" 2>&1
fi
# The demo's images are at 1/5 resolution: accept the views `crackscan demo` accepts, so that
# stations are measured and cracks.json has content.
CONFIG="$WORK/run.yaml"
printf 'measurement:\n  max_footprint_mm_per_px: 1.0\n' >"$CONFIG"
RUN=("$BIN" run --recording "$SIM/recording.bag" --calib "$SIM/calibration.yaml" --config "$CONFIG" --out "$WORK/run")

rm -rf "$WORK/run" "$WORK/reference"
t0=$(date +%s.%N)
"${RUN[@]}" >"$LOG/reference.log" 2>&1
t1=$(date +%s.%N)
REF_S=$(echo "$t1 - $t0" | bc)
mv "$WORK/run" "$WORK/reference"
echo "reference run: ${REF_S} s"

RANDOM=$SEED
identical=0
trial=0
attempt=0
# A run that finishes before its kill (the machine was faster than for the reference) is not a
# trial: it is reported and another delay is drawn, up to 3 N attempts.
while ((trial < N && attempt < 3 * N)); do
  attempt=$((attempt + 1))
  rm -rf "$WORK/run"
  # Delay uniform in [0.05 s (or KR_LATE % of the reference time), 0.95 x reference time) in ms
  # steps, from bash's seeded RANDOM.
  max_ms=$(echo "$REF_S * 950 / 1" | bc)
  min_ms=$(( LATE > 0 ? max_ms * LATE / 100 : 50 ))
  delay_ms=$(( min_ms + (RANDOM * 32768 + RANDOM) % (max_ms - min_ms) ))
  "${RUN[@]}" >"$LOG/attempt-$attempt.log" 2>&1 &
  pid=$!
  sleep "$(printf '%d.%03d' $((delay_ms / 1000)) $((delay_ms % 1000)))"
  if ! kill -KILL "$pid" 2>/dev/null; then
    wait "$pid" 2>/dev/null || true
    printf 'attempt %2d: run finished before the kill after %5.2f s; not counted\n' "$attempt" \
      "$(echo "$delay_ms / 1000" | bc -l)"
    continue
  fi
  wait "$pid" 2>/dev/null || true
  trial=$((trial + 1))
  # The last stage the interrupted run completed, from its manifest.
  last=$(python3 -c "import json,sys
try:
  s=json.load(open(sys.argv[1]))['stages']; print(s[-1]['stage'] if s else '-')
except Exception: print('-')" "$WORK/run/manifest.json" 2>/dev/null || echo "-")
  # The same command with --resume (a run killed before its first stage has no manifest yet).
  if ! "${RUN[@]}" --resume >"$LOG/resume-$trial.log" 2>&1; then
    echo "trial $trial: resume FAILED (log $LOG/resume-$trial.log)"
    continue
  fi
  from=$(grep -o "resuming from '[a-z]*'\|running from the start\|nothing to do" "$LOG/resume-$trial.log" | head -1 || true)
  diffs=""
  for f in "${FILES[@]}"; do
    cmp -s "$WORK/reference/$f" "$WORK/run/$f" || diffs="$diffs $f"
  done
  if [[ -z "$diffs" ]]; then
    identical=$((identical + 1))
    verdict="identical"
  else
    verdict="DIFFERENT:$diffs"
  fi
  printf 'trial %2d: SIGKILL after %5.2f s (last complete stage: %s), resume: %s -> %s\n' \
    "$trial" "$(echo "$delay_ms / 1000" | bc -l)" "$last" "${from:-?}" "$verdict"
done
echo "$identical of $trial identical ($N wanted, $attempt attempts)"
[[ "$identical" -eq "$N" ]]
