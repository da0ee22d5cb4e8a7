#include "io/point_cloud.h"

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

}  // namespace crackscan::io
