#pragma once
// Synthetic scene for the fusion tests and benchmark: a textured ground plane z = 0 and an
// axis-aligned box standing on it, cameras looking down at it, and an exact ray-cast renderer.
#include <opencv2/core.hpp>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <vector>

#include "core/camera.h"
#include "core/pose.h"
#include "io/point_cloud.h"

namespace crackscan::fusion::testing {

struct TestScene {
  double plane_half = 0.5;                 ///< [m] plane is [-h, h]^2 at z = 0
  Eigen::Vector3d box_lo{-0.05, -0.05, 0.0}, box_hi{0.05, 0.05, 0.15};
  bool with_box = true;
  double crack_x = 0.2, crack_half_width = 0.01;  ///< crack band |x - crack_x| < w on the plane

  /// Smooth texture (linear RGB in [0, 1]).
  static Eigen::Vector3d albedo(const Eigen::Vector3d& p) {
    return {0.5 + 0.3 * std::sin(2 * M_PI * p.x() / 0.25), 0.5 + 0.3 * std::cos(2 * M_PI * p.y() / 0.3),
            0.35 + 0.2 * std::sin(2 * M_PI * (p.x() + p.y()) / 0.4 + p.z() * 10)};
  }
  bool isCrack(const Eigen::Vector3d& p) const {
    return std::abs(p.z()) < 1e-6 && std::abs(p.x() - crack_x) < crack_half_width;
  }

  /// Outward normal of a sampled point (plane: +z; box: its face).
  Eigen::Vector3d normalAt(const Eigen::Vector3d& p) const {
    const double e = 1e-6;
    if (with_box && p.z() > e) {
      if (std::abs(p.z() - box_hi.z()) < e) return {0, 0, 1};
      if (std::abs(p.x() - box_lo.x()) < e) return {-1, 0, 0};
      if (std::abs(p.x() - box_hi.x()) < e) return {1, 0, 0};
      if (std::abs(p.y() - box_lo.y()) < e) return {0, -1, 0};
      if (std::abs(p.y() - box_hi.y()) < e) return {0, 1, 0};
    }
    return {0, 0, 1};
  }

  /// Nearest hit distance along a unit ray, or nullopt.
  std::optional<double> raycast(const Eigen::Vector3d& o, const Eigen::Vector3d& d) const {
    double best = std::numeric_limits<double>::infinity();
    if (std::abs(d.z()) > 1e-12) {
      const double t = -o.z() / d.z();
      const Eigen::Vector3d p = o + t * d;
      if (t > 1e-9 && std::abs(p.x()) <= plane_half && std::abs(p.y()) <= plane_half) best = t;
    }
    if (with_box) {
      double t0 = 0, t1 = std::numeric_limits<double>::infinity();
      bool hit = true;
      for (int a = 0; a < 3 && hit; ++a) {
        if (std::abs(d[a]) < 1e-12) {
          if (o[a] < box_lo[a] || o[a] > box_hi[a]) hit = false;
          continue;
        }
        double ta = (box_lo[a] - o[a]) / d[a], tb = (box_hi[a] - o[a]) / d[a];
        if (ta > tb) std::swap(ta, tb);
        t0 = std::max(t0, ta);
        t1 = std::min(t1, tb);
        if (t0 > t1) hit = false;
      }
      if (hit && t0 > 1e-9) best = std::min(best, t0);
    }
    if (std::isinf(best)) return std::nullopt;
    return best;
  }

  /// Points on the plane (outside the box footprint) and on the box's five visible-able faces.
  std::vector<Eigen::Vector3f> samplePoints(double spacing) const {
    std::vector<Eigen::Vector3f> pts;
    const int n = static_cast<int>(std::floor(2 * plane_half / spacing));
    for (int i = 0; i <= n; ++i)
      for (int j = 0; j <= n; ++j) {
        const double x = -plane_half + i * spacing, y = -plane_half + j * spacing;
        if (with_box && x > box_lo.x() && x < box_hi.x() && y > box_lo.y() && y < box_hi.y()) continue;
        pts.emplace_back(static_cast<float>(x), static_cast<float>(y), 0.f);
      }
    if (!with_box) return pts;
    const Eigen::Vector3d ext = box_hi - box_lo;
    // Faces: top (z = hi) and the four sides; the bottom lies on the ground.
    for (int face = 0; face < 5; ++face) {
      const int a = face == 0 ? 0 : (face <= 2 ? 1 : 0);  // first in-face axis
      const int b = face == 0 ? 1 : 2;                     // second in-face axis
      const int na = static_cast<int>(std::floor(ext[a] / spacing)), nb = static_cast<int>(std::floor(ext[b] / spacing));
      for (int i = 0; i <= na; ++i)
        for (int j = 0; j <= nb; ++j) {
          Eigen::Vector3d p = box_lo;
          p[a] += i * spacing;
          p[b] += j * spacing;
          if (face == 0) p.z() = box_hi.z();
          if (face == 1) p.x() = box_lo.x();
          if (face == 2) p.x() = box_hi.x();
          if (face == 3) p.y() = box_lo.y();
          if (face == 4) p.y() = box_hi.y();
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
        const Eigen::Vector3d d = T_world_camera.linear() * *ray;
        const auto t = raycast(c, d);
        if (!t) continue;
        const Eigen::Vector3d p = c + *t * d;
        const Eigen::Vector3d a = albedo(p);
        bgr->at<cv::Vec3b>(v, u) = cv::Vec3b(cv::saturate_cast<uchar>(a.z() * 255), cv::saturate_cast<uchar>(a.y() * 255),
                                              cv::saturate_cast<uchar>(a.x() * 255));
        if (isCrack(p)) mask->at<uchar>(v, u) = 255;
      }
  }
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
