#pragma once
// Internal helpers shared by the io sources (not part of the io API; no ROS types here).
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <vector>

#include "core/time.h"
#include "io/point_cloud.h"

namespace crackscan::io::detail {

/// Reads one little-endian (host order) value of type t at p as double.
inline double readScalar(const unsigned char* p, ScalarType t) {
  switch (t) {
    case ScalarType::kInt8: { std::int8_t v; std::memcpy(&v, p, 1); return v; }
    case ScalarType::kUInt8: return p[0];
    case ScalarType::kInt16: { std::int16_t v; std::memcpy(&v, p, 2); return v; }
    case ScalarType::kUInt16: { std::uint16_t v; std::memcpy(&v, p, 2); return v; }
    case ScalarType::kInt32: { std::int32_t v; std::memcpy(&v, p, 4); return v; }
    case ScalarType::kUInt32: { std::uint32_t v; std::memcpy(&v, p, 4); return v; }
    case ScalarType::kFloat32: { float v; std::memcpy(&v, p, 4); return v; }
    case ScalarType::kFloat64: { double v; std::memcpy(&v, p, 8); return v; }
  }
  return 0;
}

/// Writes v as type t at p; integers are rounded and clamped to the type's range.
void writeScalar(unsigned char* p, ScalarType t, double v);

/// Exact "<sec>.<9 digits>" for a TimeNs (no double rounding).
std::string formatStampSeconds9(TimeNs t);
/// Parses decimal seconds ("1700000000.123456789", "-0.5", "1e3") into ns, exactly for plain
/// decimals; returns false when the text is not a number.
bool parseStampSeconds(std::string_view s, TimeNs* out);

/// Shortest text that reads back to the same value (float32 precision for kFloat32).
std::string formatValue(double v, ScalarType t);

/// Parses one ascii number token (also nan/inf and subnormals); false when it is not one.
bool parseNumber(const char* begin, const char* end, double* out);

std::string lower(std::string s);
std::string extensionOf(const std::string& path);  ///< lower-case, without the dot
std::vector<std::string> splitWs(std::string_view line);

/// Reads a whole file; throws naming the path.
std::string readFile(const std::string& path);

}  // namespace crackscan::io::detail
