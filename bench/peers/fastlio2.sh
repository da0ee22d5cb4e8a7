#!/usr/bin/env bash
# Run the peer FAST-LIO2 (hku-mars/FAST_LIO, GPL-2.0) on crackscan simulation recordings.
#
# Nothing of FAST-LIO2 is kept in this repository: this script takes the path of a checkout of its
# source (with the ikd-Tree submodule in include/ikd-Tree), copies it into a catkin workspace outside
# the repository, builds it there and runs it. It fetches nothing at run time (apt-get only).
# How it builds on Debian bookworm: ../../../shared/docs/peers.md.
#
#   bench/peers/fastlio2.sh setup FAST_LIO_SRC [WS]
#       apt-get the ROS1 packages, create the catkin workspace WS (default /tmp/fastlio2_ws), write the
#       message-only livox_ros_driver stub, apply the build fix to the workspace copy, catkin_make -j1.
#   bench/peers/fastlio2.sh run SIM_DIR OUT_DIR [WS]
#       SIM_DIR = a `crackscan simulate` folder (recording.bag, calibration.yaml, gt_body.tum).
#       Converts the bag to the Velodyne layout (LiDAR + IMU only), then for each setting in $SETTINGS runs FAST-LIO2
#       (roscore on a private port, fastlio_mapping, rosbag play --rate $RATE, /Odometry -> TUM),
#       and writes OUT_DIR/<setting>/{odometry.tum,ate.json,time_log.csv,summary.json,node.log}.
#       Prints one line per setting: ATE RMSE (SE(3)) and FAST-LIO2's own time per scan.
#
# Settings: "default" = FAST-LIO2's mapping_velodyne.launch values (point_filter_num 4, 0.5 m scan and
# map voxels, 3 iterations); "fine" = point_filter_num 2, 0.2 m voxels. Both with blind 0.5 m (the rig's
# minimum range and crackscan's blind_m; config/velodyne.yaml has 2 m) and scan publishing off.
# Environment: CRACKSCAN (binary; default <repo>/build/src/app/crackscan), RATE (0.5), SETTINGS
# ("default fine"), NICE (15), ROS_PORT (default: a free port from 11400 up).
# Every process runs under `nice -n $NICE`; roscore and the node are stopped on exit.
set -euo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
REPO="$(cd "$HERE/../.." && pwd)"
CRACKSCAN="${CRACKSCAN:-$REPO/build/src/app/crackscan}"
RATE="${RATE:-0.5}"
SETTINGS="${SETTINGS:-default fine}"
NICE="${NICE:-15}"
N="nice -n $NICE"
# ROS1 on Debian is the system Python's: put it first (a pyenv/venv python3 lacks rospy/rosbag).
export PATH="/usr/bin:/bin:$PATH"

die() { echo "fastlio2.sh: $*" >&2; exit 1; }
log() { echo "[fastlio2] $*" >&2; }

APT_PACKAGES=(catkin python3-catkin-pkg ros-message-generation ros-message-runtime ros-sensor-msgs
  ros-nav-msgs ros-geometry-msgs ros-std-msgs libtf-dev libtf-conversions-dev libpcl-conversions-dev
  libpcl-ros-dev python3-rosbag python3-roslaunch python3-rostopic python3-rospy ros-core rosbash
  libvisualization-msgs-dev libnav-msgs-dev libsensor-msgs-dev libgeometry-msgs-dev libstd-msgs-dev
  python3-nav-msgs python3-sensor-msgs python3-geometry-msgs python3-std-msgs python3-yaml
  libpcl-dev libeigen3-dev python3-dev)

# ---------------------------------------------------------------------------------------------- setup
write_livox_stub() {  # $1 = package folder. Message definitions only (Livox driver's message layout).
  local d="$1"
  mkdir -p "$d/msg"
  cat >"$d/msg/CustomPoint.msg" <<'EOF'
# Livox point (message layout of the Livox ROS driver; stub written for building FAST-LIO2)
uint32 offset_time    # offset from the message's timebase [ns]
float32 x             # [m]
float32 y             # [m]
float32 z             # [m]
uint8 reflectivity
uint8 tag
uint8 line            # laser number
EOF
  cat >"$d/msg/CustomMsg.msg" <<'EOF'
# Livox point cloud (message layout of the Livox ROS driver; stub written for building FAST-LIO2)
Header header
uint64 timebase       # time of the first point [ns]
uint32 point_num
uint8 lidar_id
uint8[3] rsvd
CustomPoint[] points
EOF
  cat >"$d/package.xml" <<'EOF'
<?xml version="1.0"?>
<package format="2">
  <name>livox_ros_driver</name>
  <version>0.0.0</version>
  <description>Message-only stub of the Livox driver's messages (CustomMsg, CustomPoint), for building FAST-LIO2.</description>
  <maintainer email="bench@crackscan.invalid">crackscan bench</maintainer>
  <license>BSD-3-Clause</license>
  <buildtool_depend>catkin</buildtool_depend>
  <build_depend>message_generation</build_depend>
  <depend>std_msgs</depend>
  <exec_depend>message_runtime</exec_depend>
</package>
EOF
  cat >"$d/CMakeLists.txt" <<'EOF'
cmake_minimum_required(VERSION 3.0.2)
project(livox_ros_driver)
find_package(catkin REQUIRED COMPONENTS message_generation std_msgs)
add_message_files(FILES CustomPoint.msg CustomMsg.msg)
generate_messages(DEPENDENCIES std_msgs)
catkin_package(CATKIN_DEPENDS message_runtime std_msgs)
EOF
}

cmd_setup() {
  local src="${1:-}" ws="${2:-/tmp/fastlio2_ws}"
  [[ -n "$src" && -f "$src/src/laserMapping.cpp" ]] || die "setup: FAST_LIO_SRC must be a FAST_LIO checkout (got '$src')"
  [[ -f "$src/include/ikd-Tree/ikd_Tree.cpp" ]] || die "setup: $src/include/ikd-Tree is empty: check out the ikd-Tree submodule"
  case "$(realpath -m "$ws")/" in "$REPO"/*) die "setup: the workspace must be outside the repository";; esac

  log "apt-get install (${#APT_PACKAGES[@]} packages)"
  local sudo=""; [[ $(id -u) -eq 0 ]] || sudo="sudo"
  DEBIAN_FRONTEND=noninteractive $sudo $N apt-get install -y -q --no-install-recommends "${APT_PACKAGES[@]}" >/dev/null

  log "workspace $ws"
  mkdir -p "$ws/src"
  rm -rf "$ws/src/fast_lio"
  # A copy of the source (no .git), so the build fix and the run logs stay in the workspace.
  mkdir -p "$ws/src/fast_lio"
  (cd "$src" && tar --exclude=.git -cf - .) | (cd "$ws/src/fast_lio" && tar -xf -)
  write_livox_stub "$ws/src/livox_ros_driver"

  # Build fix: fastlio_mapping must wait for the generated message headers (race otherwise).
  local cm="$ws/src/fast_lio/CMakeLists.txt"
  grep -q 'add_dependencies(fastlio_mapping' "$cm" ||
    sed -i '/^add_executable(fastlio_mapping/a add_dependencies(fastlio_mapping ${catkin_EXPORTED_TARGETS})' "$cm"
  grep -q 'add_dependencies(fastlio_mapping' "$cm" || die "setup: build fix not applied to $cm"

  log "catkin_make -j1 (nice $NICE); log: $ws/build.log"
  (cd "$ws" && $N catkin_make -j1 -DPYTHON_EXECUTABLE=/usr/bin/python3 \
      >"$ws/build.log" 2>&1) || { tail -30 "$ws/build.log" >&2; die "setup: catkin_make failed"; }
  [[ -x "$ws/devel/lib/fast_lio/fastlio_mapping" ]] || die "setup: no fastlio_mapping after the build"
  log "built $ws/devel/lib/fast_lio/fastlio_mapping"
}

# ------------------------------------------------------------------------------------------------ run
PIDS=()
CORE_PID=""
cleanup() {  # stop this run's recorder and node
  local p
  (( ${#PIDS[@]} )) || return 0
  for p in "${PIDS[@]}"; do kill -INT "$p" 2>/dev/null || true; done
  sleep 1
  for p in "${PIDS[@]}"; do kill -TERM "$p" 2>/dev/null || true; wait "$p" 2>/dev/null || true; done
  PIDS=()
}
stop_core() {  # stop this run's roscore
  [[ -n "$CORE_PID" ]] || return 0
  kill -INT "$CORE_PID" 2>/dev/null || true
  local i
  for i in $(seq 1 30); do kill -0 "$CORE_PID" 2>/dev/null || break; sleep 0.5; done
  kill -TERM "$CORE_PID" 2>/dev/null || true
  wait "$CORE_PID" 2>/dev/null || true
  CORE_PID=""
}

free_port() {
  python3 - <<'EOF'
import socket
for p in range(11400, 11500):
    s = socket.socket()
    try:
        s.bind(("127.0.0.1", p)); s.close(); print(p); break
    except OSError:
        pass
EOF
}

write_config() {  # $1 = out yaml, $2 = calibration.yaml, $3 = setting, $4 = lidar topic, $5 = imu topic
  python3 - "$@" <<'EOF'
import sys, yaml
out, calib, setting, lid_topic, imu_topic = sys.argv[1:6]
c = yaml.safe_load(open(calib))
T = c["T_imu_lidar"]  # 4x4 rows, maps LiDAR points into the IMU frame (= FAST-LIO2's extrinsic)
R = [float(T[r][k]) for r in range(3) for k in range(3)]
t = [float(T[r][3]) for r in range(3)]
pf, voxel = {"default": (4, 0.5), "fine": (2, 0.2)}[setting]
cfg = {
  "common": {"lid_topic": lid_topic, "imu_topic": imu_topic, "time_sync_en": False,
             "time_offset_lidar_to_imu": 0.0},
  "preprocess": {"lidar_type": 2, "scan_line": 32, "scan_rate": 10, "timestamp_unit": 0,
                 "blind": 0.5},
  "mapping": {"acc_cov": 0.1, "gyr_cov": 0.1, "b_acc_cov": 0.0001, "b_gyr_cov": 0.0001,
              "fov_degree": 180, "det_range": 100.0, "extrinsic_est_en": False,
              "extrinsic_T": t, "extrinsic_R": R},
  "publish": {"path_en": False, "scan_publish_en": False, "dense_publish_en": False,
              "scan_bodyframe_pub_en": False},
  "pcd_save": {"pcd_save_en": False, "interval": -1},
  # mapping_velodyne.launch's node parameters; point filter and voxels per setting
  "feature_extract_enable": False, "point_filter_num": pf, "max_iteration": 3,
  "filter_size_surf": voxel, "filter_size_map": voxel, "cube_side_length": 1000.0,
  "runtime_pos_log_enable": True,
}
yaml.safe_dump(cfg, open(out, "w"), default_flow_style=None, sort_keys=False)
EOF
}

RECORDER_PY='
import sys, rospy
from nav_msgs.msg import Odometry
out = open(sys.argv[1], "w")
def cb(m):
    p, q = m.pose.pose.position, m.pose.pose.orientation
    out.write("%.9f %.9f %.9f %.9f %.9f %.9f %.9f %.9f\n" % (m.header.stamp.to_sec(), p.x, p.y, p.z, q.x, q.y, q.z, q.w))
    out.flush()
rospy.init_node("odometry_to_tum", anonymous=True, disable_signals=True)
rospy.Subscriber("/Odometry", Odometry, cb, queue_size=100000, tcp_nodelay=True)
print("recorder ready", flush=True)
try:
    rospy.spin()
except KeyboardInterrupt:
    pass
out.close()
'

bag_topics() {  # $1 = bag -> "LIDAR_TOPIC IMU_TOPIC"
  python3 - "$1" <<'EOF'
import sys, rosbag
info = rosbag.Bag(sys.argv[1]).get_type_and_topic_info().topics
lid = [t for t, v in info.items() if v.msg_type == "sensor_msgs/PointCloud2"]
imu = [t for t, v in info.items() if v.msg_type == "sensor_msgs/Imu"]
if len(lid) != 1 or len(imu) != 1:
    sys.exit("expected one PointCloud2 and one Imu topic, got %s" % {t: v.msg_type for t, v in info.items()})
print(lid[0], imu[0])
EOF
}

run_setting() {  # $1 = setting, $2 = velodyne bag, $3 = sim dir, $4 = out dir, $5 = ws, $6/$7 = topics
  local setting="$1" bag="$2" sim="$3" out="$4" ws="$5" lid="$6" imu="$7"
  mkdir -p "$out"
  write_config "$out/fastlio.yaml" "$sim/calibration.yaml" "$setting" "$lid" "$imu"
  cat >"$out/fastlio.launch" <<EOF
<launch>
  <rosparam command="load" file="$out/fastlio.yaml" />
  <node pkg="fast_lio" type="fastlio_mapping" name="laserMapping" output="screen" />
</launch>
EOF
  local logdir="$ws/src/fast_lio/Log"
  rm -f "$logdir/fast_lio_time_log.csv"
  : >"$out/odometry.tum"

  $N python3 -c "$RECORDER_PY" "$out/odometry.tum" >"$out/recorder.log" 2>&1 & PIDS+=($!)
  $N roslaunch --wait "$out/fastlio.launch" >"$out/node.log" 2>&1 & PIDS+=($!)
  local launch_pid=$!
  local i
  for i in $(seq 1 60); do grep -q "recorder ready" "$out/recorder.log" && break; sleep 0.5; done
  for i in $(seq 1 60); do rostopic list 2>/dev/null | grep -q '^/Odometry$' && break; sleep 0.5; done
  sleep 2
  log "$setting: rosbag play --rate $RATE $(basename "$bag")"
  local t0=$SECONDS
  $N rosbag play --quiet --rate "$RATE" "$bag" >"$out/play.log" 2>&1
  # Let the node empty its queue: stop once /Odometry has been quiet for 5 s.
  local last=-1 quiet=0 n
  while (( quiet < 5 )); do
    sleep 1; n=$(wc -l <"$out/odometry.tum")
    if [[ "$n" == "$last" ]]; then quiet=$((quiet + 1)); else quiet=0; last=$n; fi
  done
  log "$setting: $n poses in $((SECONDS - t0)) s"
  kill -INT "$launch_pid" 2>/dev/null || true
  for i in $(seq 1 60); do kill -0 "$launch_pid" 2>/dev/null || break; sleep 0.5; done
  cleanup
  [[ -f "$logdir/fast_lio_time_log.csv" ]] && cp "$logdir/fast_lio_time_log.csv" "$out/time_log.csv"
  [[ -f "$logdir/pos_log.txt" ]] && cp "$logdir/pos_log.txt" "$out/pos_log.txt"
  [[ -s "$out/odometry.tum" ]] || die "$setting: no /Odometry received (see $out/node.log)"

  $N "$CRACKSCAN" eval trajectory --est "$out/odometry.tum" --gt "$sim/gt_body.tum" --align se3 --json \
      >"$out/ate.json" 2>"$out/eval.log" || { cat "$out/eval.log" >&2; die "$setting: eval trajectory failed"; }
  python3 - "$out" "$setting" "$sim" <<'EOF'
import json, os, statistics, sys, csv
out, setting, sim = sys.argv[1:4]
ate = json.load(open(os.path.join(out, "ate.json")))
def find(d, names):
    # ATE RMSE of the SE(3)-aligned trajectory, whatever the JSON nesting
    if isinstance(d, dict):
        for k, v in d.items():
            if k in names and isinstance(v, (int, float)): return v
        for k in ("ate_se3", "se3", "aligned", "ate"):
            if k in d:
                r = find(d[k], names)
                if r is not None: return r
    return None
rmse = find(ate, {"rmse_m", "ate_rmse_m", "rmse"})
s = {"scene": os.path.basename(os.path.normpath(sim)), "setting": setting,
     "poses": sum(1 for _ in open(os.path.join(out, "odometry.tum"))),
     "ate_rmse_mm": None if rmse is None else 1000.0 * rmse}
tl = os.path.join(out, "time_log.csv")
if os.path.exists(tl):
    rows = list(csv.reader(open(tl)))[1:]
    tot = [1000.0 * float(r[1]) for r in rows if len(r) > 1]
    pre = [1000.0 * float(r[10]) for r in rows if len(r) > 10]
    s["scans_timed"] = len(tot)
    if tot:
        s["ms_per_scan_median"] = statistics.median(tot)
        s["ms_per_scan_mean"] = statistics.fmean(tot)
    if pre:
        s["preprocess_ms_median"] = statistics.median(pre)
else:
    s["ms_per_scan_median"] = None
    s["note"] = "no Log/fast_lio_time_log.csv (runtime_pos_log_enable)"
json.dump(s, open(os.path.join(out, "summary.json"), "w"), indent=1)
def f(x): return "n/a" if x is None else "%.2f" % x
print("%s %s: ATE %s mm (SE(3)), %s ms/scan median (FAST-LIO2's own t5-t0: IMU + downsample + update + map; "
      "+ %s ms preprocess), %d poses" % (s["scene"], setting, f(s["ate_rmse_mm"]), f(s.get("ms_per_scan_median")),
      f(s.get("preprocess_ms_median")), s["poses"]))
EOF
}

cmd_run() {
  local sim="${1:-}" out="${2:-}" ws="${3:-/tmp/fastlio2_ws}"
  [[ -f "$sim/recording.bag" && -f "$sim/calibration.yaml" && -f "$sim/gt_body.tum" ]] ||
    die "run: SIM_DIR must hold recording.bag, calibration.yaml, gt_body.tum (got '$sim')"
  [[ -n "$out" ]] || die "run: OUT_DIR missing"
  [[ -x "$ws/devel/lib/fast_lio/fastlio_mapping" ]] || die "run: $ws is not built: run '$0 setup FAST_LIO_SRC $ws'"
  [[ -x "$CRACKSCAN" ]] || die "run: no crackscan binary at $CRACKSCAN"
  sim="$(realpath "$sim")"; mkdir -p "$out"; out="$(realpath "$out")"

  local bag="$out/velodyne.bag"
  if [[ ! -s "$bag" || "$bag" -ot "$sim/recording.bag" ]]; then
    log "crackscan convert --lidar-layout velodyne -> $bag"
    $N "$CRACKSCAN" convert --in "$sim/recording.bag" --out "$bag" --lidar-layout velodyne --no-images >"$out/convert.log" 2>&1 ||
      { tail "$out/convert.log" >&2; die "run: convert failed"; }
  fi
  local topics; topics="$(bag_topics "$bag")"
  local lid="${topics% *}" imu="${topics#* }"

  set +u; source "$ws/devel/setup.bash"; set -u
  export ROS_MASTER_URI="http://localhost:${ROS_PORT:-$(free_port)}"
  export ROS_HOME="$out/ros_home" ROS_LOG_DIR="$out/ros_home/log"
  trap 'cleanup; stop_core' EXIT
  local port="${ROS_MASTER_URI##*:}"
  $N roscore -p "$port" >"$out/roscore.log" 2>&1 &
  CORE_PID=$!
  local i
  for i in $(seq 1 60); do rostopic list >/dev/null 2>&1 && break; sleep 0.5; done
  rostopic list >/dev/null 2>&1 || die "run: roscore did not come up on $ROS_MASTER_URI"
  local s
  for s in $SETTINGS; do
    run_setting "$s" "$bag" "$sim" "$out/$s" "$ws" "$lid" "$imu"
  done
  stop_core
  trap - EXIT
}

case "${1:-}" in
  setup) shift; cmd_setup "$@" ;;
  run) shift; cmd_run "$@" ;;
  *) sed -n '2,22p' "$0" | sed 's/^# \{0,1\}//'; exit 2 ;;
esac
