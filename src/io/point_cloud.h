#pragma once
// A framework-free point cloud with named scalar fields, used by the PCD/PLY readers/writers.
// Positions are always present; every other attribute is a named column of doubles (stored
// values keep their file type on write through `types`).
#include <Eigen/Core>
#include <map>
#include <string>
#include <vector>

namespace crackscan::io {

enum class ScalarType { kInt8, kUInt8, kInt16, kUInt16, kInt32, kUInt32, kFloat32, kFloat64 };

struct PointCloud {
  std::vector<Eigen::Vector3f> xyz;                   ///< [m]
  std::map<std::string, std::vector<double>> fields;  ///< e.g. "intensity", "red", "crack_prob"
  std::map<std::string, ScalarType> types;            ///< file type per field (default float32)

  std::size_t size() const { return xyz.size(); }
  bool has(const std::string& name) const { return fields.count(name) > 0; }
  /// Adds (or replaces) a field; throws std::invalid_argument if its length differs from size().
  void setField(const std::string& name, std::vector<double> values,
                ScalarType type = ScalarType::kFloat32);
  /// Throws std::out_of_range naming the field when absent.
  const std::vector<double>& field(const std::string& name) const;
  /// File type of a field (float32 when `types` has no entry).
  ScalarType typeOf(const std::string& name) const;
};

/// Bytes per value (1, 2, 4 or 8).
std::size_t scalarSize(ScalarType t);
/// "int8" ... "float64".
std::string toString(ScalarType t);

/// Range of one field over its finite values (`crackscan inspect --cloud`).
struct FieldRange {
  std::string name;
  ScalarType type = ScalarType::kFloat32;
  bool has_range = false;  ///< false when no value is finite
  double min = 0, max = 0;
};

struct CloudSummary {
  std::size_t points = 0, non_finite_points = 0;
  bool has_bounds = false;  ///< some position is finite
  Eigen::Vector3f min = Eigen::Vector3f::Zero(), max = Eigen::Vector3f::Zero();  ///< [m] over finite positions
  std::vector<FieldRange> fields;  ///< the named fields (not x y z), in name order
};
CloudSummary summarizeCloud(const PointCloud& cloud);

}  // namespace crackscan::io
