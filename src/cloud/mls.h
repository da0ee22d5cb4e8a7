#pragma once
// Moving Least Squares smoothing with projection (Alexa et al. 2003; the variant of PCL's
// MovingLeastSquares with orthogonal projection and no upsampling): per point, a plane through
// the neighbours within the radius, a weighted polynomial height field over it, the point moved
// onto that surface and its normal taken from it. Own code because PCL's took 40 s of the
// walkway-slab run's 190 s (kd-tree radius searches); a hash grid of radius-sized cells and one
// task per block of points do the same work several times faster.
#include <Eigen/Core>

#include <cstdint>
#include <vector>

namespace crackscan::cloud {

struct MlsOptions {
  double radius_m = 0.02;  ///< [m] neighbourhood radius; also the Gaussian weight's h (w = exp(-d^2 / h^2))
  int order = 2;           ///< polynomial order (0 or 1: projection onto the plane)
  void check() const;      ///< throws std::invalid_argument naming the field
};

struct MlsResult {
  /// Input indices of the points kept (input order): points with fewer than 3 neighbours
  /// (themselves included) within the radius are dropped, as in PCL.
  std::vector<std::uint32_t> kept;
  std::vector<Eigen::Vector3f> points;   ///< projected, one per kept index
  std::vector<Eigen::Vector3f> normals;  ///< unit surface normals (sign as the eigen-solver gives it)
};

/// Smooths `points` [m]; the result does not depend on the number of threads.
MlsResult movingLeastSquares(const std::vector<Eigen::Vector3f>& points, const MlsOptions& options = {});

}  // namespace crackscan::cloud
