#include "measure/geometry.h"

#include <Eigen/Eigenvalues>

#include <cmath>
#include <limits>
#include <stdexcept>

#include "core/voxel_key.h"

namespace crackscan::measure {

std::optional<Plane> fitPlane(const std::vector<Vec3>& points) {
  if (points.size() < 3) return std::nullopt;
  Vec3 c = Vec3::Zero();
  for (const Vec3& p : points) c += p;
  c /= static_cast<double>(points.size());
  Mat3 cov = Mat3::Zero();
  for (const Vec3& p : points) {
    const Vec3 d = p - c;
    cov += d * d.transpose();
  }
  cov /= static_cast<double>(points.size());
  const Eigen::SelfAdjointEigenSolver<Mat3> es(cov);
  const Vec3 ev = es.eigenvalues();  // ascending
  // Collinear (or coincident) points: the two smallest spreads are both ~0.
  if (!(ev(1) > 1e-12 * std::max(ev(2), 1e-30)) || !(ev(2) > 0)) return std::nullopt;
  Plane pl;
  pl.n = es.eigenvectors().col(0).normalized();
  pl.d = -pl.n.dot(c);
  pl.centroid = c;
  pl.points = points.size();
  pl.rms_m = std::sqrt(std::max(ev(0), 0.0));
  return pl;
}

std::optional<Vec3> intersectRayPlane(const Vec3& origin, const Vec3& dir, const Plane& plane, double min_cos) {
  const double dn = plane.n.dot(dir);
  if (std::abs(dn) < min_cos * dir.norm()) return std::nullopt;
  const double t = -(plane.n.dot(origin) + plane.d) / dn;
  if (!(t > 0)) return std::nullopt;
  return origin + t * dir;
}

std::optional<Vec3> pixelToPlane(const CameraModel& camera, const Pose& T_world_camera, const Vec2& pixel,
                                 const Plane& plane) {
  const auto ray_c = camera.unproject(pixel);
  if (!ray_c) return std::nullopt;
  return intersectRayPlane(T_world_camera.translation(), T_world_camera.linear() * *ray_c, plane);
}

PointGrid::PointGrid(const std::vector<Eigen::Vector3f>& points, double cell_m) : points_(&points), cell_(cell_m) {
  if (!(cell_m > 0)) throw std::invalid_argument("PointGrid: cell size must be positive");
  cells_.reserve(points.size() / 4 + 1);
  for (std::uint32_t i = 0; i < points.size(); ++i) {
    const auto& p = points[i];
    if (!p.allFinite()) continue;
    cells_[key(static_cast<int>(std::floor(p.x() / cell_)), static_cast<int>(std::floor(p.y() / cell_)),
               static_cast<int>(std::floor(p.z() / cell_)))]
        .push_back(i);
  }
}

std::int64_t PointGrid::key(int x, int y, int z) const {
  return static_cast<std::int64_t>(packVoxelKey(x, y, z));
}

std::vector<std::uint32_t> PointGrid::radius(const Vec3& p, double r) const {
  std::vector<std::uint32_t> out;
  if (!points_ || !(r > 0)) return out;
  const int x0 = static_cast<int>(std::floor((p.x() - r) / cell_)), x1 = static_cast<int>(std::floor((p.x() + r) / cell_));
  const int y0 = static_cast<int>(std::floor((p.y() - r) / cell_)), y1 = static_cast<int>(std::floor((p.y() + r) / cell_));
  const int z0 = static_cast<int>(std::floor((p.z() - r) / cell_)), z1 = static_cast<int>(std::floor((p.z() + r) / cell_));
  const Eigen::Vector3f pf = p.cast<float>();
  const float r2 = static_cast<float>(r * r);
  for (int x = x0; x <= x1; ++x)
    for (int y = y0; y <= y1; ++y)
      for (int z = z0; z <= z1; ++z) {
        const auto it = cells_.find(key(x, y, z));
        if (it == cells_.end()) continue;
        for (std::uint32_t i : it->second)
          if (((*points_)[i] - pf).squaredNorm() <= r2) out.push_back(i);
      }
  return out;
}

long PointGrid::nearest(const Vec3& p, double max_m) const {
  long best = -1;
  double bd = std::numeric_limits<double>::infinity();
  for (std::uint32_t i : radius(p, max_m)) {
    const double d = ((*points_)[i].cast<double>() - p).squaredNorm();
    if (d < bd) {
      bd = d;
      best = i;
    }
  }
  return best;
}

}  // namespace crackscan::measure
