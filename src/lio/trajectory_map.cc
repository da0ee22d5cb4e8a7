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

TrajectoryMapRun::TrajectoryMapRun(const Trajectory& T_world_imu, const Pose& T_imu_lidar, const LioOptions& options,
                                   DenseSink sink, TimeNs pose_reuse_ns)
    : traj_(T_world_imu), T_imu_lidar_(T_imu_lidar), o_(options), sink_(std::move(sink)), reuse_ns_(pose_reuse_ns) {
  o_.check();
}

void TrajectoryMapRun::addScan(const LidarScan& scan) {
  const std::size_t i = index_++;
  ScanOutput out = undistortWithTrajectory(scan, i, traj_, T_imu_lidar_, o_, &outside_points_, reuse_ns_);
  ++res_.report.scans_in;
  if (out.stats.status == ScanStatus::kSkippedOutsideTrajectory) ++res_.report.skipped_outside_trajectory;
  if (out.stats.status == ScanStatus::kSkippedEmpty) ++res_.report.skipped_empty;
  res_.report.total_time_s += out.stats.time_ms * 1e-3;
  res_.scans.push_back(out.stats);
  if (out.has_pose && (lidar_.empty() || out.T_world_imu.t > lidar_.back().t)) lidar_.push_back(out.T_world_imu);
  if (sink_) {
    if (!out.dense.p_world.empty()) sink_(out.dense, static_cast<std::uint32_t>(i));
  } else {
    res_.dense.append(out.dense);
    res_.dense_scan.insert(res_.dense_scan.end(), out.dense.p_world.size(), static_cast<std::uint32_t>(i));
  }
}

OdometryResult TrajectoryMapRun::finish() {
  res_.lidar_trajectory = Trajectory(std::move(lidar_));
  res_.imu_trajectory = traj_;
  res_.report.points_outside_trajectory = outside_points_;
  if (!res_.lidar_trajectory.empty())
    res_.report.data_duration_s = toSeconds(res_.lidar_trajectory.endTime() - res_.lidar_trajectory.startTime());
  if (res_.report.skipped_outside_trajectory)
    res_.report.warnings.push_back(std::to_string(res_.report.skipped_outside_trajectory) +
                                   " scan(s) end outside the given trajectory: skipped");
  if (outside_points_)
    res_.report.warnings.push_back(std::to_string(outside_points_) +
                                   " point(s) outside the given trajectory's time range dropped");
  return std::move(res_);
}

OdometryResult mapWithTrajectory(const std::vector<LidarScan>& scans, const Trajectory& traj,
                                 const Pose& T_imu_lidar, const LioOptions& options, const ProgressCallback& progress,
                                 TimeNs pose_reuse_ns) {
  TrajectoryMapRun run(traj, T_imu_lidar, options, {}, pose_reuse_ns);
  for (std::size_t i = 0; i < scans.size(); ++i) {
    run.addScan(scans[i]);
    if (progress) progress(i + 1, scans.size());
  }
  return run.finish();
}

}  // namespace crackscan::lio
