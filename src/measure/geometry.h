#pragma once
// Geometry of the 3D width measurement: a radius-search grid over the semantic cloud, least-squares
// plane fit, camera ray / plane intersection.
#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <unordered_map>
#include <vector>

#include "core/camera.h"
#include "core/pose.h"

namespace crackscan::measure {

/// Plane n . p + d = 0 with |n| = 1 (paper: a x + b y + c z + d = 0).
struct Plane {
  Vec3 n = Vec3::UnitZ();
  double d = 0;
  Vec3 centroid = Vec3::Zero();  ///< [m] mean of the fitted points
  double rms_m = 0;              ///< [m] RMS point-to-plane distance of the fitted points
  std::size_t points = 0;        ///< points used
  double signedDistance(const Vec3& p) const { return n.dot(p) + d; }
};

/// Total least squares plane (smallest eigenvector of the covariance); nullopt for < 3 points or
/// collinear points.
std::optional<Plane> fitPlane(const std::vector<Vec3>& points);

/// Intersection of the ray origin + t dir (t > 0) with the plane; nullopt when parallel
/// (|cos| < min_cos) or behind the origin.
std::optional<Vec3> intersectRayPlane(const Vec3& origin, const Vec3& dir, const Plane& plane, double min_cos = 1e-6);

/// Pixel (distorted image coordinates) -> world point on the plane, through the full camera model.
std::optional<Vec3> pixelToPlane(const CameraModel& camera, const Pose& T_world_camera, const Vec2& pixel,
                                 const Plane& plane);

/// Uniform hash grid for radius queries over a fixed point set.
class PointGrid {
 public:
  PointGrid() = default;
  /// cell_m: grid cell size [m] (about the typical query radius).
  PointGrid(const std::vector<Eigen::Vector3f>& points, double cell_m);
  /// Indices of the points within radius_m of p (unordered).
  std::vector<std::uint32_t> radius(const Vec3& p, double radius_m) const;
  /// Nearest point within max_m, or -1.
  long nearest(const Vec3& p, double max_m) const;
  std::size_t size() const { return points_ ? points_->size() : 0; }
  const Eigen::Vector3f& point(std::size_t i) const { return (*points_)[i]; }

 private:
  std::int64_t key(int x, int y, int z) const;
  const std::vector<Eigen::Vector3f>* points_ = nullptr;
  double cell_ = 0.01;
  std::unordered_map<std::int64_t, std::vector<std::uint32_t>> cells_;
};

}  // namespace crackscan::measure
