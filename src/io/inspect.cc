#include "io/inspect.h"

#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/PointCloud2.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include "io/detail.h"
#include "io/pcd.h"

namespace crackscan::io {

namespace fs = std::filesystem;

namespace {

std::string rosFieldType(std::uint8_t d) {
  static const char* kNames[] = {"?", "int8", "uint8", "int16", "uint16", "int32", "uint32", "float32", "float64"};
  return d <= 8 ? kNames[d] : "?";
}

std::string fixed3(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3f", v);
  return b;
}

void listBag(const std::string& path, const ReadOptions& o, RecordingInfo* info) {
  detail::checkBagStructure(path);  // librosbag trusts record lengths (bag.cc)
  rosbag::Bag bag;
  try {
    bag.open(path, rosbag::bagmode::Read);
    rosbag::View all(bag);
    std::map<std::string, std::string> types;
    for (const auto* c : all.getConnections()) types[c->topic] = c->datatype;
    for (const auto& [topic, type] : types) {
      rosbag::View v(bag, rosbag::TopicQuery(topic));
      StreamInfo s;
      s.name = topic;
      s.type = type;
      s.messages = v.size();
      info->streams.push_back(s);
    }
    if (types.count(o.topics.lidar) && types[o.topics.lidar] == "sensor_msgs/PointCloud2") {
      rosbag::View v(bag, rosbag::TopicQuery(o.topics.lidar));
      for (const auto& mi : v) {
        if (const auto m = mi.instantiate<sensor_msgs::PointCloud2>()) {
          for (const auto& f : m->fields) info->point_fields.push_back(f.name + ":" + rosFieldType(f.datatype));
        }
        break;
      }
    }
  } catch (const rosbag::BagUnindexedException&) {
    // As the reader says it (bag.cc).
    throw std::runtime_error(path + ": bag is truncated or was not closed (no index); repair it with "
                                    "`rosbag reindex` (which keeps the original as <name>.orig.bag)");
  } catch (const rosbag::BagException& e) {
    throw std::runtime_error(path + ": cannot read bag (truncated or not a ROS1 bag?): " + e.what());
  }
}

void listFolder(const std::string& dir, RecordingInfo* info) {
  auto count = [](const std::string& d, std::initializer_list<const char*> exts, std::string* first) {
    std::size_t n = 0;
    std::error_code ec;
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(d, ec)) {
      const std::string ext = detail::extensionOf(e.path().string());
      for (const char* x : exts)
        if (ext == x) {
          ++n;
          if (first) names.push_back(e.path().string());
        }
    }
    if (first && !names.empty()) *first = *std::min_element(names.begin(), names.end());
    return n;
  };
  std::string first_pcd;
  info->streams.push_back({"lidar/", "pcd", count(dir + "/lidar", {"pcd"}, &first_pcd)});
  std::size_t rows = 0;
  {
    std::ifstream f(dir + "/imu.csv");
    std::string line;
    if (std::getline(f, line))
      while (std::getline(f, line)) rows += !line.empty();
  }
  info->streams.push_back({"imu.csv", "csv", rows});
  info->streams.push_back({"images/", "jpg/png", count(dir + "/images", {"jpg", "jpeg", "png"}, nullptr)});
  if (!first_pcd.empty()) {
    try {
      const PointCloud c = readPcd(first_pcd);
      info->point_fields = {"x:float32", "y:float32", "z:float32"};
      for (const auto& [name, v] : c.fields) info->point_fields.push_back(name + ":" + toString(c.typeOf(name)));
    } catch (const std::exception&) {
      // reported by the full read below
    }
  }
}

}  // namespace

RecordingInfo inspectRecording(const std::string& path, const ReadOptions& options) {
  RecordingInfo info;
  info.path = path;
  std::error_code ec;
  info.is_bag = !fs::is_directory(path, ec);
  if (info.is_bag && !fs::exists(path, ec)) throw std::runtime_error(path + ": no such file or directory");
  if (info.is_bag) listBag(path, options, &info);
  else listFolder(path, &info);

  struct Acc {
    std::size_t n = 0;
    TimeNs first = 0, last = 0;
    std::vector<TimeNs> stamps;  ///< for the gap check
    void add(TimeNs t) {
      if (n++ == 0) first = t;
      last = t;
      stamps.push_back(t);
    }
  } scans, imu, images;
  RecordingHandlers h;
  double acc_norm_sum = 0;
  h.on_scan = [&](const LidarScan& s) { scans.add(s.stamp); };
  h.on_imu = [&](const ImuSample& s) {
    imu.add(s.t);
    acc_norm_sum += s.acc.norm();
  };
  h.on_image = [&](const ImageFrame& f) { images.add(f.stamp); };
  info.report = streamRecording(path, h, options);
  auto& warnings = info.report.warnings;
  const auto& tp = options.topics;
  const std::string lidar_name = info.is_bag ? tp.lidar : "lidar/", imu_name = info.is_bag ? tp.imu : "imu.csv";
  // The image stream's name as listed (the topic may have fallen back to ".../compressed").
  std::string image_name = info.is_bag ? tp.image : "images/";
  for (const auto& st : info.streams)
    if (info.is_bag && st.name == tp.image + "/compressed") image_name = st.name;
  // Gaps: a step of more than 1.8 median periods (one dropped frame doubles it; a clock jump, a
  // lost sensor).
  auto gaps = [&](const Acc& a, const std::string& name) {
    if (a.stamps.size() < 3) return;
    std::vector<TimeNs> d;
    for (std::size_t i = 1; i < a.stamps.size(); ++i) d.push_back(a.stamps[i] - a.stamps[i - 1]);
    std::vector<TimeNs> sorted = d;
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    const TimeNs median = sorted[sorted.size() / 2];
    std::size_t n = 0;
    for (std::size_t i = 0; i < d.size(); ++i)
      if (median > 0 && 5 * d[i] > 9 * median && ++n <= 5)
        warnings.push_back(name + ": gap of " + fixed3(toSeconds(d[i])) + " s after " +
                           detail::formatStampSeconds9(a.stamps[i]) + " (median period " + fixed3(toSeconds(median)) +
                           " s)");
    if (n > 5) warnings.push_back("... and " + std::to_string(n - 5) + " more gaps in " + name);
  };
  if (scans.n == 0) warnings.push_back(lidar_name + ": no LiDAR scans");
  if (imu.n == 0) warnings.push_back(imu_name + ": no IMU samples");
  if (options.read_images && images.n == 0) warnings.push_back(image_name + ": no images");
  gaps(scans, lidar_name);
  gaps(imu, imu_name);
  if (options.read_images) gaps(images, image_name);
  // Gravity alone is 9.81 m/s^2: a mean near 1 is an IMU reporting in g.
  if (imu.n >= 10) {
    const double mean = acc_norm_sum / static_cast<double>(imu.n);
    if (mean > 0.5 && mean < 2.0)
      warnings.push_back(imu_name + ": mean |linear_acceleration| is " + fixed3(mean) + " m/s^2 over " +
                         std::to_string(imu.n) + " samples: the IMU reports in g? (--imu-acc-in-g, calibration "
                         "imu_acc_in_g)");
  }

  auto fill = [&](const Acc& a, std::initializer_list<std::string> names) {
    // First name present wins (the image topic falls back to ".../compressed" only when absent).
    for (const auto& n : names)
      for (auto& s : info.streams)
        if (s.name == n) {
          s.delivered = a.n;
          s.first = a.first;
          s.last = a.last;
          s.rate_hz = a.n > 1 && a.last > a.first ? (a.n - 1) / toSeconds(a.last - a.first) : 0.0;
          return;
        }
  };
  const auto& t = options.topics;
  fill(scans, {t.lidar, "lidar/"});
  fill(imu, {t.imu, "imu.csv"});
  if (options.read_images) fill(images, {t.image, t.image + "/compressed", "images/"});
  bool any = false;
  for (const Acc* a : {&scans, &imu, &images}) {
    if (a->n == 0) continue;
    info.start = any ? std::min(info.start, a->first) : a->first;
    info.end = any ? std::max(info.end, a->last) : a->last;
    any = true;
  }
  return info;
}

std::string lasClassName(int code) {
  // ASPRS LAS 1.4 R15 table 17; 64-255 are user definable.
  static const char* const kAsprs[] = {"created, never classified", "unclassified", "ground", "low vegetation",
                                       "medium vegetation", "high vegetation", "building", "low point (noise)",
                                       "reserved", "water", "rail", "road surface", "reserved", "wire guard",
                                       "wire conductor", "transmission tower", "wire connector", "bridge deck",
                                       "high noise"};
  if (code == kLasClassCrack) return "crack (crackscan)";
  if (code == kLasClassConcrete) return "concrete (crackscan)";
  if (code == kLasClassOther) return "unclassified (crackscan: not seen by a keyframe)";
  if (code >= 0 && code <= 18) return kAsprs[code];
  return code >= 64 ? "user definable" : "reserved";
}

LasInfo inspectLas(const std::string& path) {
  LasCloud las = readLas(path);
  LasInfo info;
  info.path = path;
  info.file_bytes = fs::file_size(path);
  info.header = las.header;
  info.wkt = las.wkt;
  info.extra_fields = las.extra_fields;
  const LasHeader& H = las.header;
  for (const auto& v : las.vlrs)
    if (v.user_id == "crackscan" && v.record_id == 1) {
      try {
        info.frame = nlohmann::json::parse(v.data);
      } catch (const nlohmann::json::exception& e) {
        info.warnings.push_back(std::string("VLR 'crackscan' 1 (frame statement) is not valid JSON: ") + e.what());
      }
    }
  info.vlrs = std::move(las.vlrs);
  for (double c : las.cloud.field("classification")) ++info.classes[static_cast<int>(c)];
  if (!las.xyz.empty()) {
    info.has_bounds = true;
    info.min = info.max = las.xyz[0];
    for (const auto& p : las.xyz) info.min = info.min.cwiseMin(p), info.max = info.max.cwiseMax(p);
  }
  info.fields = summarizeCloud(las.cloud).fields;

  // What another reader would stumble on.
  auto& w = info.warnings;
  if (H.version_minor >= 4 && H.point_format >= 6 && !(H.global_encoding & 0x10))
    w.push_back("point format " + std::to_string(H.point_format) + " without the WKT bit of the global encoding");
  if (H.point_format >= 6 && info.wkt.empty()) w.push_back("point format 6-10 without an OGC WKT record (LASF_Projection 2112)");
  if (info.frame.is_null()) w.push_back("no crackscan frame statement (VLR 'crackscan' 1): frame and units unknown");
  // Header bounds are rounded by some writers; more than one scale step off is a stale header.
  if (info.has_bounds)
    for (int a = 0; a < 3; ++a) {
      const double tol = std::abs(H.scale[a]) + 1e-9 * std::max(std::abs(info.min[a]), std::abs(info.max[a]));
      if (std::abs(H.min[a] - info.min[a]) > tol || std::abs(H.max[a] - info.max[a]) > tol) {
        char b[200];
        std::snprintf(b, sizeof(b), "header bounds of %c [%.6f, %.6f] differ from the points' [%.6f, %.6f]", 'X' + a,
                      H.min[a], H.max[a], info.min[a], info.max[a]);
        w.push_back(b);
      }
    }
  return info;
}

nlohmann::json lasInfoJson(const LasInfo& i) {
  const LasHeader& H = i.header;
  auto v3 = [](const Eigen::Vector3d& v) { return nlohmann::json{v.x(), v.y(), v.z()}; };
  nlohmann::json j;
  j["path"] = i.path;
  j["file_bytes"] = i.file_bytes;
  j["version"] = std::to_string(H.version_major) + "." + std::to_string(H.version_minor);
  j["point_format"] = H.point_format;
  j["record_length"] = H.point_record_length;
  j["points"] = H.points;
  j["generating_software"] = H.generating_software;
  j["system_identifier"] = H.system_identifier;
  j["creation"] = {{"day_of_year", H.creation_day}, {"year", H.creation_year}};
  j["scale"] = v3(H.scale);
  j["offset"] = v3(H.offset);
  j["header_bounds"] = {{"min", v3(H.min)}, {"max", v3(H.max)}};
  if (i.has_bounds) j["bounds"] = {{"min", v3(i.min)}, {"max", v3(i.max)}};
  j["frame"] = i.frame;
  j["wkt"] = i.wkt;
  j["vlrs"] = nlohmann::json::array();
  for (const auto& v : i.vlrs)
    j["vlrs"].push_back(
        {{"user_id", v.user_id}, {"record_id", v.record_id}, {"description", v.description}, {"bytes", v.data.size()}});
  j["classes"] = nlohmann::json::array();
  for (const auto& [code, n] : i.classes)
    j["classes"].push_back({{"code", code}, {"name", lasClassName(code)}, {"points", n}});
  j["fields"] = nlohmann::json::array();
  for (const auto& f : i.fields) {
    nlohmann::json jf = {{"name", f.name},
                         {"type", toString(f.type)},
                         {"extra_bytes", std::count(i.extra_fields.begin(), i.extra_fields.end(), f.name) > 0}};
    if (f.has_range) jf["min"] = f.min, jf["max"] = f.max;
    j["fields"].push_back(jf);
  }
  j["warnings"] = i.warnings;
  return j;
}

std::string lasInfoText(const LasInfo& i) {
  const LasHeader& H = i.header;
  std::ostringstream os;
  char b[512];
  const std::size_t extra = H.point_record_length - std::min<std::size_t>(H.point_record_length, [&] {
    switch (H.point_format) {
      case 0: return 20; case 1: return 28; case 2: return 26; case 3: return 34;
      case 6: return 30; case 7: return 36; case 8: return 38; default: return 0;
    }
  }());
  std::snprintf(b, sizeof(b), "%s: LAS %d.%d, point format %d (%u bytes a point, %zu extra), %llu points, %llu bytes\n",
                i.path.c_str(), H.version_major, H.version_minor, H.point_format, unsigned(H.point_record_length), extra,
                static_cast<unsigned long long>(H.points), static_cast<unsigned long long>(i.file_bytes));
  os << b;
  os << "software '" << H.generating_software << "', system '" << H.system_identifier << "', created day "
     << H.creation_day << " of " << H.creation_year << "\n";
  const std::string units = i.frame.is_object() ? i.frame.value("units", std::string("?")) : std::string("file units");
  if (i.frame.is_object()) {
    os << "frame: " << i.frame.value("name", std::string("?")) << " [" << units << "]: "
       << i.frame.value("definition", std::string()) << "\n";
    const auto& t = i.frame["T_frame_world"];
    if (t.is_object() && t.contains("t") && t.contains("q_xyzw"))
      os << "  T_frame_world: t " << t["t"].dump() << " m, q_xyzw " << t["q_xyzw"].dump() << "\n";
    const auto& c = i.frame["T_firstcamera_frame"];
    if (c.is_object() && c.contains("t") && c.contains("q_xyzw"))
      os << "  T_firstcamera_frame: t " << c["t"].dump() << " m, q_xyzw " << c["q_xyzw"].dump() << "\n";
  }
  if (!i.wkt.empty()) os << "WKT: " << i.wkt << "\n";
  std::snprintf(b, sizeof(b), "scale %g %g %g, offset %.4f %.4f %.4f\n", H.scale.x(), H.scale.y(), H.scale.z(),
                H.offset.x(), H.offset.y(), H.offset.z());
  os << b;
  if (i.has_bounds) {
    std::snprintf(b, sizeof(b), "bounds [%.4f %.4f %.4f] .. [%.4f %.4f %.4f] %s\n", i.min.x(), i.min.y(), i.min.z(),
                  i.max.x(), i.max.y(), i.max.z(), units.c_str());
    os << b;
  }
  os << "records:";
  for (const auto& v : i.vlrs) os << " '" << v.user_id << "' " << v.record_id << " (" << v.description << ", " << v.data.size() << " B);";
  os << "\nclasses:\n";
  for (const auto& [code, n] : i.classes) {
    std::snprintf(b, sizeof(b), "  %3d %-48s %12llu  %6.2f %%\n", code, lasClassName(code).c_str(),
                  static_cast<unsigned long long>(n), H.points ? 100.0 * double(n) / double(H.points) : 0.0);
    os << b;
  }
  os << "fields:\n";
  for (const auto& f : i.fields) {
    const bool eb = std::count(i.extra_fields.begin(), i.extra_fields.end(), f.name) > 0;
    os << "  " << f.name << " : " << toString(f.type);
    if (f.has_range) {
      std::snprintf(b, sizeof(b), "  [%g .. %g]", f.min, f.max);
      os << b;
    }
    if (eb) os << "  (extra bytes)";
    os << "\n";
  }
  for (const auto& w : i.warnings) os << "warning: " << w << "\n";
  return os.str();
}

}  // namespace crackscan::io
