#!/usr/bin/env bash
# Bad-recording catalogue (docs/results/reliability.md): simulates one small good recording,
# derives every bad case from it, runs `crackscan inspect` and `crackscan run` on each and checks
# the outcome: a clear error (non-zero exit, message naming the file / topic / field / time) or a warning
# naming what was skipped with the run going on; never a crash (signal exit, sanitizer report,
# uncaught exception) and never a silent change.
#
#   bash run_catalogue.sh CRACKSCAN BAD_RECORDING_MAKE WORK_DIR [CASE ...]
#
# Writes WORK_DIR/catalogue.md (case | step | expected | actual | command; paths relative to the
# invocation's folder WORK_DIR/run-<pid>) and exits 1 when a check fails. Cases are derived one at
# a time and deleted after their checks (a 4 s bag is 50 MB).
set -uo pipefail
BIN="$(realpath "$1")"
MAKE="$(realpath "$2")"
WORK="$3"
shift 3
ONLY=" $* "
# A folder per invocation (two ctest runs in one build tree must not share one); removed at the
# end when every check passed, kept for its logs otherwise. The table goes to WORK_DIR.
mkdir -p "$WORK"
BASE="$(realpath "$WORK")"
WORK="$BASE/run-$$"
LOGS="$WORK/logs"
CASES="$WORK/cases"
rm -rf "$LOGS" "$CASES"
mkdir -p "$LOGS" "$CASES"
TABLE="$BASE/catalogue.md.$$"
export OMP_WAIT_POLICY="${OMP_WAIT_POLICY:-PASSIVE}"
failures=0
checks=0

# The good recording: 4 s of the demo scene (1.1 s still, then walking), images at 1/10 of the
# rig's resolution; and the same as the simulator's folder output.
SIM="$WORK/sim"
SIMF="$WORK/sim-folder"
# Simulated afresh each time (about 2 s), so that the expected counts follow the simulator.
rm -rf "$SIM" "$SIMF"
"$BIN" simulate --preset demo --duration 4 --image-scale 0.1 --out "$SIM" >"$LOGS/simulate.log" 2>&1 ||
  { echo "simulate failed: $LOGS/simulate.log"; exit 1; }
"$BIN" simulate --preset demo --duration 4 --image-scale 0.1 --format folder --no-masks --out "$SIMF" \
  >"$LOGS/simulate-folder.log" 2>&1 || { echo "simulate --format folder failed: $LOGS/simulate-folder.log"; exit 1; }
GOOD="$SIM/recording.bag"
CALIB="$SIM/calibration.yaml"

echo "| case | step | expected | actual | command |" >"$TABLE"
echo "|---|---|---|---|---|" >>"$TABLE"

want() { [[ "$ONLY" == "  " || "$ONLY" == *" $1 "* ]]; }

# check CASE STEP EXPECT PATTERN [FORBID] -- COMMAND...
#   EXPECT: ok (exit 0) or error (exit 1, or CLI11's code for a bad command line). PATTERN: extended regex that the output must contain
#   ("" = none). FORBID: regex that must not appear ("" = none).
check() {
  local name="$1" step="$2" expect="$3" pattern="$4" forbid="$5"
  shift 5
  [[ "$1" == "--" ]] && shift
  local log="$LOGS/$name-$step.log"
  checks=$((checks + 1))
  timeout 300 "$@" >"$log" 2>&1
  local rc=$?
  local verdict="pass" why=""
  if ((rc >= 124)); then
    verdict="FAIL" why="crash or hang (exit $rc)"
  elif grep -qE "Sanitizer|runtime error:|terminate called|Segmentation fault|core dumped" "$log"; then
    verdict="FAIL" why="sanitizer report or abort"
  elif [[ "$expect" == ok && $rc -ne 0 ]]; then
    verdict="FAIL" why="exit $rc, expected 0"
  elif [[ "$expect" == error && $rc -eq 0 ]]; then
    verdict="FAIL" why="exit 0, expected an error"
  elif [[ -n "$pattern" ]] && ! grep -qE -- "$pattern" "$log"; then
    verdict="FAIL" why="no line matching /$pattern/"
  elif [[ -n "$forbid" ]] && grep -qE -- "$forbid" "$log"; then
    verdict="FAIL" why="unexpected: $(grep -E -- "$forbid" "$log" | head -1 | cut -c1-160)"
  fi
  # What the user sees: the first line matching the pattern (else the error / last line), made
  # relative to WORK.
  local seen
  if [[ -n "$pattern" ]]; then seen="$(grep -E -- "$pattern" "$log" | head -1)"; fi
  [[ -z "${seen:-}" ]] && seen="$(grep -E "\[error\]|error:" "$log" | head -1)"
  [[ -z "${seen:-}" ]] && seen="$(grep -v '%' "$log" | grep -E '\S' | tail -1)"
  seen="$(echo "$seen" | sed -e "s#$WORK/##g" -e 's/^\[[0-9-]* [0-9:.]*\] //' -e 's/|/\\|/g' | cut -c1-230)"
  local cmd
  cmd="$(echo "$*" | sed -e "s#$BIN#crackscan#g" -e "s#$WORK/##g")"
  local exp_text="$expect${pattern:+: /$pattern/}"
  exp_text="${exp_text//|/\\|}"
  echo "| $name | $step | $exp_text | exit $rc: $seen | \`$cmd\` |" >>"$TABLE"
  if [[ "$verdict" != pass ]]; then
    failures=$((failures + 1))
    echo "FAIL $name/$step: $why (log $log)"
  else
    echo "pass $name/$step (exit $rc)"
  fi
}

inspect() { check "$1" inspect "$2" "$3" "${4:-}" -- "$BIN" inspect --recording "$5"; }
# run CASE EXPECT PATTERN FORBID RECORDING TO [extra args]: `crackscan run --to TO` ("" = all stages).
run() {
  local name="$1" expect="$2" pattern="$3" forbid="$4" rec="$5" to="$6"
  shift 6
  local out="$CASES/run-$name"
  rm -rf "$out"
  check "$name" "run${to:+ --to $to}" "$expect" "$pattern" "$forbid" -- \
    "$BIN" run --recording "$rec" --calib "${RUN_CALIB:-$CALIB}" --out "$out" ${to:+--to "$to"} "$@"
  rm -rf "$out"
}
make_case() { "$MAKE" "$1" "$GOOD" "$2" >"$LOGS/make-$1.log" 2>&1 || { echo "FAIL make $1 ($LOGS/make-$1.log)"; failures=$((failures + 1)); }; }

# Reader warnings on good data teach users to ignore warnings.
READER_WARN="stamps not monotonic|duplicate stamp|skipped|dropped [0-9]+ points|gap of|reports in g"

if want good; then
  inspect good ok "skipped: 0 scans, 0 IMU samples, 0 images; dropped 0 non-finite points" "warning" "$GOOD"
  run good ok "\[8/8\] report done" "$READER_WARN" "$GOOD" ""
fi

if want truncated; then
  size=$(stat -c %s "$GOOD")
  RANDOM=22
  for k in $(seq 1 10); do
    off=$(( (RANDOM * 32768 + RANDOM) % size ))
    f="$CASES/cut-$k.bag"  # not named "truncated": the message must say it
    head -c "$off" "$GOOD" >"$f"
    inspect "truncated-$k@$off" error "cut-$k.bag: .*(truncated|not closed)" "" "$f"
    run "truncated-$k@$off" error "cut-$k.bag: .*(truncated|not closed)" "" "$f" odometry
    rm -f "$f"
  done
fi

if want no-index; then
  make_case no-index "$CASES/no-index.bag"
  inspect no-index error "no-index.bag: bag is truncated or was not closed \(no index\)" "" "$CASES/no-index.bag"
  run no-index error "no-index.bag: bag is truncated or was not closed \(no index\)" "" "$CASES/no-index.bag" odometry
  rm -f "$CASES/no-index.bag"
fi

# Topics: each error names the topic wanted and lists those present with their types.
for c in lidar-topic imu-wrong-type no-imu no-images no-lidar; do
  want "$c" || continue
  f="$CASES/$c.bag"
  make_case "$c" "$f"
  case "$c" in
    lidar-topic) p="topic /Pandar/XT32_M2X/pandar not found; topics present: .*/velodyne_points \[sensor_msgs/PointCloud2\]" ;;
    imu-wrong-type) p="topic /wit/imu has type sensor_msgs/Image, expected sensor_msgs/Imu" ;;
    no-imu) p="topic /wit/imu not found; topics present: " ;;
    no-images) p="topic /hikrobot_camera/rgb not found; topics present: " ;;
    no-lidar) p="topic /Pandar/XT32_M2X/pandar not found; topics present: " ;;
  esac
  inspect "$c" error "$p" "" "$f"
  run "$c" error "$p" "" "$f" keyframes
  rm -f "$f"
done

if want empty; then
  make_case empty "$CASES/empty.bag"
  inspect empty error "empty.bag: empty recording" "" "$CASES/empty.bag"
  run empty error "empty.bag: empty recording" "" "$CASES/empty.bag" odometry
  # An empty extractor folder: the parts are there, without any scan or sample.
  d="$CASES/empty-folder"
  mkdir -p "$d/lidar" "$d/images"
  head -1 "$SIMF/recording/imu.csv" >"$d/imu.csv"
  inspect empty-folder ok "warning: lidar/: no LiDAR scans" "" "$d"
  run empty-folder error "no LiDAR scans|lidar/" "" "$d" odometry
  rm -rf "$d"
fi

if want nan-points; then
  make_case nan-points "$CASES/nan-points.bag"
  inspect nan-points ok "dropped [0-9]+ non-finite points" "" "$CASES/nan-points.bag"
  run nan-points ok "scan at [0-9.]+: dropped [0-9]+ points with non-finite position or time" "" "$CASES/nan-points.bag" ""
  rm -f "$CASES/nan-points.bag"
fi

if want zero-points; then
  # Points at the origin (a driver's "no return") are inside the odometry's blind range
  # (odometry.blind_m, 0.5 m): dropped there, the map is unaffected.
  make_case zero-points "$CASES/zero-points.bag"
  run zero-points ok "\[3/8\] keyframes done" "" "$CASES/zero-points.bag" keyframes
  rm -f "$CASES/zero-points.bag"
fi

if want empty-sweep; then
  make_case empty-sweep "$CASES/empty-sweep.bag"
  inspect empty-sweep ok "scan at [0-9.]+: no points" "" "$CASES/empty-sweep.bag"
  run empty-sweep ok "scan at [0-9.]+: no points" "" "$CASES/empty-sweep.bag" keyframes
  rm -f "$CASES/empty-sweep.bag"
fi

if want duplicate-stamps; then
  make_case duplicate-stamps "$CASES/duplicate-stamps.bag"
  inspect duplicate-stamps ok "skipped: 10 scans, 114 IMU samples, 1 images" "" "$CASES/duplicate-stamps.bag"
  run duplicate-stamps ok "/Pandar/XT32_M2X/pandar: duplicate stamp [0-9.]+ dropped" "" "$CASES/duplicate-stamps.bag" ""
  rm -f "$CASES/duplicate-stamps.bag"
fi

if want out-of-order; then
  make_case out-of-order "$CASES/out-of-order.bag"
  inspect out-of-order ok "stamps not monotonic \([0-9.]+ after [0-9.]+, 0.100 s back\); sorted" "skipped: [1-9]" "$CASES/out-of-order.bag"
  run out-of-order ok "stamps not monotonic .*; sorted" "" "$CASES/out-of-order.bag" keyframes
  rm -f "$CASES/out-of-order.bag"
fi

if want jump-forward; then
  make_case jump-forward "$CASES/jump-forward.bag"
  inspect jump-forward ok "/wit/imu: gap of 2.005 s after" "" "$CASES/jump-forward.bag"
  run jump-forward ok "IMU gap\(s\), longest 2.005" "" "$CASES/jump-forward.bag" ""
  grep -q "trajectory is not trustworthy" "$LOGS/jump-forward-run.log" && echo "  (odometry flags the stretch after the jump)"
  rm -f "$CASES/jump-forward.bag"
fi

if want jump-backward; then
  make_case jump-backward "$CASES/jump-backward.bag"
  inspect jump-backward ok "stamps not monotonic \([0-9.]+ after [0-9.]+, 1.9[0-9]+ s back\); sorted" "" "$CASES/jump-backward.bag"
  run jump-backward ok "s back\); sorted" "" "$CASES/jump-backward.bag" keyframes
  rm -f "$CASES/jump-backward.bag"
fi

if want imu-gap; then
  make_case imu-gap "$CASES/imu-gap.bag"
  inspect imu-gap ok "/wit/imu: gap of 0.505 s after" "" "$CASES/imu-gap.bag"
  run imu-gap ok "2 IMU gap\(s\), longest 0.505" "" "$CASES/imu-gap.bag" keyframes
  rm -f "$CASES/imu-gap.bag"
fi

if want imu-in-g; then
  make_case imu-in-g "$CASES/imu-in-g.bag"
  inspect imu-in-g ok "mean \|linear_acceleration\| is [01].[0-9]+ m/s\^2 .* the IMU reports in g" "" "$CASES/imu-in-g.bag"
  run imu-in-g ok "accelerometer reports in g .*scaled to m/s\^2" "" "$CASES/imu-in-g.bag" keyframes
  rm -f "$CASES/imu-in-g.bag"
fi

if want image-size; then
  make_case image-size "$CASES/image-size.bag"
  run image-size error "image [0-9.]+ is 307x300 but the calibration .*calibration.yaml has camera.resolution 410x300 \(not a uniform scale\): calibration mismatch" "" "$CASES/image-size.bag" keyframes
  rm -f "$CASES/image-size.bag"
  make_case image-half "$CASES/image-half.bag"
  run image-half ok "images are 205x150, the calibration 410x300: intrinsics scaled" "" "$CASES/image-half.bag" keyframes
  rm -f "$CASES/image-half.bag"
fi

if want corrupt-jpeg; then
  # The simulator's folder output with three broken JPEGs: cut in half, empty, header overwritten.
  d="$CASES/corrupt-jpeg"
  cp -r "$SIMF/recording" "$d"
  mapfile -t imgs < <(ls "$d/images" | sort)
  f1="$d/images/${imgs[1]}" f2="$d/images/${imgs[3]}" f3="$d/images/${imgs[5]}"
  head -c $(($(stat -c %s "$f1") / 2)) "$f1" >"$f1.cut" && mv "$f1.cut" "$f1"
  : >"$f2"
  printf 'garbage-garbage-garbage' | dd of="$f3" bs=1 seek=2 conv=notrunc status=none
  inspect corrupt-jpeg ok "skipped: 0 scans, 0 IMU samples, 3 images" "" "$d"
  run corrupt-jpeg ok "images/${imgs[1]}: JPEG data cut off \(no end-of-image marker" "" "$d" keyframes
  rm -rf "$d"
fi

if want corrupt-png; then
  d="$CASES/corrupt-png"
  make_case folder-png "$d"
  mapfile -t imgs < <(ls "$d/images" | sort)
  f1="$d/images/${imgs[2]}" f2="$d/images/${imgs[4]}"
  head -c $(($(stat -c %s "$f1") / 2)) "$f1" >"$f1.cut" && mv "$f1.cut" "$f1"
  size2=$(stat -c %s "$f2")
  head -c 4000 /dev/urandom | dd of="$f2" bs=1 seek=$((size2 / 3)) conv=notrunc status=none
  inspect corrupt-png ok "skipped: 0 scans, 0 IMU samples, 2 images" "" "$d"
  run corrupt-png ok "images/${imgs[2]}: cannot decode PNG data" "" "$d" keyframes
  rm -rf "$d"
fi

if want dropped-frames; then
  make_case dropped-frames "$CASES/dropped-frames.bag"
  inspect dropped-frames ok "/hikrobot_camera/rgb: gap of 1.000 s after" "" "$CASES/dropped-frames.bag"
  run dropped-frames ok "\[8/8\] report done" "" "$CASES/dropped-frames.bag" ""
  rm -f "$CASES/dropped-frames.bag"
fi

if want compressed; then
  # The same recording with CompressedImage (JPEG): no warning either.
  make_case jpeg "$CASES/jpeg.bag"
  inspect compressed ok "/hikrobot_camera/rgb/compressed +sensor_msgs/CompressedImage" "warning" "$CASES/jpeg.bag"
  rm -f "$CASES/jpeg.bag"
fi

if want calib-nonortho; then
  # T_lidar_camera's first element x 1.2.
  awk 'f==1 { sub(/\[-?[0-9.]+/, sprintf("[%.9f", substr($2, 2) * 1.2)); f=2 } /^T_lidar_camera:/ { f=1 } { print }' \
    "$CALIB" >"$CASES/calib-nonortho.yaml"
  RUN_CALIB="$CASES/calib-nonortho.yaml" run calib-nonortho error "calib-nonortho.yaml: field 'T_lidar_camera' rotation is not orthonormal" "" "$GOOD" odometry
fi

if want calib-other-rig; then
  # Another rig's camera mounting: turned 180 deg about the LiDAR's z axis and 25 cm to the side
  # (a valid rigid transform, but not this rig's).
  awk -v OFMT=%.12g -v CONVFMT=%.12g 'f>=1 && f<=2 { gsub(/[\[\]]/, ""); split($0, v, /, */); sub(/^ *- */, "", v[1]);
         printf "  - [%s, %s, %s, %s]\n", -v[1], -v[2], -v[3], (f==1 ? v[4] + 0.25 : v[4]); f++; next }
       /^T_lidar_camera:/ { f=1 } { print }' "$CALIB" >"$CASES/calib-other-rig.yaml"
  RUN_CALIB="$CASES/calib-other-rig.yaml" run calib-other-rig error "none of the [0-9]+ map points lies in a camera view .*check T_lidar_camera in .*calib-other-rig.yaml" "" "$GOOD" cleaning
fi

if want sim-folder; then
  # The simulator's own folder output: read without any warning.
  inspect sim-folder ok "skipped: 0 scans, 0 IMU samples, 0 images; dropped 0 non-finite points" "warning" "$SIMF/recording"
  run sim-folder ok "\[3/8\] keyframes done" "$READER_WARN" "$SIMF/recording" keyframes
fi

if want trajectory-half; then
  # A handed-in trajectory (the true T_world_imu) that ends half-way.
  first=$(awk '!/^#/ { print $1; exit }' "$SIM/gt_body.tum")
  awk -v t0="$first" '/^#/ || $1 < t0 + 2.0' "$SIM/gt_body.tum" >"$CASES/trajectory-half.tum"
  run trajectory-half ok "[0-9]+ of [0-9]+ images lie outside the trajectory's time range and are skipped" "" "$GOOD" "" \
    --trajectory "$CASES/trajectory-half.tum"
  grep -q "LiDAR points outside the handed-in trajectory's time range were dropped" "$LOGS/trajectory-half-run.log" ||
    { echo "FAIL trajectory-half: no warning about the LiDAR points dropped"; failures=$((failures + 1)); }
fi

if want resume; then
  # An interrupted run (here: stopped after the keyframes) and --resume; a folder left by an
  # interrupted stage is not trusted by --from.
  out="$CASES/run-resume"
  rm -rf "$out"
  "$BIN" run --recording "$GOOD" --calib "$CALIB" --out "$out" --to keyframes >"$LOGS/resume-first.log" 2>&1
  check resume "run --resume" ok "--resume: stages up to 'keyframes' complete; resuming from 'segmentation'" "" -- \
    "$BIN" run --out "$out" --resume
  check resume "run --resume, complete" ok "--resume: every stage up to 'report' is complete" "" -- \
    "$BIN" run --out "$out" --resume
  cp "$CALIB" "$CASES/other-calibration.yaml"
  check resume "run --resume --calib other" error "--resume: --calib '.*other-calibration.yaml' differs from the interrupted run's" "" -- \
    "$BIN" run --out "$out" --resume --calib "$CASES/other-calibration.yaml"
  check resume "run --resume --from" error "--resume and --from exclude each other" "" -- \
    "$BIN" run --out "$out" --resume --from cleaning
  rm -rf "$out"
  "$BIN" run --recording "$GOOD" --calib "$CALIB" --out "$out" --to keyframes >"$LOGS/resume-second.log" 2>&1
  mkdir -p "$out/05-refinement/masks"  # as left by a refinement stage that was killed
  check resume "run --from fusion" error "05-refinement/masks is from an incomplete run of stage 'refinement'" "" -- \
    "$BIN" run --recording "$GOOD" --calib "$CALIB" --out "$out" --from fusion
  rm -rf "$out"
fi

mv "$TABLE" "$BASE/catalogue.md"
echo "$checks checks, $failures failed; table: $BASE/catalogue.md"
if ((failures == 0)); then rm -rf "$WORK"; else echo "logs: $LOGS"; fi
((failures == 0))
