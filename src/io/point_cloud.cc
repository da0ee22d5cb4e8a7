#include "io/point_cloud.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace crackscan::io {

void PointCloud::setField(const std::string& name, std::vector<double> values, ScalarType type) {
  if (values.size() != xyz.size())
    throw std::invalid_argument("PointCloud::setField: field '" + name + "' has " +
                                std::to_string(values.size()) + " values for " +
                                std::to_string(xyz.size()) + " points");
  if (name == "x" || name == "y" || name == "z")
    throw std::invalid_argument("PointCloud::setField: '" + name + "' is a position, use xyz");
  fields[name] = std::move(values);
  types[name] = type;
}

const std::vector<double>& PointCloud::field(const std::string& name) const {
  auto it = fields.find(name);
  if (it == fields.end()) throw std::out_of_range("PointCloud: no field '" + name + "'");
  return it->second;
}

ScalarType PointCloud::typeOf(const std::string& name) const {
  auto it = types.find(name);
  return it == types.end() ? ScalarType::kFloat32 : it->second;
}

std::size_t scalarSize(ScalarType t) {
  switch (t) {
    case ScalarType::kInt8:
    case ScalarType::kUInt8: return 1;
    case ScalarType::kInt16:
    case ScalarType::kUInt16: return 2;
    case ScalarType::kInt32:
    case ScalarType::kUInt32:
    case ScalarType::kFloat32: return 4;
    case ScalarType::kFloat64: return 8;
  }
  return 0;
}

std::string toString(ScalarType t) {
  switch (t) {
    case ScalarType::kInt8: return "int8";
    case ScalarType::kUInt8: return "uint8";
    case ScalarType::kInt16: return "int16";
    case ScalarType::kUInt16: return "uint16";
    case ScalarType::kInt32: return "int32";
    case ScalarType::kUInt32: return "uint32";
    case ScalarType::kFloat32: return "float32";
    case ScalarType::kFloat64: return "float64";
  }
  return "?";
}

CloudSummary summarizeCloud(const PointCloud& cloud) {
  CloudSummary s;
  s.points = cloud.size();
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(std::numeric_limits<float>::infinity());
  Eigen::Vector3f hi = -lo;
  for (const auto& p : cloud.xyz) {
    if (!p.allFinite()) {
      ++s.non_finite_points;
      continue;
    }
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  s.has_bounds = s.points > s.non_finite_points;
  if (s.has_bounds) s.min = lo, s.max = hi;
  for (const auto& [name, v] : cloud.fields) {
    FieldRange f;
    f.name = name;
    f.type = cloud.typeOf(name);
    double mn = std::numeric_limits<double>::infinity(), mx = -mn;
    for (double x : v)
      if (std::isfinite(x)) mn = std::min(mn, x), mx = std::max(mx, x);
    f.has_range = mn <= mx;
    if (f.has_range) f.min = mn, f.max = mx;
    s.fields.push_back(f);
  }
  return s;
}

}  // namespace crackscan::io
