// PCD v0.7 (PCL's format spec: pointclouds.org/documentation/tutorials/pcd_file_format.html).
#include "io/pcd.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>

#include "core/atomic_file.h"
#include "core/profile.h"
#include "io/detail.h"

namespace crackscan::io {

namespace {

using detail::readScalar;

constexpr std::size_t kMaxColumns = 65536;         // values per point (COUNT summed over fields)
constexpr long long kMaxDim = 0xffffffffLL;         // WIDTH and HEIGHT are uint32 in PCL

struct PcdField {
  std::string name;
  ScalarType type = ScalarType::kFloat32;
  int count = 1;
  std::size_t offset = 0;  // bytes within a binary row
};

ScalarType pcdType(char t, int size, const std::string& path, const std::string& name) {
  if (t == 'F' && size == 4) return ScalarType::kFloat32;
  if (t == 'F' && size == 8) return ScalarType::kFloat64;
  if (t == 'I' && size == 1) return ScalarType::kInt8;
  if (t == 'I' && size == 2) return ScalarType::kInt16;
  if (t == 'I' && size == 4) return ScalarType::kInt32;
  if (t == 'U' && size == 1) return ScalarType::kUInt8;
  if (t == 'U' && size == 2) return ScalarType::kUInt16;
  if (t == 'U' && size == 4) return ScalarType::kUInt32;
  throw std::runtime_error(path + ": PCD field '" + name + "' has unsupported TYPE " +
                           std::string(1, t) + " SIZE " + std::to_string(size) +
                           " (64-bit integers are not supported)");
}

char pcdTypeChar(ScalarType t) {
  switch (t) {
    case ScalarType::kFloat32:
    case ScalarType::kFloat64: return 'F';
    case ScalarType::kInt8:
    case ScalarType::kInt16:
    case ScalarType::kInt32: return 'I';
    default: return 'U';
  }
}

// PCL packs colour as one 32-bit "rgb"/"rgba" value (0x00RRGGBB); we expose red/green/blue.
bool isPackedColour(const PcdField& f) {
  return (f.name == "rgb" || f.name == "rgba") && f.count == 1 && scalarSize(f.type) == 4;
}

/// LZF (liblzf's format, which PCL's binary_compressed uses): a control byte < 32 starts a
/// literal run of ctrl+1 bytes; otherwise a back-reference of length (ctrl >> 5) + 2 (7 means one
/// more length byte) at distance ((ctrl & 31) << 8 | next byte) + 1.
std::vector<unsigned char> lzfDecompress(const unsigned char* in, std::size_t n_in, std::size_t n_out,
                                         const std::string& path) {
  std::vector<unsigned char> out(n_out);
  std::size_t ip = 0, op = 0;
  auto bad = [&] { return std::runtime_error(path + ": PCD binary_compressed data is corrupt"); };
  while (ip < n_in) {
    const unsigned ctrl = in[ip++];
    if (ctrl < 32) {
      const std::size_t len = ctrl + 1;
      if (op + len > n_out || ip + len > n_in) throw bad();
      std::memcpy(&out[op], in + ip, len);
      op += len, ip += len;
    } else {
      std::size_t len = ctrl >> 5;
      if (len == 7) {
        if (ip >= n_in) throw bad();
        len += in[ip++];
      }
      if (ip >= n_in) throw bad();
      const std::size_t back = ((ctrl & 0x1f) << 8) + in[ip++] + 1;
      len += 2;
      if (back > op || op + len > n_out) throw bad();
      for (std::size_t k = 0; k < len; ++k, ++op) out[op] = out[op - back];  // may overlap
    }
  }
  if (op != n_out) throw bad();
  return out;
}

struct Column {  // where a parsed value goes
  std::vector<double>* dst = nullptr;
  int axis = -1;         // 0..2 for x y z
  bool colour = false;
  bool skip = false;     // PCL padding "_"
};

}  // namespace

PointCloud readPcd(const std::string& path) {
  ScopedStep step("io/read pcd");
  const std::string data = detail::readFile(path);
  std::vector<PcdField> fields;
  std::vector<int> sizes, counts;
  std::vector<char> types;
  long long width = -1, height = 1, points = -1;
  std::string mode;
  std::size_t pos = 0;
  int line_no = 0;
  while (mode.empty()) {
    std::string line;
    if (!detail::nextHeaderLine(data, pos, line_no, &line))
      throw std::runtime_error(path + ": PCD header ends before the DATA line");
    const auto tok = detail::splitWs(line);
    if (tok.empty() || tok[0][0] == '#') continue;
    const std::string& key = tok[0];
    auto bad = [&](const std::string& why) {
      return std::runtime_error(path + ": PCD header line " + std::to_string(line_no) + " ('" +
                                line + "'): " + why);
    };
    auto toInt = [&](const std::string& s) {
      long long v = 0;
      const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
      if (r.ec != std::errc() || r.ptr != s.data() + s.size()) throw bad("'" + s + "' is not an integer");
      return v;
    };
    if (key == "VERSION") {
      // 0.7 is the current version; older files differ only in header details we do not need.
    } else if (key == "FIELDS" || key == "COLUMNS") {
      fields.clear();
      for (std::size_t i = 1; i < tok.size(); ++i) fields.push_back({tok[i]});
    } else if (key == "SIZE") {
      for (std::size_t i = 1; i < tok.size(); ++i) {
        const long long v = toInt(tok[i]);
        if (v != 1 && v != 2 && v != 4 && v != 8) throw bad("SIZE must be 1, 2, 4 or 8, got " + tok[i]);
        sizes.push_back(static_cast<int>(v));
      }
    } else if (key == "TYPE") {
      for (std::size_t i = 1; i < tok.size(); ++i) {
        if (tok[i].size() != 1) throw bad("TYPE must be F, I or U");
        types.push_back(tok[i][0]);
      }
    } else if (key == "COUNT") {
      for (std::size_t i = 1; i < tok.size(); ++i) {
        const long long v = toInt(tok[i]);
        if (v < 1 || v > static_cast<long long>(kMaxColumns)) throw bad("COUNT must be in [1, " + std::to_string(kMaxColumns) + "]");
        counts.push_back(static_cast<int>(v));
      }
    } else if (key == "WIDTH") {
      if (tok.size() < 2) throw bad("missing value");
      width = toInt(tok[1]);
      if (width < 0 || width > kMaxDim) throw bad("WIDTH must be in [0, 2^32)");
    } else if (key == "HEIGHT") {
      if (tok.size() < 2) throw bad("missing value");
      height = toInt(tok[1]);
      if (height < 0 || height > kMaxDim) throw bad("HEIGHT must be in [0, 2^32)");
    } else if (key == "POINTS") {
      if (tok.size() < 2) throw bad("missing value");
      points = toInt(tok[1]);
      if (points < 0) throw bad("POINTS must be >= 0");
    } else if (key == "VIEWPOINT") {
      // Ignored: crackscan clouds are always in their own frame.
    } else if (key == "DATA") {
      if (tok.size() < 2) throw bad("missing value");
      mode = detail::lower(tok[1]);
      if (mode != "ascii" && mode != "binary" && mode != "binary_compressed")
        throw bad("unknown DATA type '" + tok[1] + "'");
    } else {
      throw bad("unknown header key '" + key + "'");
    }
  }
  if (fields.empty()) throw std::runtime_error(path + ": PCD header has no FIELDS");
  if (sizes.size() != fields.size() || types.size() != fields.size())
    throw std::runtime_error(path + ": PCD header: FIELDS, SIZE and TYPE have different lengths");
  if (counts.empty()) counts.assign(fields.size(), 1);
  if (counts.size() != fields.size())
    throw std::runtime_error(path + ": PCD header: FIELDS and COUNT have different lengths");
  if (width < 0) throw std::runtime_error(path + ": PCD header has no WIDTH");
  // Both < 2^32, so the product fits in 64 bits unsigned; POINTS must equal it.
  const unsigned long long wh = static_cast<unsigned long long>(width) * static_cast<unsigned long long>(height);
  if (wh > static_cast<unsigned long long>(std::numeric_limits<long long>::max()))
    throw std::runtime_error(path + ": PCD header: WIDTH * HEIGHT (" + std::to_string(width) + " * " +
                             std::to_string(height) + ") is too large");
  if (points < 0) points = static_cast<long long>(wh);
  if (points < 0 || static_cast<unsigned long long>(points) != wh)
    throw std::runtime_error(path + ": PCD header: POINTS (" + std::to_string(points) +
                             ") != WIDTH * HEIGHT (" + std::to_string(width) + " * " +
                             std::to_string(height) + ")");
  std::size_t row = 0, n_columns = 0;
  for (std::size_t i = 0; i < fields.size(); ++i) {
    auto& f = fields[i];
    if (counts[i] < 1) throw std::runtime_error(path + ": PCD field '" + f.name + "' has COUNT < 1");
    f.count = counts[i];
    n_columns += static_cast<std::size_t>(f.count);
    if (n_columns > kMaxColumns)
      throw std::runtime_error(path + ": PCD header: more than " + std::to_string(kMaxColumns) + " values per point");
    f.type = pcdType(types[i], sizes[i], path, f.name);
    f.offset = row;
    row += static_cast<std::size_t>(sizes[i]) * static_cast<std::size_t>(f.count);
  }

  const std::size_t n = static_cast<std::size_t>(points);
  // The body must be able to hold n points before anything is allocated for them (a header
  // claiming 2^40 points in a small file is refused, not allocated).
  const std::size_t avail = data.size() > pos ? data.size() - pos : 0;
  if (mode == "binary" && n > avail / row)
    throw std::runtime_error(path + ": PCD binary data truncated: " + std::to_string(n) + " points of " +
                             std::to_string(row) + " bytes expected, " + std::to_string(avail) + " bytes present");
  // binary_compressed: uint32 compressed size, uint32 raw size, then the LZF data.
  std::size_t n_comp = 0, n_raw = 0;
  if (mode == "binary_compressed") {
    if (n > (std::numeric_limits<std::uint32_t>::max() / row))
      throw std::runtime_error(path + ": PCD binary_compressed: " + std::to_string(n) + " points of " +
                               std::to_string(row) + " bytes exceed the format's 4 GiB");
    std::uint32_t sizes_le[2] = {0, 0};
    if (avail < 8) throw std::runtime_error(path + ": PCD binary_compressed data truncated (no size words)");
    std::memcpy(sizes_le, data.data() + pos, 8);
    n_comp = sizes_le[0], n_raw = sizes_le[1];
    if (avail - 8 < n_comp)
      throw std::runtime_error(path + ": PCD binary_compressed data truncated: " + std::to_string(n_comp) +
                               " compressed bytes expected, " + std::to_string(avail - 8) + " present");
    if (n_raw != n * row)
      throw std::runtime_error(path + ": PCD binary_compressed holds " + std::to_string(n_raw) + " bytes, " +
                               std::to_string(n * row) + " expected for " + std::to_string(n) + " points");
    // LZF expands at most 264 bytes per 3-byte back-reference: a larger raw size is corrupt.
    if (n_raw / 88 > n_comp)
      throw std::runtime_error(path + ": PCD binary_compressed data is corrupt (" + std::to_string(n_comp) +
                               " compressed bytes cannot hold " + std::to_string(n_raw) + ")");
  }
  // An ascii value takes at least one character and one separator (none after the last).
  if (mode == "ascii" && n > 0 && n > (avail + 1) / 2 / n_columns)
    throw std::runtime_error(path + ": PCD ascii data too short: " + std::to_string(n) + " points of " +
                             std::to_string(n_columns) + " values cannot fit in " + std::to_string(avail) + " bytes");
  PointCloud cloud;
  cloud.xyz.assign(n, Eigen::Vector3f::Zero());
  // One column per scalar value (a field with COUNT k gives name_0..name_{k-1}).
  std::vector<Column> cols;
  std::vector<ScalarType> col_types;
  bool seen[3] = {false, false, false};
  std::vector<double>* red = nullptr;
  std::vector<double>* green = nullptr;
  std::vector<double>* blue = nullptr;
  for (const auto& f : fields) {
    for (int k = 0; k < f.count; ++k) {
      Column c;
      if (f.count == 1 && (f.name == "x" || f.name == "y" || f.name == "z")) {
        c.axis = f.name[0] - 'x';
        seen[c.axis] = true;
      } else if (f.name == "_") {
        c.skip = true;
      } else if (isPackedColour(f)) {
        c.colour = true;
        for (const char* ch : {"red", "green", "blue"}) {
          cloud.fields[ch].assign(n, 0.0);
          cloud.types[ch] = ScalarType::kUInt8;
        }
        red = &cloud.fields["red"];
        green = &cloud.fields["green"];
        blue = &cloud.fields["blue"];
      } else {
        const std::string name = f.count == 1 ? f.name : f.name + "_" + std::to_string(k);
        if (cloud.fields.count(name))
          throw std::runtime_error(path + ": PCD field '" + name + "' appears twice");
        cloud.fields[name].assign(n, 0.0);
        cloud.types[name] = f.type;
      }
      cols.push_back(c);
      col_types.push_back(f.type);
    }
  }
  for (int a = 0; a < 3; ++a)
    if (!seen[a])
      throw std::runtime_error(path + ": PCD has no '" + std::string(1, char('x' + a)) + "' field");
  // Resolve destinations after all insertions (map nodes are stable, but be explicit).
  {
    std::size_t ci = 0;
    for (const auto& f : fields)
      for (int k = 0; k < f.count; ++k, ++ci) {
        auto& c = cols[ci];
        if (c.axis >= 0 || c.skip || c.colour) continue;
        c.dst = &cloud.fields[f.count == 1 ? f.name : f.name + "_" + std::to_string(k)];
      }
  }
  auto store = [&](std::size_t ci, std::size_t i, double v, const unsigned char* raw) {
    const auto& c = cols[ci];
    if (c.axis >= 0) {
      cloud.xyz[i][c.axis] = static_cast<float>(v);
    } else if (c.dst) {
      (*c.dst)[i] = v;
    } else if (c.colour) {
      std::uint32_t packed = 0;
      if (raw) {
        std::memcpy(&packed, raw, 4);
      } else {
        // An ascii value: the 4 bytes a binary file would hold for it (float bits for F, the
        // integer clamped to its type for I/U, so "-1" in an I column is 0xffffffff).
        unsigned char bytes[4];
        detail::writeScalar(bytes, col_types[ci], v);
        std::memcpy(&packed, bytes, 4);
      }
      (*red)[i] = (packed >> 16) & 0xff;
      (*green)[i] = (packed >> 8) & 0xff;
      (*blue)[i] = packed & 0xff;
    }
  };

  // binary_compressed (sizes checked above): the LZF data's raw bytes are field-major (all
  // points of field 0, then field 1, ...); transposed here into binary rows.
  std::vector<unsigned char> rows;
  if (mode == "binary_compressed") {
    const std::vector<unsigned char> raw =
        lzfDecompress(reinterpret_cast<const unsigned char*>(data.data()) + pos + 8, n_comp, n_raw, path);
    rows.resize(n * row);
    std::size_t src = 0;
    for (std::size_t fi = 0; fi < fields.size(); ++fi) {
      const std::size_t w = static_cast<std::size_t>(sizes[fi]) * static_cast<std::size_t>(fields[fi].count);
      for (std::size_t i = 0; i < n; ++i, src += w) std::memcpy(&rows[i * row + fields[fi].offset], &raw[src], w);
    }
  }

  if (mode == "binary" || mode == "binary_compressed") {
    const std::size_t need = n * row;
    if (mode == "binary" && (data.size() < pos || data.size() - pos < need))
      throw std::runtime_error(path + ": PCD binary data truncated: " + std::to_string(need) +
                               " bytes expected for " + std::to_string(n) + " points, " +
                               std::to_string(data.size() > pos ? data.size() - pos : 0) + " present");
    const auto* base = mode == "binary" ? reinterpret_cast<const unsigned char*>(data.data()) + pos : rows.data();
    std::vector<std::size_t> col_offsets;
    for (const auto& f : fields)
      for (int k = 0; k < f.count; ++k) col_offsets.push_back(f.offset + k * scalarSize(f.type));
    for (std::size_t i = 0; i < n; ++i) {
      const unsigned char* r = base + i * row;
      for (std::size_t ci = 0; ci < cols.size(); ++ci) {
        if (cols[ci].skip) continue;
        const unsigned char* p = r + col_offsets[ci];
        store(ci, i, cols[ci].colour ? 0.0 : readScalar(p, col_types[ci]), cols[ci].colour ? p : nullptr);
      }
    }
  } else {
    const char* p = data.data() + pos;
    const char* end = data.data() + data.size();
    for (std::size_t i = 0; i < n; ++i) {
      for (std::size_t ci = 0; ci < cols.size(); ++ci) {
        double v = 0;
        std::string_view tok;
        const auto r = detail::nextAsciiValue(p, end, col_types[ci], &v, &tok);
        if (r == detail::AsciiToken::kEnd)
          throw std::runtime_error(path + ": PCD ascii data ends at point " + std::to_string(i) + " of " +
                                   std::to_string(n));
        if (r == detail::AsciiToken::kNotANumber)
          throw std::runtime_error(path + ": PCD ascii point " + std::to_string(i) + ": '" + std::string(tok) +
                                   "' is not a number");
        store(ci, i, v, nullptr);
      }
    }
  }
  return cloud;
}

namespace {

std::string pcdHeader(const std::vector<std::string>& names, const std::vector<detail::ColumnOut>& outs,
                      std::size_t points, PcdFormat format) {
  std::string header = "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z";
  for (const auto& n : names) header += " " + n;
  header += "\nSIZE 4 4 4";
  for (const auto& o : outs) header += " " + std::to_string(scalarSize(o.type));
  header += "\nTYPE F F F";
  for (const auto& o : outs) header += std::string(" ") + pcdTypeChar(o.type);
  header += "\nCOUNT 1 1 1";
  for (std::size_t i = 0; i < outs.size(); ++i) header += " 1";
  const std::string n = std::to_string(points);
  header += "\nWIDTH " + n + "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " + n + "\nDATA " +
            (format == PcdFormat::kBinary ? "binary" : "ascii") + "\n";
  return header;
}

}  // namespace

void writePcdChunked(const std::string& path, const PointCloud& layout, std::size_t count,
                     const std::function<void(std::size_t, std::size_t, PointCloud&)>& fill, std::size_t chunk_points) {
  ScopedStep step("io/write pcd");
  if (layout.has("red") && layout.has("green") && layout.has("blue"))
    throw std::invalid_argument(path + ": writePcdChunked does not pack rgb");
  if (chunk_points == 0) throw std::invalid_argument(path + ": chunk_points must be > 0");
  std::vector<std::string> names;
  std::vector<detail::ColumnOut> types;
  for (const auto& [name, values] : layout.fields) {
    names.push_back(name);
    types.push_back({layout.typeOf(name), nullptr});
  }
  const std::string header = pcdHeader(names, types, count, PcdFormat::kBinary);
  writeFileAtomically(path, [&](std::ostream& os) {
    os << header;
    PointCloud chunk;
    for (std::size_t first = 0; first < count; first += chunk_points) {
      const std::size_t n = std::min(chunk_points, count - first);
      chunk = PointCloud{};
      fill(first, n, chunk);
      if (chunk.size() != n)
        throw std::logic_error(path + ": chunk at " + std::to_string(first) + " has " + std::to_string(chunk.size()) +
                               " points, expected " + std::to_string(n));
      detail::requireFieldSizes(path, chunk);
      std::vector<detail::ColumnOut> outs;
      for (const auto& name : names) outs.push_back({layout.typeOf(name), &chunk.fields.at(name)});
      detail::writePointRows(os, chunk, outs, true);
    }
  });
}

void writePcd(const std::string& path, const PointCloud& cloud, PcdFormat format) {
  ScopedStep step("io/write pcd");
  detail::requireFieldSizes(path, cloud);
  // Columns: x y z, packed rgb when red/green/blue exist (what PCL, Open3D and CloudCompare
  // read as colour), then every other field with its own type.
  const bool rgb = cloud.has("red") && cloud.has("green") && cloud.has("blue");
  std::vector<std::string> names;
  std::vector<detail::ColumnOut> outs;
  // PCL's packed colour, 0x00RRGGBB, as one uint32 column.
  std::vector<double> packed;
  if (rgb) {
    auto c = [&](const char* ch, std::size_t i) {
      const double v = cloud.fields.at(ch)[i];
      return static_cast<std::uint32_t>(std::clamp(std::nearbyint(v == v ? v : 0.0), 0.0, 255.0));
    };
    packed.resize(cloud.size());
    for (std::size_t i = 0; i < cloud.size(); ++i)
      packed[i] = (c("red", i) << 16) | (c("green", i) << 8) | c("blue", i);
    names.push_back("rgb");
    outs.push_back({ScalarType::kUInt32, &packed});
  }
  for (const auto& [name, values] : cloud.fields) {
    if (rgb && (name == "red" || name == "green" || name == "blue")) continue;
    names.push_back(name);
    outs.push_back({cloud.typeOf(name), &values});
  }
  const std::string header = pcdHeader(names, outs, cloud.size(), format);
  writeFileAtomically(path, [&](std::ostream& os) {
    os << header;
    detail::writePointRows(os, cloud, outs, format == PcdFormat::kBinary);
  });
}

}  // namespace crackscan::io
