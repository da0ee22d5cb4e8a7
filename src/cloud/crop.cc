#include "cloud/crop.h"

#include <Eigen/Geometry>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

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
  // Cells in order of first appearance (one pass, one core), then the cells' visibility tests
  // on every core: each cell's answer depends only on the cell, so the result is the same.
  std::unordered_map<std::uint64_t, std::uint32_t> cell_of;
  std::vector<Eigen::Vector3i> cells;
  std::vector<std::uint32_t> point_cell(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3i v = (cloud.xyz[i].cast<double>() / cell).array().floor().cast<int>();
    const auto [it, inserted] = cell_of.try_emplace(packVoxelKey(v.x(), v.y(), v.z()), static_cast<std::uint32_t>(cells.size()));
    if (inserted) cells.push_back(v);
    point_cell[i] = it->second;
  }
  std::vector<char> visible(cells.size(), 0);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, cells.size(), 256), [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t k = r.begin(); k < r.end(); ++k) {
      const Vec3 c = (cells[k].cast<double>().array() + 0.5).matrix() * cell;
      for (const Pose& T : T_camera_world) {
        const Vec3 q = T * c;
        if (q.z() < 0.05 || q.z() > max_depth_m + cell || std::abs(q.x() / q.z()) > bx || std::abs(q.y() / q.z()) > by)
          continue;
        const auto px = cam.project(q);
        if (px && cam.inImage(*px, -0.05 * cam.width)) {
          visible[k] = 1;
          break;
        }
      }
    }
  });
  std::vector<int> keep;
  for (std::size_t i = 0; i < cloud.size(); ++i)
    if (visible[point_cell[i]]) keep.push_back(static_cast<int>(i));
  return selectPoints(cloud, keep);
}

}  // namespace crackscan::cloud
