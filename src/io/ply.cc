// PLY (Greg Turk's format, as read by CloudCompare, Open3D, PCL, MeshLab): the vertex element's
// scalar properties become fields; other elements are skipped where their size allows.
#include "core/profile.h"
#include "io/ply.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <stdexcept>

#include "core/atomic_file.h"
#include "io/detail.h"
#include "io/pcd.h"

namespace crackscan::io {

namespace {

bool plyType(const std::string& s, ScalarType* t) {
  static const std::pair<const char*, ScalarType> kNames[] = {
      {"char", ScalarType::kInt8},     {"int8", ScalarType::kInt8},
      {"uchar", ScalarType::kUInt8},   {"uint8", ScalarType::kUInt8},
      {"short", ScalarType::kInt16},   {"int16", ScalarType::kInt16},
      {"ushort", ScalarType::kUInt16}, {"uint16", ScalarType::kUInt16},
      {"int", ScalarType::kInt32},     {"int32", ScalarType::kInt32},
      {"uint", ScalarType::kUInt32},   {"uint32", ScalarType::kUInt32},
      {"float", ScalarType::kFloat32}, {"float32", ScalarType::kFloat32},
      {"double", ScalarType::kFloat64}, {"float64", ScalarType::kFloat64}};
  for (const auto& [n, v] : kNames)
    if (s == n) {
      *t = v;
      return true;
    }
  return false;
}

// Names that CloudCompare/MeshLab/Open3D expect.
const char* plyTypeName(ScalarType t) {
  switch (t) {
    case ScalarType::kInt8: return "char";
    case ScalarType::kUInt8: return "uchar";
    case ScalarType::kInt16: return "short";
    case ScalarType::kUInt16: return "ushort";
    case ScalarType::kInt32: return "int";
    case ScalarType::kUInt32: return "uint";
    case ScalarType::kFloat32: return "float";
    case ScalarType::kFloat64: return "double";
  }
  return "float";
}

struct PlyProperty {
  std::string name;
  ScalarType type = ScalarType::kFloat32;
  bool is_list = false;
  ScalarType count_type = ScalarType::kUInt8;
};

struct PlyElement {
  std::string name;
  long long count = 0;
  std::vector<PlyProperty> props;
};

enum class Enc { kAscii, kLittle, kBig };

}  // namespace

PointCloud readPly(const std::string& path) {
  ScopedStep step("io/read ply");
  const std::string data = detail::readFile(path);
  std::size_t pos = 0;
  int line_no = 0;
  Enc enc = Enc::kAscii;
  bool have_format = false;
  std::vector<PlyElement> elements;
  auto nextLine = [&]() -> std::string {
    std::string line;
    if (!detail::nextHeaderLine(data, pos, line_no, &line))
      throw std::runtime_error(path + ": PLY header ends before end_header");
    return line;
  };
  if (nextLine() != "ply") throw std::runtime_error(path + ": not a PLY file (first line is not 'ply')");
  for (;;) {
    const std::string line = nextLine();
    const auto tok = detail::splitWs(line);
    auto bad = [&](const std::string& why) {
      return std::runtime_error(path + ": PLY header line " + std::to_string(line_no) + " ('" +
                                line + "'): " + why);
    };
    if (tok.empty() || tok[0] == "comment" || tok[0] == "obj_info") continue;
    if (tok[0] == "end_header") break;
    if (tok[0] == "format") {
      if (tok.size() < 2) throw bad("missing format");
      if (tok[1] == "ascii") enc = Enc::kAscii;
      else if (tok[1] == "binary_little_endian") enc = Enc::kLittle;
      else if (tok[1] == "binary_big_endian") enc = Enc::kBig;
      else throw bad("unknown format");
      have_format = true;
    } else if (tok[0] == "element") {
      if (tok.size() < 3) throw bad("expected 'element NAME COUNT'");
      PlyElement e;
      e.name = tok[1];
      const auto r = std::from_chars(tok[2].data(), tok[2].data() + tok[2].size(), e.count);
      if (r.ec != std::errc() || e.count < 0) throw bad("bad element count");
      elements.push_back(e);
    } else if (tok[0] == "property") {
      if (elements.empty()) throw bad("property before any element");
      PlyProperty p;
      if (tok.size() >= 5 && tok[1] == "list") {
        p.is_list = true;
        if (!plyType(tok[2], &p.count_type) || !plyType(tok[3], &p.type)) throw bad("unknown type");
        p.name = tok[4];
      } else if (tok.size() >= 3) {
        if (!plyType(tok[1], &p.type)) throw bad("unknown type '" + tok[1] + "'");
        p.name = tok[2];
      } else {
        throw bad("expected 'property TYPE NAME'");
      }
      elements.back().props.push_back(p);
    } else {
      throw bad("unknown header keyword '" + tok[0] + "'");
    }
  }
  if (!have_format) throw std::runtime_error(path + ": PLY header has no format line");
  const auto vit = std::find_if(elements.begin(), elements.end(),
                                [](const PlyElement& e) { return e.name == "vertex"; });
  if (vit == elements.end()) throw std::runtime_error(path + ": PLY has no vertex element");
  const PlyElement& vertex = *vit;
  for (const auto& p : vertex.props)
    if (p.is_list)
      throw std::runtime_error(path + ": PLY vertex property '" + p.name + "' is a list (unsupported)");
  int axis_of[3] = {-1, -1, -1};
  for (std::size_t i = 0; i < vertex.props.size(); ++i) {
    const auto& nm = vertex.props[i].name;
    if (nm == "x" || nm == "y" || nm == "z") {
      if (axis_of[nm[0] - 'x'] >= 0)
        throw std::runtime_error(path + ": PLY vertex property '" + nm + "' appears twice");
      axis_of[nm[0] - 'x'] = static_cast<int>(i);
    }
  }
  for (int a = 0; a < 3; ++a)
    if (axis_of[a] < 0)
      throw std::runtime_error(path + ": PLY vertex has no '" + std::string(1, char('x' + a)) + "' property");

  const std::size_t n = static_cast<std::size_t>(vertex.count);
  // Where the vertices start and whether the body can hold them, before anything is allocated
  // for them (a header claiming 2^40 vertices in a small file is refused, not allocated).
  std::size_t row = 0;
  std::vector<std::size_t> offs;
  for (const auto& p : vertex.props) {
    offs.push_back(row);
    row += scalarSize(p.type);
  }
  const std::size_t avail = data.size() - std::min(pos, data.size());
  std::size_t off = pos;  // binary: first vertex byte
  if (enc == Enc::kAscii) {
    // An ascii value takes at least one character and one separator.
    if (n > 0 && n > (avail + 1) / 2 / vertex.props.size())
      throw std::runtime_error(path + ": PLY ascii data too short: " + std::to_string(n) + " vertices of " +
                               std::to_string(vertex.props.size()) + " values cannot fit in " +
                               std::to_string(avail) + " bytes");
  } else {
    for (const auto& e : elements) {
      if (&e == &vertex) break;
      std::size_t sz = 0;
      for (const auto& p : e.props) {
        if (p.is_list)
          throw std::runtime_error(path + ": PLY element '" + e.name +
                                   "' with list properties precedes the vertices (unsupported)");
        sz += scalarSize(p.type);
      }
      const std::size_t count = static_cast<std::size_t>(e.count);
      if (sz > 0 && (off > data.size() || count > (data.size() - off) / sz))
        throw std::runtime_error(path + ": PLY binary data truncated: element '" + e.name + "' (" +
                                 std::to_string(e.count) + " x " + std::to_string(sz) +
                                 " bytes) does not fit in the file");
      off += sz * count;
    }
    if (off > data.size() || n > (data.size() - off) / row)
      throw std::runtime_error(path + ": PLY binary data truncated: " + std::to_string(n) + " vertices of " +
                               std::to_string(row) + " bytes expected, " +
                               std::to_string(off < data.size() ? data.size() - off : 0) + " bytes present");
  }
  PointCloud cloud;
  cloud.xyz.assign(n, Eigen::Vector3f::Zero());
  std::vector<std::vector<double>*> dst(vertex.props.size(), nullptr);
  for (std::size_t i = 0; i < vertex.props.size(); ++i) {
    const auto& p = vertex.props[i];
    if (static_cast<int>(i) == axis_of[0] || static_cast<int>(i) == axis_of[1] ||
        static_cast<int>(i) == axis_of[2])
      continue;
    if (cloud.fields.count(p.name))
      throw std::runtime_error(path + ": PLY vertex property '" + p.name + "' appears twice");
    cloud.fields[p.name].assign(n, 0.0);
    cloud.types[p.name] = p.type;
  }
  for (std::size_t i = 0; i < vertex.props.size(); ++i)
    if (cloud.fields.count(vertex.props[i].name)) dst[i] = &cloud.fields[vertex.props[i].name];
  auto store = [&](std::size_t prop, std::size_t i, double v) {
    for (int a = 0; a < 3; ++a)
      if (axis_of[a] == static_cast<int>(prop)) {
        cloud.xyz[i][a] = static_cast<float>(v);
        return;
      }
    (*dst[prop])[i] = v;
  };

  if (enc == Enc::kAscii) {
    const char* p = data.data() + pos;
    const char* end = data.data() + data.size();
    auto skipLine = [&] {
      while (p < end && *p != '\n') ++p;
      if (p < end) ++p;
    };
    for (const auto& e : elements) {
      if (&e == &vertex) break;
      for (long long k = 0; k < e.count && p < end; ++k) skipLine();  // ascii elements are one per line
    }
    for (std::size_t i = 0; i < n; ++i) {
      for (std::size_t j = 0; j < vertex.props.size(); ++j) {
        double v = 0;
        std::string_view tok;
        const auto r = detail::nextAsciiValue(p, end, vertex.props[j].type, &v, &tok);
        if (r == detail::AsciiToken::kEnd)
          throw std::runtime_error(path + ": PLY ascii data ends at vertex " + std::to_string(i) + " of " +
                                   std::to_string(n));
        if (r == detail::AsciiToken::kNotANumber)
          throw std::runtime_error(path + ": PLY ascii vertex " + std::to_string(i) + ": '" + std::string(tok) +
                                   "' is not a number");
        store(j, i, v);
      }
    }
  } else {
    const auto* base = reinterpret_cast<const unsigned char*>(data.data()) + off;
    unsigned char tmp[8];
    for (std::size_t i = 0; i < n; ++i) {
      const unsigned char* r = base + i * row;
      for (std::size_t j = 0; j < vertex.props.size(); ++j) {
        const ScalarType t = vertex.props[j].type;
        const unsigned char* q = r + offs[j];
        if (enc == Enc::kBig) {
          const std::size_t s = scalarSize(t);
          for (std::size_t b = 0; b < s; ++b) tmp[b] = q[s - 1 - b];
          q = tmp;
        }
        store(j, i, detail::readScalar(q, t));
      }
    }
  }
  return cloud;
}

void writePly(const std::string& path, const PointCloud& cloud, PlyFormat format,
              const std::vector<std::string>& comments) {
  ScopedStep step("io/write ply");
  detail::requireFieldSizes(path, cloud);
  std::string header = "ply\nformat ";
  header += format == PlyFormat::kAscii ? "ascii" : "binary_little_endian";
  header += " 1.0\ncomment written by crackscan\n";
  for (const auto& c : comments) {
    if (c.find_first_of("\r\n") != std::string::npos)
      throw std::invalid_argument(path + ": PLY comment holds a line break: '" + c + "'");
    header += "comment " + c + "\n";
  }
  header += "element vertex " + std::to_string(cloud.size()) +
            "\nproperty float x\nproperty float y\nproperty float z\n";
  std::vector<detail::ColumnOut> outs;
  for (const auto& [name, values] : cloud.fields) {
    header += std::string("property ") + plyTypeName(cloud.typeOf(name)) + " " + name + "\n";
    outs.push_back({cloud.typeOf(name), &values});
  }
  header += "end_header\n";
  writeFileAtomically(path, [&](std::ostream& os) {
    os << header;
    detail::writePointRows(os, cloud, outs, format == PlyFormat::kBinaryLittleEndian);
  });
}

PointCloud readCloud(const std::string& path) {
  const std::string ext = detail::extensionOf(path);
  if (ext == "pcd") return readPcd(path);
  if (ext == "ply") return readPly(path);
  throw std::runtime_error(path + ": unknown point-cloud extension '." + ext + "' (expected .pcd or .ply)");
}

void writeCloud(const std::string& path, const PointCloud& cloud) {
  const std::string ext = detail::extensionOf(path);
  if (ext == "pcd") return writePcd(path, cloud, PcdFormat::kBinary);
  if (ext == "ply") return writePly(path, cloud, PlyFormat::kBinaryLittleEndian);
  throw std::runtime_error(path + ": unknown point-cloud extension '." + ext + "' (expected .pcd or .ply)");
}

}  // namespace crackscan::io
