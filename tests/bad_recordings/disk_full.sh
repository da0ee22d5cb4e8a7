#!/usr/bin/env bash
# Disk full (docs/results/reliability.md): `crackscan run` into a small tmpfs (20 MB, 3/4 of a
# complete run's size and 4 MB less than it: full during the odometry, the middle stages, the
# last outputs) and under a file-size limit (`ulimit -f`:
# EFBIG, SIGXFSZ ignored). Each must fail with exit 1 and a message naming the file and the
# reason, leave no temporary file, and a `--resume` once there is space again must finish with
# outputs identical to an uninterrupted run (so nothing half-written was trusted).
#
#   bash disk_full.sh CRACKSCAN BAD_RECORDING_MAKE WORK_DIR
#
# The tmpfs part needs mount permission (root in a container that allows it); without it that
# part is skipped with a note and the ulimit part still runs (so the test never skips as a whole).
# BAD_RECORDING_MAKE is accepted for the same command line as run_catalogue.sh and not used.
set -uo pipefail
BIN="$(realpath "$1")"
# A folder per invocation (two ctest runs in one build tree must not share a mount point);
# removed at the end when everything passed.
mkdir -p "$3"
WORK="$(realpath "$3")/run-$$"
LOGS="$WORK/logs"
mkdir -p "$LOGS"
export OMP_WAIT_POLICY="${OMP_WAIT_POLICY:-PASSIVE}"
FILES=(cloud.ply cloud.las cracks.csv cracks.geojson cracks.json)
RUNDIR="$WORK/run"  # every run writes here (cracks.json names its folder)
failures=0

SIM="$WORK/sim"
rm -rf "$SIM"
"$BIN" simulate --preset demo --duration 4 --image-scale 0.1 --no-masks --out "$SIM" >"$LOGS/simulate.log" 2>&1 ||
  { echo "simulate failed: $LOGS/simulate.log"; exit 1; }
RUN=("$BIN" run --recording "$SIM/recording.bag" --calib "$SIM/calibration.yaml" --out "$RUNDIR")

cleanup() { if mountpoint -q "$RUNDIR" 2>/dev/null; then umount "$RUNDIR"; fi; }
trap cleanup EXIT
cleanup
rm -rf "$RUNDIR" "$WORK/reference"
"${RUN[@]}" >"$LOGS/reference.log" 2>&1 || { echo "reference run failed: $LOGS/reference.log"; exit 1; }
mv "$RUNDIR" "$WORK/reference"
TOTAL_MB="$(du -sm "$WORK/reference" | cut -f1)"  # a complete run folder (51 MB in 2026-12)

# after_failure NAME LOG RC: checks the failed run, then (with space again) resumes and compares.
after_failure() {
  local name="$1" log="$2" rc="$3" ok=1
  local msg
  msg="$(grep -E "No space left on device|File too large" "$log" | head -1 | sed -e 's/^\[[0-9-]* [0-9:.]*\] //')"
  if ((rc != 1)); then
    echo "FAIL $name: exit $rc (expected 1; >= 128 is a signal)"; ok=0
  elif [[ -z "$msg" ]] || ! grep -qE "$RUNDIR/[^ ]+: (write failed|cannot open)" <<<"$msg"; then
    echo "FAIL $name: no error naming the file and the reason ($log)"; ok=0
  fi
  local tmp
  tmp="$(find "$RUNDIR" -name '*.tmp.*' | head -3)"
  if [[ -n "$tmp" ]]; then echo "FAIL $name: temporary files left: $tmp"; ok=0; fi
  local done_stages
  done_stages="$(grep -o '"stage": "[a-z]*"' "$RUNDIR/manifest.json" 2>/dev/null | cut -d'"' -f4 | tr '\n' ' ')"
  echo "  $name: exit $rc: ${msg:-?}"
  echo "  $name: stages complete in manifest.json: ${done_stages:-none}"
  # Space again: --resume must finish with the reference's outputs.
  if [[ "$4" == tmpfs ]]; then mount -o remount,size=200m "$RUNDIR"; fi
  if ! "${RUN[@]}" --resume >"$LOGS/$name-resume.log" 2>&1; then
    echo "FAIL $name: --resume failed ($LOGS/$name-resume.log)"; ok=0
  else
    local from same=yes
    from="$(grep -o "resuming from '[a-z]*'\|running from the start" "$LOGS/$name-resume.log" | head -1)"
    for f in "${FILES[@]}"; do
      cmp -s "$WORK/reference/$f" "$RUNDIR/$f" || { echo "FAIL $name: $f differs after --resume"; ok=0; same=no; }
    done
    echo "  $name: --resume ($from): outputs identical to the uninterrupted run: $same"
  fi
  ((ok)) && echo "pass $name" || failures=$((failures + 1))
}

# 1. File-size limit (no mount needed): 20 MB per file; the odometry's map.pcd is larger.
rm -rf "$RUNDIR"
(ulimit -f 20480 && exec "${RUN[@]}") >"$LOGS/ulimit.log" 2>&1
after_failure ulimit-20MB "$LOGS/ulimit.log" $? ulimit

# 2. A full tmpfs at three sizes.
mkdir -p "$RUNDIR"
rm -rf "${RUNDIR:?}"/*
if mount -t tmpfs -o size=1m tmpfs "$RUNDIR" 2>"$LOGS/mount.log"; then
  umount "$RUNDIR"
  for size in 20 $((TOTAL_MB * 3 / 4)) $((TOTAL_MB - 4)); do
    rm -rf "${RUNDIR:?}"/*
    mount -t tmpfs -o "size=${size}m" tmpfs "$RUNDIR"
    "${RUN[@]}" >"$LOGS/tmpfs-$size.log" 2>&1
    after_failure "tmpfs-${size}MB" "$LOGS/tmpfs-$size.log" $? tmpfs
    umount "$RUNDIR"
  done
else
  echo "SKIP tmpfs part: mounting a tmpfs is not permitted here ($(head -1 "$LOGS/mount.log"))"
fi

echo "disk full: $failures failed"
cleanup
if ((failures == 0)); then rm -rf "$WORK"; else echo "logs: $LOGS"; fi
((failures == 0))
