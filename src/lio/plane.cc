#include "lio/plane.h"

#include <Eigen/Eigenvalues>
#include <cmath>

namespace crackscan::lio {
namespace {

template <typename Get>
std::optional<Plane> fit(std::size_t n, Get get, double threshold, double min_spread) {
  if (n < 3) return std::nullopt;
  Vec3 mean = Vec3::Zero();
  for (std::size_t i = 0; i < n; ++i) mean += get(i);
  mean /= static_cast<double>(n);
  Mat3 cov = Mat3::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3 d = get(i) - mean;
    cov += d * d.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Mat3> es;
  es.computeDirect(cov);  // closed-form 3x3 (much faster than the iterative solver)
  const Vec3 ev = es.eigenvalues();  // ascending
  // Collinear (or coincident) neighbours do not define a plane.
  if (!(ev(1) > 1e-6 * ev(2))) return std::nullopt;
  if (ev(1) < 4.0 * ev(0) || ev(1) < min_spread * min_spread * static_cast<double>(n)) return std::nullopt;
  Plane pl;
  pl.normal = es.eigenvectors().col(0).normalized();
  pl.d = -pl.normal.dot(mean);
  for (std::size_t i = 0; i < n; ++i) {
    const double a = std::abs(pl.signedDistance(get(i)));
    pl.max_abs_dist = std::max(pl.max_abs_dist, a);
    if (a > threshold) return std::nullopt;
  }
  return pl;
}

}  // namespace

std::optional<Plane> fitPlane(const std::vector<Vec3>& points, double threshold, double min_spread) {
  return fit(points.size(), [&](std::size_t i) -> const Vec3& { return points[i]; }, threshold, min_spread);
}

std::optional<Plane> fitPlane(const std::vector<Neighbor>& neighbors, double threshold, double min_spread) {
  return fit(neighbors.size(), [&](std::size_t i) -> const Vec3& { return neighbors[i].p; }, threshold,
             min_spread);
}

}  // namespace crackscan::lio
