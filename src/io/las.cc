#include "io/las.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <ctime>
#include <limits>
#include <stdexcept>

#include "core/atomic_file.h"
#include "io/detail.h"

namespace crackscan::io {
namespace {

// LAS 1.4 R15: public header block sizes per version, point record sizes per format.
constexpr std::size_t kHeader14 = 375, kHeader13 = 235, kHeader12 = 227;
constexpr std::size_t kVlrHeader = 54, kExtraBytesDescriptor = 192;
constexpr std::uint16_t kGlobalEncodingWkt = 1u << 4;  // required for point formats 6-10
constexpr int kWriteFormat = 7;
constexpr std::size_t kFormat7Size = 36;

std::size_t baseRecordSize(int format) {
  switch (format) {
    case 0: return 20;
    case 1: return 28;
    case 2: return 26;
    case 3: return 34;
    case 6: return 30;
    case 7: return 36;
    case 8: return 38;
    default: return 0;
  }
}
bool hasGpsTime(int f) { return f == 1 || f == 3 || f >= 6; }
bool hasRgb(int f) { return f == 2 || f == 3 || f == 7 || f == 8; }

// Extra bytes data types 1-10 (LAS 1.4 table 24) <-> ScalarType. 7/8 (64-bit integers) read as float64.
int extraBytesType(ScalarType t) {
  switch (t) {
    case ScalarType::kUInt8: return 1;
    case ScalarType::kInt8: return 2;
    case ScalarType::kUInt16: return 3;
    case ScalarType::kInt16: return 4;
    case ScalarType::kUInt32: return 5;
    case ScalarType::kInt32: return 6;
    case ScalarType::kFloat32: return 9;
    case ScalarType::kFloat64: return 10;
  }
  return 0;
}
std::size_t extraBytesSize(int type) {
  static const std::size_t sizes[] = {0, 1, 1, 2, 2, 4, 4, 8, 8, 4, 8};
  return type >= 1 && type <= 10 ? sizes[type] : 0;
}

template <class T>
void put(std::string& b, std::size_t at, T v) {
  std::memcpy(&b[at], &v, sizeof(T));  // little-endian hosts only, as the other io writers
}
template <class T>
T get(const std::string& b, std::size_t at) {
  T v;
  std::memcpy(&v, &b[at], sizeof(T));
  return v;
}
void putText(std::string& b, std::size_t at, const std::string& s, std::size_t n) {
  std::memcpy(&b[at], s.data(), std::min(s.size(), n));  // the rest stays NUL
}
std::string getText(const std::string& b, std::size_t at, std::size_t n) {
  std::string s = b.substr(at, n);
  s.resize(std::strlen(s.c_str()));
  return s;
}

std::string vlrBytes(const LasVlr& v, const std::string& path) {
  if (v.data.size() > 65535)
    throw std::invalid_argument(path + ": VLR '" + v.user_id + "' " + std::to_string(v.record_id) + " holds " +
                                std::to_string(v.data.size()) + " bytes, at most 65535");
  std::string b(kVlrHeader, '\0');
  putText(b, 2, v.user_id, 16);
  put<std::uint16_t>(b, 18, v.record_id);
  put<std::uint16_t>(b, 20, static_cast<std::uint16_t>(v.data.size()));
  putText(b, 22, v.description, 32);
  return b + v.data;
}

struct ExtraField {
  std::string name;
  int type = 0;            // extra bytes data type; 0 = undocumented bytes (skipped)
  std::size_t size = 0;    // bytes in the record
  double scale = 1, offset = 0;
};

[[noreturn]] void bad(const std::string& path, const std::string& what) {
  throw std::runtime_error(path + ": " + what);
}

std::vector<ExtraField> parseExtraBytes(const LasVlr& v, const std::string& path) {
  if (v.data.size() % kExtraBytesDescriptor != 0)
    bad(path, "extra bytes VLR (LASF_Spec 4) has " + std::to_string(v.data.size()) +
                  " bytes, not a multiple of 192");
  std::vector<ExtraField> out;
  for (std::size_t k = 0; k < v.data.size() / kExtraBytesDescriptor; ++k) {
    const std::size_t at = k * kExtraBytesDescriptor;
    ExtraField f;
    f.type = static_cast<unsigned char>(v.data[at + 2]);
    const unsigned options = static_cast<unsigned char>(v.data[at + 3]);
    f.name = getText(v.data, at + 4, 32);
    if (f.type == 0) {
      f.size = options;  // undocumented extra bytes: options holds their count
    } else if (f.type <= 10) {
      f.size = extraBytesSize(f.type);
    } else {
      bad(path, "extra bytes field '" + f.name + "' has data type " + std::to_string(f.type) +
                    " (deprecated array types 11-30 are not supported)");
    }
    if (f.type != 0 && f.name.empty()) bad(path, "extra bytes descriptor " + std::to_string(k) + " has no name");
    if (options & 0x08) f.scale = get<double>(v.data, at + 112);
    if (options & 0x10) f.offset = get<double>(v.data, at + 136);
    out.push_back(f);
  }
  return out;
}

double readExtra(const unsigned char* p, int type) {
  switch (type) {
    case 1: return detail::readScalar(p, ScalarType::kUInt8);
    case 2: return detail::readScalar(p, ScalarType::kInt8);
    case 3: return detail::readScalar(p, ScalarType::kUInt16);
    case 4: return detail::readScalar(p, ScalarType::kInt16);
    case 5: return detail::readScalar(p, ScalarType::kUInt32);
    case 6: return detail::readScalar(p, ScalarType::kInt32);
    case 7: { std::uint64_t v; std::memcpy(&v, p, 8); return static_cast<double>(v); }
    case 8: { std::int64_t v; std::memcpy(&v, p, 8); return static_cast<double>(v); }
    case 9: return detail::readScalar(p, ScalarType::kFloat32);
    case 10: return detail::readScalar(p, ScalarType::kFloat64);
    default: return 0;
  }
}
ScalarType extraScalarType(const ExtraField& f) {
  if (f.scale != 1 || f.offset != 0) return ScalarType::kFloat64;
  switch (f.type) {
    case 1: return ScalarType::kUInt8;
    case 2: return ScalarType::kInt8;
    case 3: return ScalarType::kUInt16;
    case 4: return ScalarType::kInt16;
    case 5: return ScalarType::kUInt32;
    case 6: return ScalarType::kInt32;
    case 9: return ScalarType::kFloat32;
    default: return ScalarType::kFloat64;
  }
}

}  // namespace

void LasWriteOptions::check() const {
  if (!(scale > 0) || !std::isfinite(scale)) throw std::invalid_argument("LasWriteOptions.scale must be > 0");
  if (!transform.matrix().allFinite()) throw std::invalid_argument("LasWriteOptions.transform is not finite");
  if (wkt.empty()) throw std::invalid_argument("LasWriteOptions.wkt is empty (point format 7 requires a WKT record)");
  for (const auto& f : extra_fields)
    if (f.empty() || f.size() > 32)
      throw std::invalid_argument("LasWriteOptions.extra_fields: name '" + f + "' must have 1-32 characters");
  for (const auto& [name, text] : extra_descriptions)
    if (text.size() > 32)
      throw std::invalid_argument("LasWriteOptions.extra_descriptions: '" + name + "' has more than 32 characters");
  for (const auto& v : vlrs)
    if (v.user_id.size() > 16 || v.description.size() > 32)
      throw std::invalid_argument("LasWriteOptions.vlrs: '" + v.user_id + "' user id > 16 or description > 32 characters");
}

LasWriteResult writeLas(const std::string& path, const PointCloud& cloud, const LasWriteOptions& o) {
  o.check();
  detail::requireFieldSizes(path, cloud);
  struct Extra {
    std::string name;
    ScalarType type;
    const std::vector<double>* values;
  };
  std::vector<Extra> extras;
  std::size_t record = kFormat7Size;
  for (const auto& name : o.extra_fields) {
    if (!cloud.has(name)) throw std::invalid_argument(path + ": extra bytes field '" + name + "' is not in the cloud");
    extras.push_back({name, cloud.typeOf(name), &cloud.field(name)});
    record += scalarSize(cloud.typeOf(name));
  }
  if (record > 65535) throw std::invalid_argument(path + ": point record of " + std::to_string(record) + " bytes");

  // Positions in file units, in double; LAS cannot hold non-finite ones.
  LasWriteResult res;
  std::vector<Eigen::Vector3d> p;
  std::vector<std::size_t> keep;
  p.reserve(cloud.size());
  keep.reserve(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3d q = o.transform * cloud.xyz[i].cast<double>();
    if (!q.allFinite()) {
      ++res.skipped_non_finite;
      continue;
    }
    p.push_back(q);
    keep.push_back(i);
  }
  Eigen::Vector3d lo = Eigen::Vector3d::Zero(), hi = Eigen::Vector3d::Zero();
  if (!p.empty()) {
    lo = hi = p[0];
    for (const auto& q : p) lo = lo.cwiseMin(q), hi = hi.cwiseMax(q);
  }
  const Eigen::Vector3d offset = lo.array().floor();
  constexpr double kMaxInt = std::numeric_limits<std::int32_t>::max();
  for (int a = 0; a < 3; ++a)
    if ((hi[a] - offset[a]) / o.scale > kMaxInt)
      throw std::invalid_argument(path + ": the extent along " + std::string(1, char('X' + a)) + " (" +
                                  std::to_string(hi[a] - offset[a]) + " file units) does not fit int32 at scale " +
                                  std::to_string(o.scale));
  std::vector<std::array<std::int32_t, 3>> q(p.size());
  Eigen::Vector3d qlo = Eigen::Vector3d::Zero(), qhi = Eigen::Vector3d::Zero();
  for (std::size_t k = 0; k < p.size(); ++k) {
    for (int a = 0; a < 3; ++a) q[k][a] = static_cast<std::int32_t>(std::llround((p[k][a] - offset[a]) / o.scale));
    const Eigen::Vector3d back(q[k][0] * o.scale + offset[0], q[k][1] * o.scale + offset[1], q[k][2] * o.scale + offset[2]);
    if (k == 0) qlo = qhi = back;
    qlo = qlo.cwiseMin(back), qhi = qhi.cwiseMax(back);
  }

  std::vector<LasVlr> vlrs;
  // R15 2.5: the WKT string is null-terminated.
  vlrs.push_back({"LASF_Projection", 2112, "OGC WKT coordinate system", o.wkt + '\0'});
  if (!extras.empty()) {
    LasVlr eb{"LASF_Spec", 4, "extra bytes", std::string(extras.size() * kExtraBytesDescriptor, '\0')};
    for (std::size_t k = 0; k < extras.size(); ++k) {
      const std::size_t at = k * kExtraBytesDescriptor;
      eb.data[at + 2] = static_cast<char>(extraBytesType(extras[k].type));
      putText(eb.data, at + 4, extras[k].name, 32);
      const auto d = o.extra_descriptions.find(extras[k].name);
      putText(eb.data, at + 160,
              d != o.extra_descriptions.end() ? d->second : extras[k].name + " (" + toString(extras[k].type) + ")", 32);
    }
    vlrs.push_back(std::move(eb));
  }
  vlrs.insert(vlrs.end(), o.vlrs.begin(), o.vlrs.end());
  std::string vlr_block;
  for (const auto& v : vlrs) vlr_block += vlrBytes(v, path);

  std::string h(kHeader14, '\0');
  h.replace(0, 4, "LASF");
  put<std::uint16_t>(h, 6, kGlobalEncodingWkt);
  h[24] = 1, h[25] = 4;
  putText(h, 26, "OTHER", 32);
  putText(h, 58, o.generating_software, 32);
  const std::time_t now = std::time(nullptr);
  std::tm utc{};
  gmtime_r(&now, &utc);
  put<std::uint16_t>(h, 90, static_cast<std::uint16_t>(utc.tm_yday + 1));
  put<std::uint16_t>(h, 92, static_cast<std::uint16_t>(utc.tm_year + 1900));
  put<std::uint16_t>(h, 94, kHeader14);
  put<std::uint32_t>(h, 96, static_cast<std::uint32_t>(kHeader14 + vlr_block.size()));
  put<std::uint32_t>(h, 100, static_cast<std::uint32_t>(vlrs.size()));
  h[104] = static_cast<char>(kWriteFormat);
  put<std::uint16_t>(h, 105, static_cast<std::uint16_t>(record));
  // 107-130: legacy point counts, 0 for point formats 6-10.
  for (int a = 0; a < 3; ++a) {
    put<double>(h, 131 + 8 * a, o.scale);
    put<double>(h, 155 + 8 * a, offset[a]);
    put<double>(h, 179 + 16 * a, qhi[a]);  // max x, min x, max y, min y, max z, min z
    put<double>(h, 187 + 16 * a, qlo[a]);
  }
  put<std::uint64_t>(h, 247, p.size());
  put<std::uint64_t>(h, 255, p.size());  // all first returns

  auto channel = [&](const char* name, std::size_t i) -> std::uint16_t {
    if (!cloud.has(name)) return 0;
    const double v = cloud.field(name)[i];
    if (!std::isfinite(v)) return 0;
    const double s = cloud.typeOf(name) == ScalarType::kUInt8 ? 257.0 : 1.0;  // 255 -> 65535
    return static_cast<std::uint16_t>(std::clamp(std::round(v * s), 0.0, 65535.0));
  };
  const std::vector<double>* cls = cloud.has("classification") ? &cloud.field("classification") : nullptr;
  writeFileAtomically(path, [&](std::ostream& os) {
    os.write(h.data(), static_cast<std::streamsize>(h.size()));
    os.write(vlr_block.data(), static_cast<std::streamsize>(vlr_block.size()));
    constexpr std::size_t kBlock = 4096;
    std::vector<unsigned char> buf(kBlock * record);
    for (std::size_t b = 0; b < keep.size(); b += kBlock) {
      const std::size_t m = std::min(kBlock, keep.size() - b);
      std::fill(buf.begin(), buf.end(), 0);
      for (std::size_t j = 0; j < m; ++j) {
        const std::size_t k = b + j, i = keep[k];
        unsigned char* r = buf.data() + j * record;
        std::memcpy(r, q[k].data(), 12);
        const std::uint16_t in = channel("intensity", i);
        std::memcpy(r + 12, &in, 2);
        r[14] = 0x11;  // return 1 of 1
        r[16] = cls ? static_cast<std::uint8_t>(std::clamp((*cls)[i], 0.0, 255.0)) : kLasClassOther;
        const std::uint16_t rgb[3] = {channel("red", i), channel("green", i), channel("blue", i)};
        std::memcpy(r + 30, rgb, 6);
        std::size_t off = kFormat7Size;
        for (const auto& e : extras) {
          detail::writeScalar(r + off, e.type, (*e.values)[i]);
          off += scalarSize(e.type);
        }
      }
      os.write(reinterpret_cast<const char*>(buf.data()), static_cast<std::streamsize>(m * record));
    }
  });
  res.points = p.size();
  res.min = qlo;
  res.max = qhi;
  return res;
}

LasCloud readLas(const std::string& path) {
  const std::string b = detail::readFile(path);
  if (b.size() < 4 || b.compare(0, 4, "LASF") != 0) bad(path, "not a LAS file (no 'LASF' file signature)");
  if (b.size() < kHeader12) bad(path, "truncated public header (" + std::to_string(b.size()) + " bytes, at least 227)");
  LasCloud out;
  LasHeader& H = out.header;
  H.version_major = static_cast<unsigned char>(b[24]);
  H.version_minor = static_cast<unsigned char>(b[25]);
  const std::string version = std::to_string(H.version_major) + "." + std::to_string(H.version_minor);
  if (H.version_major != 1 || H.version_minor > 4) bad(path, "unsupported LAS version " + version + " (1.0-1.4)");
  H.global_encoding = get<std::uint16_t>(b, 6);
  H.system_identifier = getText(b, 26, 32);
  H.generating_software = getText(b, 58, 32);
  H.creation_day = get<std::uint16_t>(b, 90);
  H.creation_year = get<std::uint16_t>(b, 92);
  H.header_size = get<std::uint16_t>(b, 94);
  const std::size_t need = H.version_minor >= 4 ? kHeader14 : H.version_minor == 3 ? kHeader13 : kHeader12;
  if (H.header_size < need)
    bad(path, "header size " + std::to_string(H.header_size) + " is below the " + std::to_string(need) +
                  " bytes of LAS " + version);
  if (b.size() < H.header_size)
    bad(path, "truncated: header size " + std::to_string(H.header_size) + " but the file has " +
                  std::to_string(b.size()) + " bytes");
  H.offset_to_points = get<std::uint32_t>(b, 96);
  H.vlr_count = get<std::uint32_t>(b, 100);
  const unsigned format_byte = static_cast<unsigned char>(b[104]);
  if (format_byte & 0xC0) bad(path, "point data is compressed (LAZ, point format byte " + std::to_string(format_byte) +
                                        "); decompress it first (e.g. laszip)");
  H.point_format = static_cast<int>(format_byte);
  const std::size_t base = baseRecordSize(H.point_format);
  if (base == 0) bad(path, "unsupported point data record format " + std::to_string(H.point_format) + " (0-3, 6-8)");
  H.point_record_length = get<std::uint16_t>(b, 105);
  if (H.point_record_length < base)
    bad(path, "point data record length " + std::to_string(H.point_record_length) + " is below the " +
                  std::to_string(base) + " bytes of point format " + std::to_string(H.point_format));
  const std::uint64_t legacy = get<std::uint32_t>(b, 107);
  H.points = legacy;
  if (H.version_minor >= 4) {
    const std::uint64_t n64 = get<std::uint64_t>(b, 247);
    if (n64 != 0 || H.point_format >= 6) H.points = n64;
    if (legacy != 0 && n64 != 0 && legacy != n64)
      bad(path, "legacy point count " + std::to_string(legacy) + " differs from the point count " + std::to_string(n64));
  }
  for (int a = 0; a < 3; ++a) {
    H.scale[a] = get<double>(b, 131 + 8 * a);
    H.offset[a] = get<double>(b, 155 + 8 * a);
    H.max[a] = get<double>(b, 179 + 16 * a);
    H.min[a] = get<double>(b, 187 + 16 * a);
    if (!(H.scale[a] != 0) || !std::isfinite(H.scale[a]) || !std::isfinite(H.offset[a]))
      bad(path, std::string("scale or offset of ") + char('X' + a) + " is zero or not finite");
  }
  if (H.offset_to_points < H.header_size || H.offset_to_points > b.size())
    bad(path, "offset to point data " + std::to_string(H.offset_to_points) + " lies outside [header size " +
                  std::to_string(H.header_size) + ", file size " + std::to_string(b.size()) + "]");

  std::size_t at = H.header_size;
  std::vector<ExtraField> extras;
  for (std::uint32_t k = 0; k < H.vlr_count; ++k) {
    if (at + kVlrHeader > H.offset_to_points)
      bad(path, "VLR " + std::to_string(k) + " of " + std::to_string(H.vlr_count) +
                    " runs past the start of the point data (byte " + std::to_string(H.offset_to_points) + ")");
    LasVlr v;
    v.user_id = getText(b, at + 2, 16);
    v.record_id = get<std::uint16_t>(b, at + 18);
    const std::size_t len = get<std::uint16_t>(b, at + 20);
    v.description = getText(b, at + 22, 32);
    if (at + kVlrHeader + len > H.offset_to_points)
      bad(path, "VLR " + std::to_string(k) + " ('" + v.user_id + "' " + std::to_string(v.record_id) + ", " +
                    std::to_string(len) + " bytes) runs past the start of the point data (byte " +
                    std::to_string(H.offset_to_points) + ")");
    v.data = b.substr(at + kVlrHeader, len);
    at += kVlrHeader + len;
    if (v.user_id == "LASF_Spec" && v.record_id == 4) extras = parseExtraBytes(v, path);
    if (v.user_id == "LASF_Projection" && v.record_id == 2112) out.wkt = getText(v.data, 0, v.data.size());
    out.vlrs.push_back(std::move(v));
  }
  std::size_t extra_size = 0;
  for (const auto& e : extras) extra_size += e.size;
  if (base + extra_size > H.point_record_length)
    bad(path, "extra bytes (" + std::to_string(extra_size) + ") do not fit the point record length " +
                  std::to_string(H.point_record_length) + " of point format " + std::to_string(H.point_format));
  const std::uint64_t data_end = H.offset_to_points + H.points * H.point_record_length;
  if (H.points > (b.size() - H.offset_to_points) / H.point_record_length || data_end > b.size())
    bad(path, "truncated: the header promises " + std::to_string(H.points) + " points of " +
                  std::to_string(H.point_record_length) + " bytes from byte " + std::to_string(H.offset_to_points) +
                  ", but the file has " + std::to_string(b.size()) + " bytes");

  const std::size_t n = H.points;
  const int f = H.point_format;
  out.xyz.resize(n);
  out.cloud.xyz.resize(n);
  std::vector<double> intensity(n), cls(n), gps(n), red, green, blue, nir;
  if (hasRgb(f)) red.resize(n), green.resize(n), blue.resize(n);
  if (f == 8) nir.resize(n);
  std::vector<std::vector<double>> ev(extras.size(), std::vector<double>(n));
  const std::size_t rgb_at = f == 2 ? 20 : f == 3 ? 28 : 30;
  const auto* data = reinterpret_cast<const unsigned char*>(b.data()) + H.offset_to_points;
  for (std::size_t i = 0; i < n; ++i) {
    const unsigned char* r = data + i * H.point_record_length;
    for (int a = 0; a < 3; ++a) {
      std::int32_t v;
      std::memcpy(&v, r + 4 * a, 4);
      out.xyz[i][a] = v * H.scale[a] + H.offset[a];
    }
    out.cloud.xyz[i] = out.xyz[i].cast<float>();
    intensity[i] = detail::readScalar(r + 12, ScalarType::kUInt16);
    cls[i] = f >= 6 ? r[16] : (r[15] & 0x1F);  // formats 0-5: low 5 bits, flags above
    if (hasGpsTime(f)) gps[i] = detail::readScalar(r + (f >= 6 ? 22 : 20), ScalarType::kFloat64);
    if (hasRgb(f)) {
      red[i] = std::round(detail::readScalar(r + rgb_at, ScalarType::kUInt16) / 257.0);
      green[i] = std::round(detail::readScalar(r + rgb_at + 2, ScalarType::kUInt16) / 257.0);
      blue[i] = std::round(detail::readScalar(r + rgb_at + 4, ScalarType::kUInt16) / 257.0);
    }
    if (f == 8) nir[i] = detail::readScalar(r + 36, ScalarType::kUInt16);
    std::size_t off = base;
    for (std::size_t k = 0; k < extras.size(); ++k) {
      if (extras[k].type != 0) ev[k][i] = readExtra(r + off, extras[k].type) * extras[k].scale + extras[k].offset;
      off += extras[k].size;
    }
  }
  auto anyNonZero = [](const std::vector<double>& v) {
    return std::any_of(v.begin(), v.end(), [](double x) { return x != 0; });
  };
  PointCloud& c = out.cloud;
  c.setField("classification", std::move(cls), ScalarType::kUInt8);
  if (anyNonZero(intensity)) c.setField("intensity", std::move(intensity), ScalarType::kUInt16);
  if (hasGpsTime(f) && anyNonZero(gps)) c.setField("gps_time", std::move(gps), ScalarType::kFloat64);
  if (hasRgb(f)) {
    c.setField("red", std::move(red), ScalarType::kUInt8);
    c.setField("green", std::move(green), ScalarType::kUInt8);
    c.setField("blue", std::move(blue), ScalarType::kUInt8);
  }
  if (f == 8 && anyNonZero(nir)) c.setField("nir", std::move(nir), ScalarType::kUInt16);
  for (std::size_t k = 0; k < extras.size(); ++k)
    if (extras[k].type != 0) {
      if (c.has(extras[k].name)) bad(path, "extra bytes field '" + extras[k].name + "' is named twice or like a standard field");
      c.setField(extras[k].name, std::move(ev[k]), extraScalarType(extras[k]));
      out.extra_fields.push_back(extras[k].name);
    }
  return out;
}

LasExport lasExport(PointCloud cloud, const RunFrames& frames) {
  const OutputFrame& f = frames.exports;
  LasExport e;
  if (cloud.has("crack_label") && cloud.has("view_count") && !cloud.has("classification"))
    cloud.setField("classification", fusedCloudClasses(cloud), ScalarType::kUInt8);
  if (cloud.has("nx") && cloud.has("ny") && cloud.has("nz") && !f.T_out_world.linear().isIdentity(0)) {
    const Mat3 R = f.T_out_world.linear();
    auto& nx = cloud.fields["nx"];
    auto& ny = cloud.fields["ny"];
    auto& nz = cloud.fields["nz"];
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      const Vec3 n = R * Vec3(nx[i], ny[i], nz[i]);
      nx[i] = n.x(), ny[i] = n.y(), nz[i] = n.z();
    }
  }
  for (const auto& [name, values] : cloud.fields)
    if (name != "red" && name != "green" && name != "blue" && name != "intensity" && name != "classification")
      e.options.extra_fields.push_back(name);
  e.options.extra_descriptions = {{"crack_prob", "fused crack probability, 0-1"},
                                   {"crack_label", "crack label (1 crack, 0 not)"},
                                   {"view_count", "keyframes fused onto the point"},
                                   {"nx", "unit normal x, export frame"},
                                   {"ny", "unit normal y, export frame"},
                                   {"nz", "unit normal z, export frame"}};
  e.options.transform = Eigen::Affine3d(Eigen::Scaling(f.unitsPerMetre()) * f.T_out_world);
  e.options.scale = 1e-4 * f.unitsPerMetre();  // 0.1 mm
  e.options.wkt = localCsWkt(f);
  e.options.vlrs.push_back({"crackscan", 1, "frame and units (JSON)", frameStatementJson(frames, true).dump()});
  e.cloud = std::move(cloud);
  return e;
}

std::vector<double> fusedCloudClasses(const PointCloud& fused) {
  const auto& label = fused.field("crack_label");
  const auto& views = fused.field("view_count");
  std::vector<double> c(fused.size());
  for (std::size_t i = 0; i < c.size(); ++i)
    c[i] = label[i] == 1 ? kLasClassCrack : views[i] > 0 ? kLasClassConcrete : kLasClassOther;
  return c;
}

}  // namespace crackscan::io
