#pragma once
// Plane fit of the point-to-plane measurement (FAST-LIO eq. 12-13: n^T (p - q) = 0 from the
// k nearest map points).
#include <optional>
#include <vector>

#include "core/pose.h"
#include "lio/voxel_map.h"

namespace crackscan::lio {

struct Plane {
  Vec3 normal = Vec3::UnitZ();  ///< unit
  double d = 0;                 ///< [m] plane: normal . x + d = 0
  double max_abs_dist = 0;      ///< [m] largest neighbour distance to the plane
  double signedDistance(const Vec3& p) const { return normal.dot(p) + d; }
};

/// Least-squares (PCA) plane through `points`. Valid only when there are >= 3 points, every
/// point lies within `threshold` [m] of the plane, and the points span two dimensions: the
/// standard deviation along the second principal axis is >= `min_spread` [m] and >= 2x the
/// thickness. (Neighbours taken from one LiDAR ring are collinear; their "plane" normal is noise.)
/// With max_curvature > 0 the neighbourhood must also be flat relative to its size: RMS distance
/// to the plane / std along the second axis = sqrt(l0 / l1) <= max_curvature. On a curved surface
/// of radius r sampled over a half-width a the ratio is about 0.26 a / r (parabola y = x^2 / 2r over
/// uniform x in [-a, a]), and the plane through the neighbours' mean misses the surface at the
/// query by about a^2 / 6r: a biased residual (2.7 mm for a = 7 cm on a 0.3 m pier, 5.5 mm for
/// a = 10 cm). With anchor = m > 0 (and m < size) the plane keeps the PCA normal of all points but
/// passes through the mean of the first m points (the nearest, as knn returns them), which are
/// within about the map voxel of the query: the offset bias falls to about (voxel)^2 / 6r.
/// Validity (threshold, max_abs_dist) is tested against the least-squares plane.
std::optional<Plane> fitPlane(const std::vector<Vec3>& points, double threshold, double min_spread = 0.0,
                              double max_curvature = 0.0, int anchor = 0);
std::optional<Plane> fitPlane(const std::vector<Neighbor>& neighbors, double threshold, double min_spread = 0.0,
                              double max_curvature = 0.0, int anchor = 0);

/// Eigenvalues of a symmetric 3x3 matrix in ascending order, closed form (trigonometric
/// solution of the characteristic cubic). About 3x faster than Eigen's computeDirect, which also
/// forms all three eigenvectors; the plane fit needs only the smallest one.
Vec3 symmetricEigenvalues(const Mat3& C);
/// Unit eigenvector of symmetric C for its eigenvalue `lambda`: the largest cross product of two
/// rows of C - lambda I. Accurate when lambda is well separated from the other eigenvalues.
Vec3 eigenvectorOf(const Mat3& C, double lambda);

}  // namespace crackscan::lio
