#include "lio/plane.h"

#include <algorithm>
#include <cmath>

namespace crackscan::lio {
namespace {

template <typename Get>
std::optional<Plane> fit(std::size_t n, Get get, double threshold, double min_spread, double max_curvature,
                         int anchor) {
  if (n < 3) return std::nullopt;
  Vec3 mean = Vec3::Zero();
  for (std::size_t i = 0; i < n; ++i) mean += get(i);
  mean /= static_cast<double>(n);
  Mat3 cov = Mat3::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3 d = get(i) - mean;
    cov += d * d.transpose();
  }
  const Vec3 ev = symmetricEigenvalues(cov);  // ascending
  // Collinear (or coincident) neighbours do not define a plane.
  if (!(ev(1) > 1e-6 * ev(2))) return std::nullopt;
  if (ev(1) < 4.0 * ev(0) || ev(1) < min_spread * min_spread * static_cast<double>(n)) return std::nullopt;
  if (max_curvature > 0 && ev(0) > max_curvature * max_curvature * ev(1)) return std::nullopt;
  Plane pl;
  pl.normal = eigenvectorOf(cov, ev(0));  // ev(1) >= 4 ev(0): well separated
  pl.d = -pl.normal.dot(mean);
  for (std::size_t i = 0; i < n; ++i) {
    const double a = std::abs(pl.signedDistance(get(i)));
    pl.max_abs_dist = std::max(pl.max_abs_dist, a);
    if (a > threshold) return std::nullopt;
  }
  if (anchor > 0 && static_cast<std::size_t>(anchor) < n) {
    // Offset through the nearest neighbours only (see plane.h): on a curved surface the mean of
    // all neighbours lies off the surface by about a^2 / 6r at the query.
    Vec3 c = Vec3::Zero();
    for (int i = 0; i < anchor; ++i) c += get(static_cast<std::size_t>(i));
    pl.d = -pl.normal.dot(c / static_cast<double>(anchor));
  }
  return pl;
}

}  // namespace

Vec3 symmetricEigenvalues(const Mat3& C) {
  // C = m I + sqrt(p) B with tr(B) = 0 and |B|_F^2 = 6; the eigenvalues are
  // m + 2 sqrt(p) cos(phi + 2 pi k / 3), phi = acos(det(B) / 2) / 3 (Smith 1961).
  const double m = C.trace() / 3.0;
  const double a = C(0, 0) - m, b = C(1, 1) - m, c = C(2, 2) - m;
  const double x = C(0, 1), y = C(0, 2), z = C(1, 2);
  const double p2 = a * a + b * b + c * c + 2.0 * (x * x + y * y + z * z);
  if (!(p2 > 1e-300)) return Vec3::Constant(m);  // a multiple of the identity
  const double p = std::sqrt(p2 / 6.0);
  // det(C - m I) / p^3 / 2
  const double det = a * (b * c - z * z) - x * (x * c - z * y) + y * (x * z - b * y);
  const double r = std::clamp(det / (2.0 * p * p * p), -1.0, 1.0);
  const double phi = std::acos(r) / 3.0;
  const double hi = m + 2.0 * p * std::cos(phi);
  const double lo = m + 2.0 * p * std::cos(phi + 2.0 * M_PI / 3.0);
  return Vec3(lo, 3.0 * m - hi - lo, hi);
}

Vec3 eigenvectorOf(const Mat3& C, double lambda) {
  const Mat3 K = C - lambda * Mat3::Identity();
  const Vec3 c01 = K.row(0).transpose().cross(K.row(1).transpose());
  const Vec3 c02 = K.row(0).transpose().cross(K.row(2).transpose());
  const Vec3 c12 = K.row(1).transpose().cross(K.row(2).transpose());
  const double n01 = c01.squaredNorm(), n02 = c02.squaredNorm(), n12 = c12.squaredNorm();
  const Vec3& v = n01 >= n02 ? (n01 >= n12 ? c01 : c12) : (n02 >= n12 ? c02 : c12);
  const double nv = std::max({n01, n02, n12});
  if (!(nv > 0)) return Vec3::UnitZ();  // lambda of multiplicity > 1: any vector of the space
  return v / std::sqrt(nv);
}

std::optional<Plane> fitPlane(const std::vector<Vec3>& points, double threshold, double min_spread,
                              double max_curvature, int anchor) {
  return fit(points.size(), [&](std::size_t i) -> const Vec3& { return points[i]; }, threshold, min_spread,
             max_curvature, anchor);
}

std::optional<Plane> fitPlane(const std::vector<Neighbor>& neighbors, double threshold, double min_spread,
                              double max_curvature, int anchor) {
  return fit(neighbors.size(), [&](std::size_t i) -> const Vec3& { return neighbors[i].p; }, threshold,
             min_spread, max_curvature, anchor);
}

}  // namespace crackscan::lio
