#!/usr/bin/env bash
# crackscan odometry and the peer FAST-LIO2 side by side on the same simulated recordings.
#
#   bench/peers/compare.sh OUT_ROOT WS SIM_DIR [SIM_DIR ...]
#
# WS = a FAST-LIO2 catkin workspace built by `bench/peers/fastlio2.sh setup FAST_LIO_SRC WS`.
# For each SIM_DIR (a `crackscan simulate` folder: recording.bag, calibration.yaml, gt_body.tum):
#   1. crackscan: `crackscan odometry` with the odometry options `crackscan run` uses
#      (`crackscan run --print-config`: its `odometry:` section = lio::closeRangeOptions()),
#      `--no-dense` (the dense map does not change the trajectory), then
#      `crackscan eval trajectory --align se3` of trajectory_lidar.tum (T_world_imu at each scan end);
#   2. FAST-LIO2 through `fastlio2.sh run` (settings "default" and "fine").
# Prints a markdown table on stdout and writes it to OUT_ROOT/table.md (rows also in rows.jsonl).
# Timings: crackscan's per-scan wall time (median over updated scans, both TBB threads) and its CPU
# time per scan (median); FAST-LIO2's own per-scan time from its time log (single-threaded build on
# <= 3 cores). Environment: CRACKSCAN, RATE, NICE as in fastlio2.sh; SKIP_FASTLIO=1 / SKIP_CRACKSCAN=1
# re-use earlier results in OUT_ROOT.
set -euo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
REPO="$(cd "$HERE/../.." && pwd)"
export CRACKSCAN="${CRACKSCAN:-$REPO/build/src/app/crackscan}"
NICE="${NICE:-15}"
N="nice -n $NICE"
export PATH="/usr/bin:/bin:$PATH"  # system Python (rospy, rosbag, yaml) first

[[ $# -ge 3 ]] || { sed -n '2,19p' "$0" | sed 's/^# \{0,1\}//'; exit 2; }
root="$1" ws="$2"; shift 2
mkdir -p "$root"; root="$(realpath "$root")"
[[ -x "$CRACKSCAN" ]] || { echo "compare.sh: no crackscan binary at $CRACKSCAN" >&2; exit 1; }

# The pipeline's odometry options, as `crackscan run` uses them (`crackscan odometry --config` reads
# the odometry: section of a pipeline YAML). Without a working `run --print-config`, fall back to
# the assignments in lio::closeRangeOptions() (src/lio/options.cc) on top of LioOptions{}, which is
# what loadLioOptions starts from: the same options.
if "$CRACKSCAN" run --print-config >"$root/pipeline-config.yaml" 2>"$root/print-config.log" &&
   grep -q '^odometry:' "$root/pipeline-config.yaml"; then
  echo "[compare] odometry options: crackscan run --print-config" >&2
else
  echo "[compare] 'crackscan run --print-config' failed ($(tail -1 "$root/print-config.log")):" \
       "odometry options from lio::closeRangeOptions() in src/lio/options.cc" >&2
  { echo "# lio::closeRangeOptions() (src/lio/options.cc), over LioOptions{} defaults"; echo "odometry:"
    sed -n '/^LioOptions closeRangeOptions() {/,/return o;/p' "$REPO/src/lio/options.cc" |
      sed -n 's/^ *o\.\([a-z_0-9]*\) = \(.*\);.*$/  \1: \2/p'; } >"$root/pipeline-config.yaml"
  [[ $(grep -c ': ' "$root/pipeline-config.yaml") -ge 3 ]] || { echo "compare.sh: cannot read closeRangeOptions()" >&2; exit 1; }
fi
cat "$root/pipeline-config.yaml" >&2

: >"$root/rows.jsonl"
for sim in "$@"; do
  sim="$(realpath "$sim")"
  name="$(basename "$sim")"
  out="$root/$name"
  mkdir -p "$out/crackscan"
  if [[ "${SKIP_CRACKSCAN:-0}" != 1 || ! -f "$out/crackscan/ate.json" ]]; then
    echo "[compare] $name: crackscan odometry" >&2
    $N "$CRACKSCAN" odometry --recording "$sim/recording.bag" --calib "$sim/calibration.yaml" \
        --out "$out/crackscan" --config "$root/pipeline-config.yaml" --no-dense --json \
        >"$out/crackscan/run.json" 2>"$out/crackscan/run.log"
    $N "$CRACKSCAN" eval trajectory --est "$out/crackscan/trajectory_lidar.tum" --gt "$sim/gt_body.tum" \
        --align se3 --json >"$out/crackscan/ate.json"
  fi
  if [[ "${SKIP_FASTLIO:-0}" != 1 || ! -f "$out/fastlio2/fine/summary.json" ]]; then
    echo "[compare] $name: FAST-LIO2" >&2
    "$HERE/fastlio2.sh" run "$sim" "$out/fastlio2" "$ws" >&2
  fi
  python3 - "$out" "$name" >>"$root/rows.jsonl" <<'EOF'
import csv, json, os, statistics, sys
out, name = sys.argv[1:3]
def load(p):
    try:
        return json.load(open(p))
    except (OSError, ValueError):
        return {}
ate = load(os.path.join(out, "crackscan", "ate.json"))
run = load(os.path.join(out, "crackscan", "run.json"))
cpu = []
try:
    for r in csv.DictReader(open(os.path.join(out, "crackscan", "scans.csv"))):
        if r.get("status") in ("updated", "kUpdated", "1", "ok"):
            cpu.append(float(r["cpu_ms"]))
    if not cpu:  # status spelled differently: take every scan with a time
        cpu = [float(r["cpu_ms"]) for r in csv.DictReader(open(os.path.join(out, "crackscan", "scans.csv")))]
except (OSError, KeyError, ValueError):
    pass
row = {"scene": name,
       "crackscan_ate_mm": 1e3 * ate["ate_rmse_m"] if "ate_rmse_m" in ate else None,
       "crackscan_ms_wall_median": run.get("median_ms_per_updated_scan"),
       "crackscan_ms_cpu_median": statistics.median(cpu) if cpu else None,
       "crackscan_scans": run.get("scans_in")}
for s in ("default", "fine"):
    f = load(os.path.join(out, "fastlio2", s, "summary.json"))
    row["fastlio2_%s_ate_mm" % s] = f.get("ate_rmse_mm")
    row["fastlio2_%s_ms_median" % s] = f.get("ms_per_scan_median")
    row["fastlio2_%s_poses" % s] = f.get("poses")
print(json.dumps(row))
EOF
done

python3 - "$root/rows.jsonl" >"$root/table.md" <<'EOF'
import json, sys
rows = [json.loads(l) for l in open(sys.argv[1]) if l.strip()]
f = lambda x, d=2: "n/a" if x is None else ("%.*f" % (d, x))
print("| scene | crackscan ATE [mm] | crackscan ms/scan (wall, 2 threads / CPU) | FAST-LIO2 ATE [mm], defaults (filter 4, 0.5 m) | FAST-LIO2 ATE [mm], filter 2, 0.2 m | FAST-LIO2 ms/scan (defaults / fine) |")
print("|---|---|---|---|---|---|")
for r in rows:
    print("| %s | %s | %s / %s | %s | %s | %s / %s |" % (
        r["scene"], f(r["crackscan_ate_mm"]), f(r["crackscan_ms_wall_median"], 1), f(r["crackscan_ms_cpu_median"], 1),
        f(r["fastlio2_default_ate_mm"]), f(r["fastlio2_fine_ate_mm"]),
        f(r["fastlio2_default_ms_median"], 1), f(r["fastlio2_fine_ms_median"], 1)))
EOF
cat "$root/table.md"
