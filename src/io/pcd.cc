// PCD v0.7 (PCL's format spec: pointclouds.org/documentation/tutorials/pcd_file_format.html).
#include "io/pcd.h"

#include <charconv>
#include <cmath>
#include <stdexcept>

#include "core/atomic_file.h"
#include "io/detail.h"

namespace crackscan::io {

namespace {

using detail::readScalar;
using detail::writeScalar;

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

struct Column {  // where a parsed value goes
  std::vector<double>* dst = nullptr;
  int axis = -1;         // 0..2 for x y z
  bool colour = false;
  bool skip = false;     // PCL padding "_"
};

}  // namespace

PointCloud readPcd(const std::string& path) {
  const std::string data = detail::readFile(path);
  std::vector<PcdField> fields;
  std::vector<int> sizes, counts;
  std::vector<char> types;
  long long width = -1, height = 1, points = -1;
  std::string mode;
  std::size_t pos = 0;
  int line_no = 0;
  while (mode.empty()) {
    if (pos >= data.size())
      throw std::runtime_error(path + ": PCD header ends before the DATA line");
    std::size_t eol = data.find('\n', pos);
    if (eol == std::string::npos) eol = data.size();
    std::string line = data.substr(pos, eol - pos);
    pos = eol + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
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
      for (std::size_t i = 1; i < tok.size(); ++i) sizes.push_back(static_cast<int>(toInt(tok[i])));
    } else if (key == "TYPE") {
      for (std::size_t i = 1; i < tok.size(); ++i) {
        if (tok[i].size() != 1) throw bad("TYPE must be F, I or U");
        types.push_back(tok[i][0]);
      }
    } else if (key == "COUNT") {
      for (std::size_t i = 1; i < tok.size(); ++i) counts.push_back(static_cast<int>(toInt(tok[i])));
    } else if (key == "WIDTH") {
      if (tok.size() < 2) throw bad("missing value");
      width = toInt(tok[1]);
    } else if (key == "HEIGHT") {
      if (tok.size() < 2) throw bad("missing value");
      height = toInt(tok[1]);
    } else if (key == "POINTS") {
      if (tok.size() < 2) throw bad("missing value");
      points = toInt(tok[1]);
    } else if (key == "VIEWPOINT") {
      // Ignored: crackscan clouds are always in their own frame.
    } else if (key == "DATA") {
      if (tok.size() < 2) throw bad("missing value");
      mode = detail::lower(tok[1]);
      if (mode == "binary_compressed")
        throw std::runtime_error(path + ": PCD DATA binary_compressed is not supported; re-save it "
                                        "as binary or ascii (e.g. pcl_convert_pcd_ascii_binary IN OUT 1)");
      if (mode != "ascii" && mode != "binary") throw bad("unknown DATA type '" + tok[1] + "'");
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
  if (points < 0) points = width * height;
  if (width < 0 || height < 0 || points != width * height)
    throw std::runtime_error(path + ": PCD header: POINTS (" + std::to_string(points) +
                             ") != WIDTH * HEIGHT (" + std::to_string(width) + " * " +
                             std::to_string(height) + ")");
  std::size_t row = 0;
  for (std::size_t i = 0; i < fields.size(); ++i) {
    auto& f = fields[i];
    if (counts[i] < 1) throw std::runtime_error(path + ": PCD field '" + f.name + "' has COUNT < 1");
    f.count = counts[i];
    f.type = pcdType(types[i], sizes[i], path, f.name);
    f.offset = row;
    row += static_cast<std::size_t>(sizes[i]) * static_cast<std::size_t>(f.count);
  }

  const std::size_t n = static_cast<std::size_t>(points);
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
      } else if (col_types[ci] == ScalarType::kFloat32) {
        const float fv = static_cast<float>(v);
        std::memcpy(&packed, &fv, 4);
      } else {
        packed = static_cast<std::uint32_t>(v);
      }
      (*red)[i] = (packed >> 16) & 0xff;
      (*green)[i] = (packed >> 8) & 0xff;
      (*blue)[i] = packed & 0xff;
    }
  };

  if (mode == "binary") {
    const std::size_t need = n * row;
    if (data.size() < pos || data.size() - pos < need)
      throw std::runtime_error(path + ": PCD binary data truncated: " + std::to_string(need) +
                               " bytes expected for " + std::to_string(n) + " points, " +
                               std::to_string(data.size() > pos ? data.size() - pos : 0) + " present");
    const auto* base = reinterpret_cast<const unsigned char*>(data.data()) + pos;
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
        while (p < end && std::isspace(static_cast<unsigned char>(*p))) ++p;
        if (p >= end)
          throw std::runtime_error(path + ": PCD ascii data ends at point " + std::to_string(i) +
                                   " of " + std::to_string(n));
        const char* b = p;
        while (p < end && !std::isspace(static_cast<unsigned char>(*p))) ++p;
        double v = 0;
        const std::string_view tokv(b, static_cast<std::size_t>(p - b));
        if (!detail::parseNumber(b, p, &v))
          throw std::runtime_error(path + ": PCD ascii point " + std::to_string(i) + ": '" +
                                   std::string(tokv) + "' is not a number");
        if (col_types[ci] == ScalarType::kFloat32) v = static_cast<float>(v);  // the file's precision
        store(ci, i, v, nullptr);
      }
    }
  }
  return cloud;
}

void writePcd(const std::string& path, const PointCloud& cloud, PcdFormat format) {
  for (const auto& [name, values] : cloud.fields)
    if (values.size() != cloud.size())
      throw std::invalid_argument(path + ": field '" + name + "' has " + std::to_string(values.size()) +
                                  " values for " + std::to_string(cloud.size()) + " points");
  // Columns: x y z, packed rgb when red/green/blue exist (what PCL, Open3D and CloudCompare
  // read as colour), then every other field with its own type.
  const bool rgb = cloud.has("red") && cloud.has("green") && cloud.has("blue");
  struct Out {
    std::string name;
    ScalarType type;
    const std::vector<double>* v;
  };
  std::vector<Out> outs;
  for (const auto& [name, values] : cloud.fields) {
    if (rgb && (name == "red" || name == "green" || name == "blue")) continue;
    outs.push_back({name, cloud.typeOf(name), &values});
  }
  std::string header = "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z";
  if (rgb) header += " rgb";
  for (const auto& o : outs) header += " " + o.name;
  header += "\nSIZE 4 4 4";
  if (rgb) header += " 4";
  for (const auto& o : outs) header += " " + std::to_string(scalarSize(o.type));
  header += "\nTYPE F F F";
  if (rgb) header += " U";
  for (const auto& o : outs) header += std::string(" ") + pcdTypeChar(o.type);
  header += "\nCOUNT 1 1 1";
  if (rgb) header += " 1";
  for (std::size_t i = 0; i < outs.size(); ++i) header += " 1";
  const std::string n = std::to_string(cloud.size());
  header += "\nWIDTH " + n + "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " + n + "\nDATA " +
            (format == PcdFormat::kBinary ? "binary" : "ascii") + "\n";
  auto packed = [&](std::size_t i) -> std::uint32_t {
    auto c = [&](const char* ch) {
      const double v = cloud.fields.at(ch)[i];
      return static_cast<std::uint32_t>(std::clamp(std::nearbyint(v == v ? v : 0.0), 0.0, 255.0));
    };
    return (c("red") << 16) | (c("green") << 8) | c("blue");
  };

  writeFileAtomically(path, [&](std::ostream& os) {
    os << header;
    const std::size_t N = cloud.size();
    constexpr std::size_t kBlock = 4096;  // points per buffered write
    if (format == PcdFormat::kBinary) {
      std::size_t row = 12 + (rgb ? 4 : 0);
      for (const auto& o : outs) row += scalarSize(o.type);
      std::vector<unsigned char> buf(row * kBlock);
      for (std::size_t b = 0; b < N; b += kBlock) {
        const std::size_t m = std::min(kBlock, N - b);
        for (std::size_t j = 0; j < m; ++j) {
          const std::size_t i = b + j;
          unsigned char* r = buf.data() + j * row;
          std::memcpy(r, cloud.xyz[i].data(), 12);
          std::size_t off = 12;
          if (rgb) {
            const std::uint32_t c = packed(i);
            std::memcpy(r + off, &c, 4);
            off += 4;
          }
          for (const auto& o : outs) {
            writeScalar(r + off, o.type, (*o.v)[i]);
            off += scalarSize(o.type);
          }
        }
        os.write(reinterpret_cast<const char*>(buf.data()), static_cast<std::streamsize>(m * row));
      }
    } else {
      std::string text;
      for (std::size_t i = 0; i < N; ++i) {
        for (int a = 0; a < 3; ++a) {
          if (a) text += ' ';
          text += detail::formatValue(cloud.xyz[i][a], ScalarType::kFloat32);
        }
        if (rgb) text += ' ' + std::to_string(packed(i));
        for (const auto& o : outs) {
          text += ' ';
          text += detail::formatValue((*o.v)[i], o.type);
        }
        text += '\n';
        if (text.size() > (1 << 20)) {
          os << text;
          text.clear();
        }
      }
      os << text;
    }
  });
}

}  // namespace crackscan::io
