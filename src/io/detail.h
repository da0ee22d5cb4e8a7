#pragma once
// Internal helpers shared by the io sources (not part of the io API; no ROS types here).
#include <cctype>
#include <cstdint>
#include <cstring>
#include <ostream>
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

/// The header line at pos (without "\n" or "\r\n"); advances pos past it and counts line_no.
/// False when pos is at the end of data.
inline bool nextHeaderLine(const std::string& data, std::size_t& pos, int& line_no, std::string* line) {
  if (pos >= data.size()) return false;
  std::size_t eol = data.find('\n', pos);
  if (eol == std::string::npos) eol = data.size();
  *line = data.substr(pos, eol - pos);
  pos = eol + 1;
  ++line_no;
  if (!line->empty() && line->back() == '\r') line->pop_back();
  return true;
}

enum class AsciiToken { kValue, kEnd, kNotANumber };
/// Reads the next whitespace-separated number of an ascii body at p (advanced past it) into *v,
/// rounded to float32 for kFloat32 columns (the file's precision); *token is its text.
inline AsciiToken nextAsciiValue(const char*& p, const char* end, ScalarType type, double* v, std::string_view* token) {
  while (p < end && std::isspace(static_cast<unsigned char>(*p))) ++p;
  if (p >= end) return AsciiToken::kEnd;
  const char* b = p;
  while (p < end && !std::isspace(static_cast<unsigned char>(*p))) ++p;
  *token = std::string_view(b, static_cast<std::size_t>(p - b));
  if (!parseNumber(b, p, v)) return AsciiToken::kNotANumber;
  if (type == ScalarType::kFloat32) *v = static_cast<float>(*v);
  return AsciiToken::kValue;
}

std::string lower(std::string s);
std::string extensionOf(const std::string& path);  ///< lower-case, without the dot
std::vector<std::string> splitWs(std::string_view line);

/// Throws std::invalid_argument naming `path` when a field's length differs from the point count.
void requireFieldSizes(const std::string& path, const PointCloud& cloud);

/// One column written after x y z: its type and one value per point.
struct ColumnOut {
  ScalarType type;
  const std::vector<double>* values;
};
/// Writes x y z (float32) and `columns` for every point: packed little-endian rows (binary PCD
/// and PLY bodies) or space-separated lines of the shortest round-trip text (ascii).
void writePointRows(std::ostream& os, const PointCloud& cloud, const std::vector<ColumnOut>& columns, bool binary);

/// Reads a whole file; throws naming the path.
std::string readFile(const std::string& path);

/// Checks a ROS1 bag's record lengths and offsets against the file before librosbag, which trusts
/// them, opens it (bag.cc); throws std::runtime_error naming the file and the byte offset. Files
/// that are not "#ROSBAG V..." and unindexed bags are left to librosbag's own errors.
void checkBagStructure(const std::string& path);

}  // namespace crackscan::io::detail
