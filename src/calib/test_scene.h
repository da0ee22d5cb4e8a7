#pragma once
// Synthetic data shared by calib_test and calib_eval: a textured two-depth scene for the
// LiDAR-camera refinement and chessboard viewing poses for the intrinsics. The two-depth geometry
// is a sim::Scene (two planes, in the camera frame) and its rays are cast by sim::Scene::raycast;
// the grey texture stays here as an exact analytic function (sim's materials are procedural noise).
#include <algorithm>
#include <cmath>
#include <memory>
#include <random>
#include <stdexcept>
#include <vector>

#include "calib/lidar_camera.h"
#include "sim/scene.h"
#include "sim/scene_spec.h"

namespace crackscan::calib::testing {

/// A 160 x 120 pinhole camera for the NID tests (with radial distortion when `distorted`).
inline CameraModel smallCamera(bool distorted) {
  CameraModel c;
  c.width = 160, c.height = 120;
  c.fx = c.fy = 140, c.cx = 79.5, c.cy = 60.2;
  if (distorted) c.dist = {-0.05, 0.01, 0, 0, 0};
  return c;
}

/// NID options small enough for unit tests on smallCamera() frames.
inline LidarCameraOptions fastNidOptions(int starts, int carry) {
  LidarCameraOptions o;
  o.blur_sigmas_px = {2.0, 1.0};
  o.min_points = 100;
  o.starts = starts;
  o.carry = carry;
  o.zbuffer_cell_px = 2;
  // A 160 px camera resolves about 0.4 deg per pixel: observability at that scale.
  o.observability.tolerance_rotation_deg = 0.5;
  o.observability.tolerance_translation_m = 0.01;
  o.observability.box_rotation_deg = 1.5;
  o.observability.box_translation_m = 0.03;
  return o;
}

/// Smooth grey texture on a plane, in [0, 1].
inline double planeTexture(double x, double y) {
  const double v = 0.5 + 0.2 * std::sin(7 * x + 1) * std::cos(5 * y) + 0.15 * std::sin(19 * x + 11 * y) +
                   0.1 * std::cos(23 * y - 9 * x);
  return std::clamp(v, 0.0, 1.0);
}

/// Two planes facing the camera (camera frame as the sim world): z = 2 m over x < 0 (a bounded
/// half-plane 20 m wide) and z = 4 m everywhere (unbounded, seen where the near one is not).
inline sim::Scene twoPlaneScene() {
  auto s = std::make_shared<sim::SceneSpec>();
  s->name = "calib-two-planes";
  sim::MaterialSpec m;
  m.name = "plain";
  m.type = sim::MaterialType::kPlain;
  s->materials.push_back(m);
  const double w = 20.0;  // [m]
  sim::PrimitiveSpec near_plane;
  near_plane.name = "near";
  near_plane.type = sim::PrimitiveType::kPlane;
  near_plane.T_world_local = makePose(Mat3::Identity(), Vec3(-w / 2, 0, 2.0));
  near_plane.size = Vec3(w, 2 * w, 0);
  s->primitives.push_back(near_plane);
  sim::PrimitiveSpec far_plane;
  far_plane.name = "far";
  far_plane.type = sim::PrimitiveType::kPlane;
  far_plane.T_world_local = makePose(Mat3::Identity(), Vec3(0, 0, 4.0));
  far_plane.size = Vec3::Zero();  // unbounded
  s->primitives.push_back(far_plane);
  return sim::Scene(s);
}

/// A camera looking at twoPlaneScene() (z = 2 m where the ray goes left, z = 4 m right) and LiDAR
/// points on them with intensity 1 - texture (inverted contrast, as different modalities do).
inline CalibFrame twoPlaneFrame(const CameraModel& cam, const Pose& T_lidar_camera, int point_step_px = 2,
                                std::uint64_t seed = 1) {
  const sim::Scene scene = twoPlaneScene();
  auto surfaceAt = [&](const Vec2& px) {  // camera-frame point seen through a (sub)pixel
    const auto hit = scene.raycast(sim::Ray{Vec3::Zero(), *cam.unproject(px)});
    if (!hit) throw std::logic_error("twoPlaneFrame: a camera ray misses the far plane");
    return hit->p_world;
  };
  CalibFrame f;
  f.name = "synthetic";
  f.image = cv::Mat(cam.height, cam.width, CV_8UC1);
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x) {
      double acc = 0;
      for (int s = 0; s < 4; ++s) {  // 2x2 supersampling
        const Vec3 p = surfaceAt(Vec2(x - 0.25 + 0.5 * (s % 2), y - 0.25 + 0.5 * (s / 2)));
        acc += planeTexture(p.x(), p.y());
      }
      f.image.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>(std::lround(255 * acc / 4));
    }
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0, 0.02);
  for (int y = 0; y < cam.height; y += point_step_px)
    for (int x = 0; x < cam.width; x += point_step_px) {
      const Vec3 p_camera = surfaceAt(Vec2(x + 0.37, y + 0.61));
      f.points_lidar.push_back((T_lidar_camera * p_camera).cast<float>());
      f.intensity.push_back(static_cast<float>(100 * (1.0 - planeTexture(p_camera.x(), p_camera.y()) + noise(rng))));
    }
  return f;
}

/// Typical rig: LiDAR x forward, camera z forward, 10 cm apart.
inline Pose lidarCameraTruth() {
  Mat3 R;
  R << 0, 0, 1, -1, 0, 0, 0, -1, 0;  // camera axes in the LiDAR frame: x_c = -y_l, y_c = -z_l, z_c = x_l
  return makePose(R, Vec3(0.05, -0.1, 0.08));
}

/// Board poses around the optical axis at distance [d_min, d_max] with tilts up to tilt_deg,
/// board centre spread over the image.
inline std::vector<Pose> boardPoses(int n, int rows, int cols, double square_m, double d_min, double d_max,
                                    double tilt_deg, double spread, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<Pose> poses;
  const Vec3 centre_board((cols - 1) * square_m / 2, (rows - 1) * square_m / 2, 0);
  for (int i = 0; i < n; ++i) {
    const double d = d_min + (d_max - d_min) * (0.5 + 0.5 * u(rng));
    const Vec3 w(u(rng) * tilt_deg * M_PI / 180, u(rng) * tilt_deg * M_PI / 180, u(rng) * 0.3);
    const Mat3 R = expSO3(w);
    const Vec3 c(u(rng) * spread * d, u(rng) * spread * 0.75 * d, d);
    poses.push_back(makePose(R, c - R * centre_board));
  }
  return poses;
}

}  // namespace crackscan::calib::testing
