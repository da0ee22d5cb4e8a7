#include "lio/trajectory_map.h"

#include <chrono>
#include <cmath>
#include <optional>
#include <string>

namespace crackscan::lio {

ScanOutput undistortWithTrajectory(const LidarScan& scan, std::size_t index, const Trajectory& traj,
                                   const Pose& T_imu_lidar, const LioOptions& o, std::size_t* outside,
                                   TimeNs pose_reuse_ns) {
  const auto wall0 = std::chrono::steady_clock::now();
  ScanOutput out = startScanOutput(scan, index);
  ScanStats& st = out.stats;
  st.status = ScanStatus::kFromTrajectory;
  std::size_t dropped = 0, kept_in_range = 0;
  TimeNs t_last = scan.stamp;
  bool any = false;
  const double blind2 = o.blind_m * o.blind_m, max2 = o.max_range_m * o.max_range_m;
  Pose T_world_lidar = Pose::Identity();  // at t_pose
  TimeNs t_pose = 0;
  bool have_pose = false;
  for (std::size_t i = 0; i < scan.points.size(); i += static_cast<std::size_t>(o.point_stride)) {
    const LidarPoint& lp = scan.points[i];
    const double r2 = double(lp.x) * lp.x + double(lp.y) * lp.y + double(lp.z) * lp.z;
    if (!(r2 >= blind2 && r2 <= max2)) continue;  // also drops non-finite points
    const TimeNs t = scan.stamp + (scan.has_point_times ? fromSeconds(lp.time_offset) : 0);
    if (!any || t > t_last) t_last = t;
    any = true;
    ++kept_in_range;
    if (!o.keep_dense_points || (i / static_cast<std::size_t>(o.point_stride)) % static_cast<std::size_t>(o.dense_stride))
      continue;
    if (!have_pose || std::llabs(t - t_pose) > pose_reuse_ns) {
      const auto T = traj.tryAt(t);
      if (!T) {
        ++dropped;
        continue;
      }
      T_world_lidar = *T * T_imu_lidar;
      t_pose = t;
      have_pose = true;
    }
    out.dense.p_world.push_back((T_world_lidar * Vec3(lp.x, lp.y, lp.z)).cast<float>());
    out.dense.intensity.push_back(lp.intensity);
    out.dense.time_s.push_back(toSeconds(t));
  }
  st.range_points = kept_in_range;
  st.update_points = out.dense.p_world.size();
  st.end_time = t_last;
  if (outside) *outside += dropped;
  std::optional<Pose> T_end;
  if (any) T_end = traj.tryAt(t_last);
  if (!T_end) {
    st.status = any ? ScanStatus::kSkippedOutsideTrajectory : ScanStatus::kSkippedEmpty;
  } else {
    out.has_pose = true;
    out.T_world_imu = {t_last, *T_end};
  }
  st.time_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - wall0).count();
  return out;
}

OdometryResult mapWithTrajectory(const std::vector<LidarScan>& scans, const Trajectory& traj,
                                 const Pose& T_imu_lidar, const LioOptions& options, const ProgressCallback& progress,
                                 TimeNs pose_reuse_ns) {
  options.check();
  OdometryResult res;
  std::vector<StampedPose> lidar;
  std::size_t outside_points = 0;
  for (std::size_t i = 0; i < scans.size(); ++i) {
    ScanOutput out = undistortWithTrajectory(scans[i], i, traj, T_imu_lidar, options, &outside_points, pose_reuse_ns);
    ++res.report.scans_in;
    if (out.stats.status == ScanStatus::kSkippedOutsideTrajectory) ++res.report.skipped_outside_trajectory;
    if (out.stats.status == ScanStatus::kSkippedEmpty) ++res.report.skipped_empty;
    res.report.total_time_s += out.stats.time_ms * 1e-3;
    res.scans.push_back(out.stats);
    if (out.has_pose && (lidar.empty() || out.T_world_imu.t > lidar.back().t)) lidar.push_back(out.T_world_imu);
    res.dense.append(out.dense);
    res.dense_scan.insert(res.dense_scan.end(), out.dense.p_world.size(), static_cast<std::uint32_t>(i));
    if (progress) progress(i + 1, scans.size());
  }
  res.lidar_trajectory = Trajectory(std::move(lidar));
  res.imu_trajectory = traj;
  res.report.points_outside_trajectory = outside_points;
  if (!res.lidar_trajectory.empty())
    res.report.data_duration_s = toSeconds(res.lidar_trajectory.endTime() - res.lidar_trajectory.startTime());
  if (res.report.skipped_outside_trajectory)
    res.report.warnings.push_back(std::to_string(res.report.skipped_outside_trajectory) +
                                  " scan(s) end outside the given trajectory: skipped");
  if (outside_points)
    res.report.warnings.push_back(std::to_string(outside_points) + " point(s) outside the given trajectory's time range dropped");
  return res;
}

}  // namespace crackscan::lio
