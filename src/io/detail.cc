#include "io/detail.h"

#include <algorithm>
#include <charconv>
#include <cstdlib>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace crackscan::io::detail {

namespace {
template <typename T>
void putInt(unsigned char* p, double v) {
  double r = std::nearbyint(v);
  if (!(r == r)) r = 0;  // NaN into an integer field: 0 rather than UB
  r = std::clamp(r, static_cast<double>(std::numeric_limits<T>::lowest()),
                 static_cast<double>(std::numeric_limits<T>::max()));
  const T x = static_cast<T>(r);
  std::memcpy(p, &x, sizeof(T));
}
}  // namespace

void writeScalar(unsigned char* p, ScalarType t, double v) {
  switch (t) {
    case ScalarType::kInt8: putInt<std::int8_t>(p, v); break;
    case ScalarType::kUInt8: putInt<std::uint8_t>(p, v); break;
    case ScalarType::kInt16: putInt<std::int16_t>(p, v); break;
    case ScalarType::kUInt16: putInt<std::uint16_t>(p, v); break;
    case ScalarType::kInt32: putInt<std::int32_t>(p, v); break;
    case ScalarType::kUInt32: putInt<std::uint32_t>(p, v); break;
    case ScalarType::kFloat32: { const float f = static_cast<float>(v); std::memcpy(p, &f, 4); break; }
    case ScalarType::kFloat64: std::memcpy(p, &v, 8); break;
  }
}

void requireFieldSizes(const std::string& path, const PointCloud& cloud) {
  for (const auto& [name, values] : cloud.fields)
    if (values.size() != cloud.size())
      throw std::invalid_argument(path + ": field '" + name + "' has " + std::to_string(values.size()) +
                                  " values for " + std::to_string(cloud.size()) + " points");
}

void writePointRows(std::ostream& os, const PointCloud& cloud, const std::vector<ColumnOut>& columns, bool binary) {
  const std::size_t N = cloud.size();
  if (binary) {
    constexpr std::size_t kBlock = 4096;  // points per buffered write
    std::size_t row = 12;
    for (const auto& c : columns) row += scalarSize(c.type);
    std::vector<unsigned char> buf(row * kBlock);
    for (std::size_t b = 0; b < N; b += kBlock) {
      const std::size_t m = std::min(kBlock, N - b);
      for (std::size_t j = 0; j < m; ++j) {
        unsigned char* r = buf.data() + j * row;
        std::memcpy(r, cloud.xyz[b + j].data(), 12);
        std::size_t off = 12;
        for (const auto& c : columns) {
          writeScalar(r + off, c.type, (*c.values)[b + j]);
          off += scalarSize(c.type);
        }
      }
      os.write(reinterpret_cast<const char*>(buf.data()), static_cast<std::streamsize>(m * row));
    }
    return;
  }
  std::string text;
  for (std::size_t i = 0; i < N; ++i) {
    for (int a = 0; a < 3; ++a) {
      if (a) text += ' ';
      text += formatValue(cloud.xyz[i][a], ScalarType::kFloat32);
    }
    for (const auto& c : columns) {
      text += ' ';
      text += formatValue((*c.values)[i], c.type);
    }
    text += '\n';
    if (text.size() > (1 << 20)) {
      os << text;
      text.clear();
    }
  }
  os << text;
}

std::string formatStampSeconds9(TimeNs t) {
  const bool neg = t < 0;
  const unsigned long long a = neg ? static_cast<unsigned long long>(-(t + 1)) + 1ULL
                                   : static_cast<unsigned long long>(t);
  char buf[48];
  std::snprintf(buf, sizeof(buf), "%s%llu.%09llu", neg ? "-" : "", a / 1000000000ULL,
                a % 1000000000ULL);
  return buf;
}

bool parseStampSeconds(std::string_view s, TimeNs* out) {
  if (s.empty()) return false;
  std::size_t i = 0;
  bool neg = false;
  if (s[0] == '-' || s[0] == '+') {
    neg = s[0] == '-';
    i = 1;
  }
  long long whole = 0, frac = 0;
  int frac_digits = 0, whole_digits = 0;
  bool plain = true;
  for (; i < s.size() && plain; ++i) {
    const char c = s[i];
    if (c >= '0' && c <= '9') {
      if (++whole_digits > 10) plain = false;
      whole = whole * 10 + (c - '0');
    } else if (c == '.') {
      ++i;
      break;
    } else {
      plain = false;
    }
  }
  for (; i < s.size() && plain; ++i) {
    const char c = s[i];
    if (c < '0' || c > '9') {
      plain = false;
    } else if (frac_digits < 9) {
      frac = frac * 10 + (c - '0');
      ++frac_digits;
    } else if (frac_digits == 9) {  // round on the 10th digit, ignore the rest
      if (c >= '5') ++frac;
      ++frac_digits;
    }
  }
  // Beyond 9223372035 s the ns value would overflow int64; the double path below refuses it.
  if (plain && whole > 9'223'372'035LL) plain = false;
  if (plain && (whole_digits > 0 || frac_digits > 0)) {
    for (int k = std::min(frac_digits, 9); k < 9; ++k) frac *= 10;
    const TimeNs v = whole * kNsPerSecond + frac;
    *out = neg ? -v : v;
    return true;
  }
  // Exponents and other forms: through double (sub-microsecond precision lost for epochs).
  double d = 0;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), d);
  // A stamp beyond the range of int64 ns (about +-292 years) is not a stamp (and would overflow).
  if (r.ec != std::errc() || r.ptr != s.data() + s.size() || !std::isfinite(d) || std::abs(d) > 9.2e9) return false;
  *out = fromSeconds(d);
  return true;
}

std::string formatValue(double v, ScalarType t) {
  char buf[64];
  std::to_chars_result r;
  switch (t) {
    case ScalarType::kFloat32:
      r = std::to_chars(buf, buf + sizeof(buf), static_cast<float>(v));
      break;
    case ScalarType::kFloat64:
      r = std::to_chars(buf, buf + sizeof(buf), v);
      break;
    default: {
      unsigned char tmp[8];
      writeScalar(tmp, t, v);  // same rounding/clamping as binary output
      r = std::to_chars(buf, buf + sizeof(buf), static_cast<long long>(readScalar(tmp, t)));
    }
  }
  return std::string(buf, r.ptr);
}

bool parseNumber(const char* begin, const char* end, double* out) {
  const auto r = std::from_chars(begin, end, *out);
  if (r.ec == std::errc() && r.ptr == end) return true;
  // from_chars refuses subnormals (ERANGE) and some spellings; strtod accepts them.
  const std::string tok(begin, end);
  char* stop = nullptr;
  *out = std::strtod(tok.c_str(), &stop);
  return !tok.empty() && stop == tok.c_str() + tok.size();
}

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string extensionOf(const std::string& path) {
  const auto slash = path.find_last_of('/');
  const auto dot = path.find_last_of('.');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
  return lower(path.substr(dot + 1));
}

std::vector<std::string> splitWs(std::string_view line) {
  std::vector<std::string> out;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && std::isspace(static_cast<unsigned char>(line[i]))) ++i;
    const std::size_t b = i;
    while (i < line.size() && !std::isspace(static_cast<unsigned char>(line[i]))) ++i;
    if (i > b) out.emplace_back(line.substr(b, i - b));
  }
  return out;
}

std::string readFile(const std::string& path) {
  std::ifstream f(path, std::ios::binary | std::ios::ate);
  if (!f) throw std::runtime_error(path + ": cannot open");
  const std::streamoff n = f.tellg();
  if (n < 0) throw std::runtime_error(path + ": cannot determine size");
  std::string data(static_cast<std::size_t>(n), '\0');
  f.seekg(0);
  f.read(data.data(), n);
  if (f.gcount() != n) throw std::runtime_error(path + ": read error");
  return data;
}

}  // namespace crackscan::io::detail
