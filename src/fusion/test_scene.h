#pragma once
// Synthetic scene for the fusion tests and benchmark: a textured ground plane z = 0 and an
// axis-aligned box standing on it, cameras looking down at it. The geometry is a sim::Scene (a
// bounded plane and a box primitive) and every ray is cast by sim::Scene::raycast; the smooth
// texture and the crack band stay here as exact analytic functions of the surface point (sim's
// materials are procedural noise, and its cracks are draped polylines with round ends).
#include <opencv2/core.hpp>

#include <Eigen/Core>
#include <cmath>
#include <memory>
#include <optional>
#include <vector>

#include "core/camera.h"
#include "core/pose.h"
#include "io/point_cloud.h"
#include "sim/scene.h"
#include "sim/scene_spec.h"

namespace crackscan::fusion::testing {

struct TestSceneOptions {
  double plane_half = 0.5;                 ///< [m] plane is [-h, h]^2 at z = 0
  Eigen::Vector3d box_lo{-0.05, -0.05, 0.0}, box_hi{0.05, 0.05, 0.15};  ///< [m] box corners
  bool with_box = true;
  double crack_x = 0.2, crack_half_width = 0.01;  ///< [m] crack band |x - crack_x| < w on the plane
};

/// The scene as sim primitives: 0 the plane, 1 the box (when with_box).
inline sim::SceneSpec testSceneSpec(const TestSceneOptions& o) {
  sim::SceneSpec s;
  s.name = "fusion-test-scene";
  sim::MaterialSpec m;
  m.name = "plain";
  m.type = sim::MaterialType::kPlain;
  s.materials.push_back(m);
  sim::PrimitiveSpec plane;
  plane.name = "ground";
  plane.type = sim::PrimitiveType::kPlane;
  plane.size = Vec3(2 * o.plane_half, 2 * o.plane_half, 0);
  s.primitives.push_back(plane);
  if (o.with_box) {
    sim::PrimitiveSpec box;
    box.name = "box";
    box.type = sim::PrimitiveType::kBox;
    box.T_world_local = makePose(Mat3::Identity(), (o.box_lo + o.box_hi) / 2);
    box.size = o.box_hi - o.box_lo;
    box.is_object = true;
    s.primitives.push_back(box);
  }
  return s;
}

class TestScene {
 public:
  explicit TestScene(const TestSceneOptions& o = {})
      : o_(o), world_(std::make_shared<const sim::Scene>(std::make_shared<const sim::SceneSpec>(testSceneSpec(o)))) {}

  const TestSceneOptions& options() const { return o_; }
  const sim::Scene& world() const { return *world_; }

  /// Smooth texture (linear RGB in [0, 1]).
  static Eigen::Vector3d albedo(const Eigen::Vector3d& p) {
    return {0.5 + 0.3 * std::sin(2 * M_PI * p.x() / 0.25), 0.5 + 0.3 * std::cos(2 * M_PI * p.y() / 0.3),
            0.35 + 0.2 * std::sin(2 * M_PI * (p.x() + p.y()) / 0.4 + p.z() * 10)};
  }
  bool isCrack(const Eigen::Vector3d& p) const {
    return std::abs(p.z()) < 1e-6 && std::abs(p.x() - o_.crack_x) < o_.crack_half_width;
  }

  /// Outward normal of a sampled point: the face of the sim primitive it lies on (the box for
  /// points above the ground, else the plane: +z). Top edges count as top face.
  Eigen::Vector3d normalAt(const Eigen::Vector3d& p) const {
    const double e = 1e-6;
    if (o_.with_box && p.z() > e) {
      int face = -1;
      const Eigen::Vector3d q = world_->closestSurfacePoint(1, p, &face);
      if ((q - p).norm() < e && face >= 0 && face < 5) {
        Eigen::Vector3d n = Eigen::Vector3d::Zero();
        n[face / 2] = face % 2 == 0 ? 1.0 : -1.0;  // sim box faces: +x -x +y -y +z -z (axis-aligned here)
        const Eigen::Vector3d up = world_->closestSurfacePoint(1, p + Eigen::Vector3d(0, 0, 1));  // on the top face
        if (std::abs(p.z() - up.z()) < e) n = Eigen::Vector3d::UnitZ();
        return n;
      }
    }
    return {0, 0, 1};
  }

  /// Nearest hit distance along a unit ray, or nullopt.
  std::optional<double> raycast(const Eigen::Vector3d& o, const Eigen::Vector3d& d) const {
    const auto hit = world_->raycast(sim::Ray{o, d}, 1e-9);
    if (!hit) return std::nullopt;
    return hit->t;
  }

  /// Points on the plane (outside the box footprint) and on the box's five visible-able faces.
  std::vector<Eigen::Vector3f> samplePoints(double spacing) const {
    std::vector<Eigen::Vector3f> pts;
    const int n = static_cast<int>(std::floor(2 * o_.plane_half / spacing));
    for (int i = 0; i <= n; ++i)
      for (int j = 0; j <= n; ++j) {
        const double x = -o_.plane_half + i * spacing, y = -o_.plane_half + j * spacing;
        if (o_.with_box && x > o_.box_lo.x() && x < o_.box_hi.x() && y > o_.box_lo.y() && y < o_.box_hi.y()) continue;
        pts.emplace_back(static_cast<float>(x), static_cast<float>(y), 0.f);
      }
    if (!o_.with_box) return pts;
    const Eigen::Vector3d ext = o_.box_hi - o_.box_lo;
    // Faces: top (z = hi) and the four sides; the bottom lies on the ground.
    for (int face = 0; face < 5; ++face) {
      const int a = face == 0 ? 0 : (face <= 2 ? 1 : 0);  // first in-face axis
      const int b = face == 0 ? 1 : 2;                     // second in-face axis
      const int na = static_cast<int>(std::floor(ext[a] / spacing)), nb = static_cast<int>(std::floor(ext[b] / spacing));
      for (int i = 0; i <= na; ++i)
        for (int j = 0; j <= nb; ++j) {
          Eigen::Vector3d p = o_.box_lo;
          p[a] += i * spacing;
          p[b] += j * spacing;
          if (face == 0) p.z() = o_.box_hi.z();
          if (face == 1) p.x() = o_.box_lo.x();
          if (face == 2) p.x() = o_.box_hi.x();
          if (face == 3) p.y() = o_.box_lo.y();
          if (face == 4) p.y() = o_.box_hi.y();
          if (face != 0 && p.z() <= 1e-6) continue;
          pts.push_back(p.cast<float>());
        }
    }
    return pts;
  }

  /// True visibility of a point from a camera centre (first hit is the point itself).
  bool visibleFrom(const Eigen::Vector3d& c, const Eigen::Vector3d& p) const {
    const Eigen::Vector3d d = (p - c).normalized();
    const auto t = raycast(c, d);
    return t && std::abs(*t - (p - c).norm()) < 1e-4;
  }

  /// Renders BGR (8-bit, sRGB-free: colour = albedo * 255) and the crack mask (0/255).
  void render(const Pose& T_world_camera, const CameraModel& cam, cv::Mat* bgr, cv::Mat* mask) const {
    *bgr = cv::Mat(cam.height, cam.width, CV_8UC3, cv::Scalar(0, 0, 0));
    *mask = cv::Mat(cam.height, cam.width, CV_8UC1, cv::Scalar(0));
    const Eigen::Vector3d c = T_world_camera.translation();
    for (int v = 0; v < cam.height; ++v)
      for (int u = 0; u < cam.width; ++u) {
        const auto ray = cam.unproject(Vec2(u, v));
        if (!ray) continue;
        const auto hit = world_->raycast(sim::Ray{c, T_world_camera.linear() * *ray}, 1e-9);
        if (!hit) continue;
        const Eigen::Vector3d a = albedo(hit->p_world);
        bgr->at<cv::Vec3b>(v, u) = cv::Vec3b(cv::saturate_cast<uchar>(a.z() * 255), cv::saturate_cast<uchar>(a.y() * 255),
                                              cv::saturate_cast<uchar>(a.x() * 255));
        if (isCrack(hit->p_world)) mask->at<uchar>(v, u) = 255;
      }
  }

 private:
  TestSceneOptions o_;
  std::shared_ptr<const sim::Scene> world_;
};

/// Camera at `centre` looking at `target` (camera z forward, y down, x right; world z up).
inline Pose lookAt(const Eigen::Vector3d& centre, const Eigen::Vector3d& target) {
  const Eigen::Vector3d z = (target - centre).normalized();
  Eigen::Vector3d up(0, 1, 0);
  if (std::abs(z.dot(up)) > 0.95) up = Eigen::Vector3d(1, 0, 0);
  const Eigen::Vector3d x = up.cross(z).normalized();  // x right
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d R;
  R.col(0) = x;
  R.col(1) = y;
  R.col(2) = z;
  return makePose(R, centre);
}

inline CameraModel smallCamera(int w = 320, int h = 240, double f = 300) {
  CameraModel c;
  c.width = w;
  c.height = h;
  c.fx = c.fy = f;
  c.cx = (w - 1) / 2.0;
  c.cy = (h - 1) / 2.0;
  c.dist = {-0.05, 0.01, 0.0005, -0.0005, 0.0};
  return c;
}

inline io::PointCloud toCloud(const std::vector<Eigen::Vector3f>& pts) {
  io::PointCloud c;
  c.xyz = pts;
  return c;
}

}  // namespace crackscan::fusion::testing
