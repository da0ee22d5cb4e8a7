#pragma once
// The odometry step over a recording file, as `crackscan odometry` and the pipeline's odometry
// stage run it: the filter (OdometryRun) or, with a handed-in trajectory, the map built with it
// (TrajectoryMapRun).
//
// Two passes over the file: first the IMU, all of it, because the filter's initialisation looks
// for the longest still interval in the IMU it has been given (up to init_max_duration_s; a run
// that started as soon as init_duration_s had arrived would start from a shorter one); then the
// LiDAR scans streamed one at a time (io::streamRecording, reordered within 2 s), so that a
// recording larger than memory can be processed. With a dense sink the map points are not held
// either. One implementation keeps the command and the pipeline equal. With a camera given, the
// scan pass also reads the images for the odometry's camera aid (lio/visual_aid.h).
#include <string>

#include <optional>

#include "core/calibration.h"
#include "core/pose.h"
#include "core/progress.h"
#include "io/recording.h"
#include "lio/odometry.h"
#include "lio/options.h"

namespace crackscan::lio {

struct RecordingOdometryOptions {
  LioOptions lio = closeRangeOptions();  ///< the close-range defaults (docs/odometry.md)
  /// T_world_imu (IMU clock) from elsewhere: the filter is skipped and every point is placed with
  /// it (mapWithTrajectory). Empty: run the odometry.
  Trajectory trajectory;
  bool imu_acc_in_g = false;  ///< the recording's accelerations are in g (Calibration::imu_acc_in_g)
  /// Where each scan's dense points go (e.g. a voxel accumulator or lio::DenseMapWriter); empty:
  /// into RecordingOdometry::odometry.dense.
  DenseSink dense_sink;
  /// The rig's camera for the camera aid (LioOptions::visual_aid; its camera model, T_imu_camera
  /// and time offset): the images are read in the scan pass. Empty, a handed-in trajectory or
  /// visual_aid off: no images are read.
  std::optional<Calibration> camera;
};

struct RecordingOdometry {
  OdometryResult odometry;
  io::ReadReport read;  ///< what the reader skipped or repaired (its warnings)
  bool handed_in = false;
};

/// Throws std::runtime_error naming the recording when it has no scans, or no IMU samples and no
/// trajectory is handed in; std::invalid_argument for bad options.
RecordingOdometry runRecordingOdometry(const std::string& recording, const Pose& T_imu_lidar,
                                       const RecordingOdometryOptions& options, const ProgressCallback& progress = {});

}  // namespace crackscan::lio
