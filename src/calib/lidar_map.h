#pragma once
// Map mode of the LiDAR-camera refinement: scans are transformed with a trajectory (per-point
// times when the scan has them) into a dense local map around each chosen image time, expressed
// in the LiDAR frame at that image time, so the single-frame NID machinery applies unchanged.
#include <string>
#include <vector>

#include "calib/lidar_camera.h"
#include "core/calibration.h"
#include "io/recording.h"

namespace crackscan::calib {

struct MapFrameOptions {
  int frames = 8;                 ///< images used
  /// Images considered, spread evenly over the usable ones; the `frames` best are kept by how
  /// much of the image the map covers at the guess, at least span / (2 frames) apart in time.
  /// 0 or <= frames: the `frames` evenly spread images. (On a simulated tunnel lining the LiDAR
  /// covered only an image edge in some frames. Preferring frames with many depths was tried:
  /// on a pier it chose views with far background, and the minimum moved 20 cm off.)
  int candidates = 32;
  double window_s = 1.0;          ///< [s] scans within +-window of the image time are aggregated
  double voxel_m = 0.005;         ///< [m] map voxel size (points and intensity averaged per voxel), 0 = off
  double min_range_m = 0.3;       ///< [m] LiDAR points nearer than this are dropped (self-returns)
  /// The trajectory gives T_world_imu (e.g. gt_body.tum, odometry) or T_world_lidar.
  enum class TrajectoryFrame { kImu, kLidar } trajectory_frame = TrajectoryFrame::kImu;
  /// Throws std::invalid_argument naming the bad field.
  void check() const;
};

struct MapFramesReport {
  std::size_t images_total = 0, images_usable = 0;
  std::vector<std::size_t> points_per_frame;  ///< after voxelisation
  std::vector<double> coverage;               ///< per frame: share of image cells with map points at the guess
  std::vector<double> depth_spread;           ///< per frame: ln(depth p90 / depth p10) at the guess
};

/// Builds CalibFrames from a recording and a trajectory. Image time on the trajectory's clock is
/// stamp + calib.camera_time_offset. Throws std::runtime_error when the recording has no images
/// or scans, or no image lies inside the trajectory (naming the time ranges).
std::vector<CalibFrame> buildMapFrames(const io::Recording& recording, const Trajectory& trajectory,
                                       const Calibration& calib, const MapFrameOptions& options = {},
                                       MapFramesReport* report = nullptr);

}  // namespace crackscan::calib
