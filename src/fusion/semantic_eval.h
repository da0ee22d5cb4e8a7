#pragma once
// Evaluation of a fused cloud against the simulator's ground truth (cracks.json): per-point crack
// ground truth from the true crack footprints, precision / recall / IoU overall and by width class,
// observed fraction, and colour error against a reference colour where one is given.
#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/pose.h"
#include "io/point_cloud.h"

namespace crackscan::fusion {

/// One ground-truth crack: dense polyline on the surface with the local width.
struct GtCrack {
  int id = 0;
  std::string name;
  std::vector<Vec3> points;   ///< [m] world
  std::vector<Vec3> normals;  ///< outward surface normal per point
  std::vector<double> width_mm;
};

/// Reads the simulator's cracks.json ({"cracks": [{"id", "name", "polyline": [{"p", "n",
/// "width_mm"}...]}]}); throws std::runtime_error naming the file and the bad entry.
std::vector<GtCrack> readGtCracks(const std::string& path);

struct SemanticEvalOptions {
  /// A point is a crack point when its distance to the crack's centre line, measured in the
  /// surface's tangent plane, is below half the local width plus this [m] (0 = exact footprint).
  double tolerance_m = 0.0;
  /// ... and its offset along the surface normal is below this [m] (cloud noise, crack depth).
  double normal_tolerance_m = 0.01;
  /// Width classes [mm]: [0, e0), [e0, e1), ..., [e_last, inf).
  std::vector<double> width_edges_mm{0.2, 0.5, 1.0};
  /// Predicted crack points are assigned the width class of the nearest crack within this [m]
  /// (for per-class precision); farther ones count in the class "none".
  double class_radius_m = 0.02;
  /// "Resolvable" crack points: local crack width >= this x the local point spacing (issue 7's
  /// target class); needs per-point spacing (localPointSpacing).
  double resolvable_factor = 2.0;
  /// Leave unobserved points (view_count 0) out of every figure (a short recording that sees only
  /// part of the object); `all` then equals `observed_only`.
  bool observed_only = false;
  void check() const;
};

/// Per-point ground truth.
struct PointGroundTruth {
  std::vector<std::uint8_t> is_crack;
  /// Local width [mm] of the nearest crack within class_radius_m (NaN when none).
  std::vector<float> nearest_width_mm;
  std::vector<float> distance_m;  ///< tangential distance to the nearest centre line (inf when none near)
};

PointGroundTruth crackGroundTruth(const std::vector<Eigen::Vector3f>& xyz, const std::vector<GtCrack>& cracks,
                                  const SemanticEvalOptions& options);

struct BinaryMetrics {
  std::size_t tp = 0, fp = 0, fn = 0, tn = 0;
  double precision = 0, recall = 0, iou = 0;  ///< 0 when undefined (no positives)
  void finalize();
};

struct WidthClassMetrics {
  std::string name;  ///< e.g. "[0.2, 0.5) mm" or "none"
  double lo_mm = 0, hi_mm = 0;
  std::size_t gt_points = 0;
  BinaryMetrics m;   ///< tp/fn from the GT points of this class, fp from predicted points assigned to it
  double median_spacing_mm = 0;  ///< median local point spacing at the class's GT points (0 = unknown)
  std::size_t resolvable_gt_points = 0;  ///< GT points whose width >= resolvable_factor x local spacing
};

struct ColourError {
  std::size_t points = 0;
  double mae = 0;              ///< [0-255] mean absolute error over channels
  double mae_after_gain = 0;   ///< after the least-squares gain per channel (shading differs)
  std::array<double, 3> gain{1, 1, 1};
};

struct SemanticMetrics {
  std::size_t points = 0, observed = 0, gt_crack_points = 0, predicted_crack_points = 0;
  double observed_fraction = 0;
  BinaryMetrics all;             ///< over all points (unobserved points count as predicted non-crack)
  BinaryMetrics observed_only;   ///< over observed points only
  /// Over points whose (nearest) crack is >= resolvable_factor x the local point spacing wide:
  /// GT points there, and predicted points assigned to such a crack (empty without spacing).
  BinaryMetrics resolvable;
  std::size_t resolvable_gt_points = 0;
  double median_spacing_near_cracks_mm = 0;
  std::vector<WidthClassMetrics> by_width;
  std::optional<ColourError> colour;
};

/// predicted: crack_label per point; view_count: 0 = unobserved (may be empty: all observed);
/// local_spacing_m: per point (NaN = unknown; may be empty: no resolvable / spacing figures).
SemanticMetrics evaluateSemantic(const std::vector<std::uint8_t>& predicted, const std::vector<std::uint16_t>& view_count,
                                 const PointGroundTruth& gt, const SemanticEvalOptions& options,
                                 const std::vector<float>& local_spacing_m = {});

/// Local point spacing [m] at the points with `where` set (NaN elsewhere): sqrt(pi r_k^2 / k) with
/// r_k the distance to the k-th nearest neighbour (a regular grid of spacing s gives ~0.9 s).
std::vector<float> localPointSpacing(const std::vector<Eigen::Vector3f>& xyz, const std::vector<std::uint8_t>& where,
                                     int k = 16);

/// Reads crack_label (or crack_prob >= 0.5) and view_count from a fused cloud.
void labelsFromCloud(const io::PointCloud& cloud, std::vector<std::uint8_t>* predicted,
                     std::vector<std::uint16_t>* view_count);

/// Colour error of observed points against reference colours (0-255 RGB); reference NaN = none.
ColourError colourError(const std::vector<std::array<std::uint8_t, 3>>& fused,
                        const std::vector<Eigen::Vector3f>& reference, const std::vector<std::uint16_t>& view_count);

/// A cloud evaluated at two tolerances (strict, then tolerant), the per-point local spacing
/// computed once from the strict ground truth (it does not depend on the tolerance).
struct SemanticEvalPair {
  double median_spacing_m = 0;  ///< median point spacing of the whole cloud (medianPointSpacing)
  double strict_tolerance_m = 0, tolerant_tolerance_m = 0;
  SemanticMetrics strict, tolerant;
};

/// options.tolerance_m is replaced by each tolerance; tolerant_tolerance_m < 0 = the median point
/// spacing. Labels and view counts from labelsFromCloud.
SemanticEvalPair evaluateSemanticAtTwoTolerances(const io::PointCloud& cloud, const std::vector<GtCrack>& cracks,
                                                 SemanticEvalOptions options, double strict_tolerance_m,
                                                 double tolerant_tolerance_m);

/// {"tp", "fp", "fn", "tn", "precision", "recall", "iou"}.
nlohmann::json toJson(const BinaryMetrics& m);
/// Metrics at one tolerance as `crackscan eval semantic --json` writes them ("strict"/"tolerant").
nlohmann::json toJson(const SemanticMetrics& m, double tolerance_m, double resolvable_factor);
/// {"points", "mae_255", "mae_after_gain_255", "gain_rgb", "note"} (reference = scene albedo).
nlohmann::json toJson(const ColourError& e);
/// Fused colours (red, green, blue fields; black without them) as 0-255 RGB.
std::vector<std::array<std::uint8_t, 3>> rgbFromCloud(const io::PointCloud& cloud);

}  // namespace crackscan::fusion
