#pragma once
// Dense map from a trajectory handed in by the user (another odometry, a motion-capture system,
// the simulator's ground truth): the filter is skipped; every point is moved to the world frame
// with the pose interpolated at its own time stamp (this is the undistortion), T_world_lidar(t) =
// T_world_imu(t) * T_imu_lidar.
#include <cstdint>
#include <vector>

#include "core/pose.h"
#include "core/sensor_data.h"
#include "lio/odometry.h"
#include "lio/options.h"

namespace crackscan::lio {

/// [ns] A point within this time of the last interpolated pose reuses it (T_world_lidar): the
/// interpolation per point dominated the time on dense maps; 0.5 ms moves a point by
/// |v| 0.5 ms + |w| 0.5 ms range (0.25 mm at 0.5 m/s, 0.4 mm at 0.5 rad/s and 1.5 m).
constexpr TimeNs kMapPoseReuseNs = 500000;

/// Undistorts one scan with the given trajectory (T_world_imu, IMU clock). Uses blind_m,
/// max_range_m, point_stride and dense_stride of `options`. Points whose time lies outside the
/// trajectory are dropped and counted in `*outside` (may be null). Stats: status kFromTrajectory,
/// or kSkippedOutsideTrajectory when the scan's last point lies outside (no pose).
/// `pose_reuse_ns` (0 = a pose per point): see kMapPoseReuseNs.
ScanOutput undistortWithTrajectory(const LidarScan& scan, std::size_t index, const Trajectory& T_world_imu,
                                   const Pose& T_imu_lidar, const LioOptions& options,
                                   std::size_t* outside = nullptr, TimeNs pose_reuse_ns = kMapPoseReuseNs);

/// mapWithTrajectory fed one scan at a time (a streamed recording); finish() returns what
/// mapWithTrajectory returns. With a sink the dense points go to it (OdometryResult::dense empty).
class TrajectoryMapRun {
 public:
  TrajectoryMapRun(const Trajectory& T_world_imu, const Pose& T_imu_lidar, const LioOptions& options,
                   DenseSink sink = {}, TimeNs pose_reuse_ns = kMapPoseReuseNs);
  void addScan(const LidarScan& scan);
  std::size_t scans() const { return index_; }
  std::size_t pointsOutside() const { return outside_points_; }
  OdometryResult finish();

 private:
  Trajectory traj_;
  Pose T_imu_lidar_;
  LioOptions o_;
  DenseSink sink_;
  TimeNs reuse_ns_;
  OdometryResult res_;
  std::vector<StampedPose> lidar_;
  std::size_t index_ = 0, outside_points_ = 0;
};

/// The whole recording: the lidar trajectory is the given one sampled at every scan end, the IMU
/// trajectory is the given one; the report counts scans and points outside it (with warnings).
OdometryResult mapWithTrajectory(const std::vector<LidarScan>& scans, const Trajectory& T_world_imu,
                                 const Pose& T_imu_lidar, const LioOptions& options,
                                 const ProgressCallback& progress = {}, TimeNs pose_reuse_ns = kMapPoseReuseNs);

}  // namespace crackscan::lio
