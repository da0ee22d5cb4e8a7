#include "calib/lidar_map.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <unordered_map>

#include "core/voxel_key.h"

namespace crackscan::calib {

void MapFrameOptions::check() const {
  if (frames < 1) throw std::invalid_argument("MapFrameOptions.frames: must be >= 1");
  if (!(window_s > 0)) throw std::invalid_argument("MapFrameOptions.window_s: must be > 0");
  if (!(voxel_m >= 0)) throw std::invalid_argument("MapFrameOptions.voxel_m: must be >= 0");
  if (!(min_range_m >= 0)) throw std::invalid_argument("MapFrameOptions.min_range_m: must be >= 0");
}

std::vector<CalibFrame> buildMapFrames(const io::Recording& rec, const Trajectory& traj, const Calibration& calib,
                                       const MapFrameOptions& o, MapFramesReport* report) {
  o.check();
  if (rec.images.empty()) throw std::runtime_error("lidar-camera map mode: the recording has no images");
  if (rec.scans.empty()) throw std::runtime_error("lidar-camera map mode: the recording has no LiDAR scans");
  if (traj.empty()) throw std::runtime_error("lidar-camera map mode: the trajectory is empty");
  const Pose T_body_lidar = o.trajectory_frame == MapFrameOptions::TrajectoryFrame::kImu ? calib.T_imu_lidar : Pose::Identity();
  auto lidarPose = [&](TimeNs t) -> std::optional<Pose> {
    const auto T = traj.tryAt(t);
    if (!T) return std::nullopt;
    return Pose(*T * T_body_lidar);
  };
  const TimeNs window = fromSeconds(o.window_s);
  const TimeNs offset = fromSeconds(calib.camera_time_offset);
  const TimeNs scan_lo = rec.scans.front().stamp, scan_hi = rec.scans.back().stamp;

  std::vector<std::size_t> usable;
  for (std::size_t i = 0; i < rec.images.size(); ++i) {
    const TimeNs t = rec.images[i].stamp + offset;
    if (traj.contains(t) && t >= scan_lo && t <= scan_hi) usable.push_back(i);
  }
  if (report) report->images_total = rec.images.size(), report->images_usable = usable.size();
  if (usable.empty())
    throw std::runtime_error("lidar-camera map mode: no image time lies inside the trajectory [" +
                             std::to_string(toSeconds(traj.startTime())) + ", " + std::to_string(toSeconds(traj.endTime())) +
                             "] s and the scans [" + std::to_string(toSeconds(scan_lo)) + ", " +
                             std::to_string(toSeconds(scan_hi)) + "] s (camera_time_offset " +
                             std::to_string(calib.camera_time_offset) + " s)");
  const int n = std::min<int>(o.frames, static_cast<int>(usable.size()));
  std::vector<CalibFrame> frames;
  for (int k = 0; k < n; ++k) {
    // Evenly spread, away from the ends (the start is often static).
    const std::size_t ii = usable[static_cast<std::size_t>((k + 0.5) * usable.size() / n)];
    const ImageFrame& img = rec.images[ii];
    const TimeNs t_img = img.stamp + offset;
    const Pose T_lidarimg_world = lidarPose(t_img)->inverse();
    struct Acc {
      Eigen::Vector3d p = Eigen::Vector3d::Zero();
      double i = 0;
      int n = 0;
    };
    std::unordered_map<std::int64_t, Acc> voxels;
    CalibFrame f;
    f.name = "image@" + std::to_string(toSeconds(img.stamp)) + "s";
    f.image = img.image;
    for (const LidarScan& s : rec.scans) {
      if (s.stamp + fromSeconds(0.2) < t_img - window || s.stamp > t_img + window) continue;
      const auto T_scan = lidarPose(s.stamp);
      for (const LidarPoint& lp : s.points) {
        const Vec3 p(lp.x, lp.y, lp.z);
        if (!p.allFinite() || p.norm() < o.min_range_m) continue;
        const TimeNs tp = s.has_point_times ? s.stamp + fromSeconds(lp.time_offset) : s.stamp;
        if (tp < t_img - window || tp > t_img + window) continue;
        const auto T_wl = s.has_point_times ? lidarPose(tp) : T_scan;
        if (!T_wl) continue;
        const Vec3 q = T_lidarimg_world * (*T_wl * p);
        if (o.voxel_m > 0) {
          Acc& a = voxels[voxelKeyOf(q, o.voxel_m)];
          a.p += q, a.i += lp.intensity, ++a.n;
        } else {
          f.points_lidar.push_back(q.cast<float>());
          f.intensity.push_back(lp.intensity);
        }
      }
    }
    for (const auto& [k2, a] : voxels) {
      f.points_lidar.push_back((a.p / a.n).cast<float>());
      f.intensity.push_back(static_cast<float>(a.i / a.n));
    }
    if (report) report->points_per_frame.push_back(f.points_lidar.size());
    frames.push_back(std::move(f));
  }
  return frames;
}

}  // namespace crackscan::calib
