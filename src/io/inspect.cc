#include "io/inspect.h"

#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/PointCloud2.h>

#include <algorithm>
#include <filesystem>
#include <fstream>

#include "io/detail.h"
#include "io/pcd.h"

namespace crackscan::io {

namespace fs = std::filesystem;

namespace {

std::string rosFieldType(std::uint8_t d) {
  static const char* kNames[] = {"?", "int8", "uint8", "int16", "uint16", "int32", "uint32", "float32", "float64"};
  return d <= 8 ? kNames[d] : "?";
}

void listBag(const std::string& path, const ReadOptions& o, RecordingInfo* info) {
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
    void add(TimeNs t) {
      if (n++ == 0) first = t;
      last = t;
    }
  } scans, imu, images;
  RecordingHandlers h;
  h.on_scan = [&](const LidarScan& s) { scans.add(s.stamp); };
  h.on_imu = [&](const ImuSample& s) { imu.add(s.t); };
  h.on_image = [&](const ImageFrame& f) { images.add(f.stamp); };
  info.report = streamRecording(path, h, options);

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

}  // namespace crackscan::io
