#include "cloud/crop.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <unordered_map>

#include "cloud/clean.h"
#include "core/voxel_key.h"

namespace crackscan::cloud {

std::vector<Pose> cameraPoses(const Trajectory& T_world_imu, const Calibration& calib, double min_step_m,
                              double min_turn_deg) {
  std::vector<Pose> out;
  Pose last = Pose::Identity();
  for (const auto& p : T_world_imu.poses()) {
    const Pose T = p.T * calib.T_imu_camera();
    if (!out.empty()) {
      const double dt = (T.translation() - last.translation()).norm();
      const double dr = Eigen::AngleAxisd(last.linear().transpose() * T.linear()).angle() * 180 / M_PI;
      if (dt < min_step_m && dr < min_turn_deg) continue;
    }
    last = T;
    out.push_back(T);
  }
  return out;
}

std::vector<Vec3> cameraPath(const Trajectory& T_world_imu, const Calibration& calib, double spacing_m) {
  std::vector<Vec3> path;
  Vec3 last(1e9, 1e9, 1e9);
  for (const auto& p : T_world_imu.poses()) {
    const Vec3 cam = (p.T * calib.T_imu_camera()).translation();
    if ((cam - last).norm() < spacing_m) continue;
    path.push_back(cam);
    last = cam;
  }
  return path;
}

io::PointCloud cropToView(const io::PointCloud& cloud, const Trajectory& T_world_imu, const Calibration& calib,
                          double max_depth_m) {
  const CameraModel& cam = calib.camera;
  std::vector<Pose> T_camera_world;
  for (const Pose& T : cameraPoses(T_world_imu, calib)) T_camera_world.push_back(T.inverse());
  // Normalised-coordinate bounds of the image (+20 %), so the distortion polynomial cannot fold
  // far off-axis points back in.
  const double bx = 1.2 * std::max(cam.cx + 1, cam.width - cam.cx) / cam.fx;
  const double by = 1.2 * std::max(cam.cy + 1, cam.height - cam.cy) / cam.fy;
  const double cell = 0.02;
  std::unordered_map<std::uint64_t, bool> seen;
  std::vector<int> keep;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const auto& p = cloud.xyz[i];
    const Eigen::Vector3i v = (p.cast<double>() / cell).array().floor().cast<int>();
    const std::uint64_t key = packVoxelKey(v.x(), v.y(), v.z());
    auto it = seen.find(key);
    if (it == seen.end()) {
      const Vec3 c = (v.cast<double>().array() + 0.5).matrix() * cell;
      bool vis = false;
      for (const Pose& T : T_camera_world) {
        const Vec3 q = T * c;
        if (q.z() < 0.05 || q.z() > max_depth_m + cell || std::abs(q.x() / q.z()) > bx || std::abs(q.y() / q.z()) > by)
          continue;
        const auto px = cam.project(q);
        if (px && cam.inImage(*px, -0.05 * cam.width)) {
          vis = true;
          break;
        }
      }
      it = seen.emplace(key, vis).first;
    }
    if (it->second) keep.push_back(static_cast<int>(i));
  }
  return selectPoints(cloud, keep);
}

}  // namespace crackscan::cloud
