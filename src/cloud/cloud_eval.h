#pragma once
// Point-cloud quality metrics (paper section 4.2; issue 3): surface density within a radius,
// roughness (distance of a point to the best-fit plane of its neighbours), and, for simulated
// data, the distance of each point to the true surfaces and the object's dimensions measured
// from two fitted face planes. Ground-truth shapes come from the simulator's object.json.
#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "core/pose.h"

namespace crackscan::cloud {

/// One analytic ground-truth surface (object.json "primitives").
struct GtPrimitive {
  enum class Type { kBox, kPlane, kCylinder } type = Type::kBox;
  std::string name;
  bool object = false;              ///< marked `object: true` in the scene
  Pose T_world_local = Pose::Identity();
  Vec3 size = Vec3::Zero();         ///< [m] box: full extents; plane: x, y extents (z unused)
  double radius = 0, height = 0;    ///< [m] cylinder (axis = local z, centred)
  /// Unsigned distance [m] from a world point to this primitive's surface.
  double distance(const Vec3& p_world) const;
};

/// Reads the simulator's object.json; throws std::runtime_error naming the file and entry.
std::vector<GtPrimitive> readGtPrimitives(const std::string& path);

struct CloudEvalOptions {
  double density_radius_m = 0.010;     ///< [m] paper: points per m^2 within 10 mm
  double roughness_radius_m = 0.010;   ///< [m] neighbourhood of the local plane
  int roughness_min_neighbors = 6;     ///< fewer: no roughness value at that point
  std::size_t max_queries = 20000;     ///< density / roughness at this many evenly strided points (0 = all)
  double object_band_m = 0.02;         ///< [m] points this close to an object primitive are "object" points
  double face_band_m = 0.01;           ///< [m] face-plane fit: points within this of the true face ...
  double face_margin_m = 0.01;         ///< [m] ... and this far inside the face's edges
  int face_min_points = 50;            ///< fewer: that dimension is not measured
  void check() const;                  ///< throws std::invalid_argument naming the field
};

struct Distribution {
  std::size_t n = 0;
  double mean = 0, median = 0, p95 = 0, max = 0, rms = 0;
};
Distribution distributionOf(std::vector<double> v);

/// One box dimension measured between two opposite faces.
struct DimensionResult {
  std::string primitive, axis;     ///< e.g. "slab", "width" (axis name by extent: length/width/thickness)
  bool measured = false;           ///< false: a face had fewer than face_min_points (values NaN)
  double true_m = 0, measured_m = 0, error_m = 0;
  double normal_angle_deg = 0;     ///< angle between the two fitted face normals (parallelism)
  std::size_t points_a = 0, points_b = 0;
  double rms_a_m = 0, rms_b_m = 0; ///< plane-fit residual RMS per face
};

struct CloudMetrics {
  std::size_t points = 0, object_points = 0;
  Distribution density_per_m2;     ///< over the queried object points (all points without GT)
  Distribution roughness_m;        ///< [m] |distance to the local best-fit plane|
  std::optional<Distribution> gt_distance_m;         ///< every point to the nearest true surface
  std::optional<Distribution> gt_distance_object_m;  ///< object points only
  std::vector<DimensionResult> dimensions;  ///< every dimension of every object box (measured or not)
};

/// Plane n.x + d = 0 (unit n) through points by PCA after `rounds` of 3-sigma outlier rejection.
/// Returns false for fewer than 3 points.
bool fitPlanePca(const std::vector<Vec3>& points, Vec3* n, double* d, double* rms, int rounds = 2);

/// Density and roughness (always); GT distances and dimensions when `gt` is non-empty (points
/// must be in the GT world frame).
CloudMetrics evaluateCloud(const std::vector<Eigen::Vector3f>& xyz, const std::vector<GtPrimitive>& gt,
                           const CloudEvalOptions& options);

}  // namespace crackscan::cloud
