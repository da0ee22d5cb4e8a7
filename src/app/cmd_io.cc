// `crackscan inspect` and `crackscan convert`: thin front-ends over the io library.
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <cmath>
#include <filesystem>
#include <iostream>
#include <limits>

#include "app/commands.h"
#include "core/progress.h"
#include "io/inspect.h"
#include "io/pcd.h"
#include "io/ply.h"
#include "io/recording.h"

namespace crackscan::app {

namespace {

namespace fs = std::filesystem;

struct TopicArgs {
  io::RecordingTopics topics;
  bool imu_acc_in_g = false;
  bool no_images = false;
};

void addTopicOptions(CLI::App* cmd, TopicArgs* a) {
  cmd->add_option("--lidar-topic", a->topics.lidar, "sensor_msgs/PointCloud2 topic")->capture_default_str();
  cmd->add_option("--imu-topic", a->topics.imu, "sensor_msgs/Imu topic")->capture_default_str();
  cmd->add_option("--image-topic", a->topics.image,
                  "sensor_msgs/Image or CompressedImage topic (falls back to <topic>/compressed)")
      ->capture_default_str();
  cmd->add_flag("--imu-acc-in-g", a->imu_acc_in_g, "the IMU reports acceleration in g (x 9.80665)");
  cmd->add_flag("--no-images", a->no_images, "do not read images");
}

io::ReadOptions readOptions(const TopicArgs& a) {
  io::ReadOptions o;
  o.topics = a.topics;
  o.imu_acc_in_g = a.imu_acc_in_g;
  o.read_images = !a.no_images;
  return o;
}

std::string ext(const std::string& p) {
  std::string e = fs::path(p).extension().string();
  for (char& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return e;
}
bool isCloudFile(const std::string& p) { return ext(p) == ".pcd" || ext(p) == ".ply"; }

void logReport(const io::ReadReport& r) {
  for (const auto& w : r.warnings) spdlog::warn("{}", w);
  if (r.skipped_scans + r.skipped_imu + r.skipped_images + r.dropped_nan_points > 0)
    spdlog::warn("skipped: {} scans, {} IMU samples, {} images; dropped {} non-finite points",
                 r.skipped_scans, r.skipped_imu, r.skipped_images, r.dropped_nan_points);
}

nlohmann::json reportJson(const io::ReadReport& r) {
  return {{"scans", r.scans},
          {"imu_samples", r.imu_samples},
          {"images", r.images},
          {"skipped_scans", r.skipped_scans},
          {"skipped_imu", r.skipped_imu},
          {"skipped_images", r.skipped_images},
          {"dropped_nan_points", r.dropped_nan_points},
          {"warnings", r.warnings}};
}

void inspectRecordingCmd(const std::string& path, const TopicArgs& args, bool json) {
  const io::RecordingInfo info = io::inspectRecording(path, readOptions(args));
  nlohmann::json j;
  j["path"] = info.path;
  j["kind"] = info.is_bag ? "bag" : "folder";
  // Stamps as integer ns too: a double in seconds cannot hold an epoch stamp to the ns.
  j["start_ns"] = info.start;
  j["end_ns"] = info.end;
  j["start_s"] = toSeconds(info.start);
  j["end_s"] = toSeconds(info.end);
  j["duration_s"] = toSeconds(info.end - info.start);
  j["streams"] = nlohmann::json::array();
  for (const auto& s : info.streams)
    j["streams"].push_back({{"name", s.name},
                            {"type", s.type},
                            {"messages", s.messages},
                            {"read", s.delivered},
                            {"first_ns", s.first},
                            {"last_ns", s.last},
                            {"first_s", toSeconds(s.first)},
                            {"last_s", toSeconds(s.last)},
                            {"rate_hz", s.rate_hz}});
  j["point_fields"] = info.point_fields;
  j["report"] = reportJson(info.report);
  if (json) {
    std::cout << j.dump(2) << "\n";
    return;
  }
  std::cout << info.path << " (" << (info.is_bag ? "ROS1 bag" : "extractor folder") << ")\n";
  std::cout << fmt::format("time range {:.6f} .. {:.6f} s ({:.3f} s)\n", toSeconds(info.start),
                           toSeconds(info.end), toSeconds(info.end - info.start));
  std::cout << fmt::format("{:<40} {:<28} {:>9} {:>9} {:>9}\n", "topic", "type", "messages", "read", "rate Hz");
  for (const auto& s : info.streams)
    std::cout << fmt::format("{:<40} {:<28} {:>9} {:>9} {:>9.2f}\n", s.name, s.type, s.messages,
                             s.delivered, s.rate_hz);
  std::cout << "point fields:";
  for (const auto& f : info.point_fields) std::cout << " " << f;
  std::cout << "\n";
  const auto& r = info.report;
  std::cout << fmt::format("skipped: {} scans, {} IMU samples, {} images; dropped {} non-finite points\n",
                           r.skipped_scans, r.skipped_imu, r.skipped_images, r.dropped_nan_points);
  for (const auto& w : r.warnings) std::cout << "warning: " << w << "\n";
}

void inspectCloudCmd(const std::string& path, bool json) {
  const io::PointCloud c = io::readCloud(path);
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(std::numeric_limits<float>::infinity());
  Eigen::Vector3f hi = -lo;
  std::size_t non_finite = 0;
  for (const auto& p : c.xyz) {
    if (!p.allFinite()) {
      ++non_finite;
      continue;
    }
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const bool any = c.size() > non_finite;
  nlohmann::json j;
  j["path"] = path;
  j["points"] = c.size();
  j["non_finite_points"] = non_finite;
  j["fields"] = nlohmann::json::array({{{"name", "x"}, {"type", "float32"}},
                                       {{"name", "y"}, {"type", "float32"}},
                                       {{"name", "z"}, {"type", "float32"}}});
  for (const auto& [name, v] : c.fields) {
    double mn = std::numeric_limits<double>::infinity(), mx = -mn;
    for (double x : v)
      if (std::isfinite(x)) mn = std::min(mn, x), mx = std::max(mx, x);
    nlohmann::json f = {{"name", name}, {"type", io::toString(c.typeOf(name))}};
    if (mn <= mx) f["min"] = mn, f["max"] = mx;
    j["fields"].push_back(f);
  }
  if (any) j["bounds"] = {{"min", {lo.x(), lo.y(), lo.z()}}, {"max", {hi.x(), hi.y(), hi.z()}}};
  if (json) {
    std::cout << j.dump(2) << "\n";
    return;
  }
  std::cout << path << ": " << c.size() << " points (" << non_finite << " non-finite)\n";
  if (any)
    std::cout << fmt::format("bounds [{:.3f} {:.3f} {:.3f}] .. [{:.3f} {:.3f} {:.3f}] m\n", lo.x(), lo.y(),
                             lo.z(), hi.x(), hi.y(), hi.z());
  for (const auto& f : j["fields"]) {
    std::cout << "  " << f["name"].get<std::string>() << " : " << f["type"].get<std::string>();
    if (f.contains("min")) std::cout << fmt::format("  [{:g} .. {:g}]", f["min"].get<double>(), f["max"].get<double>());
    std::cout << "\n";
  }
}

io::WriteOptions::LidarLayout parseLayout(const std::string& s) {
  if (s == "hesai") return io::WriteOptions::LidarLayout::kHesai;
  if (s == "velodyne") return io::WriteOptions::LidarLayout::kVelodyne;
  if (s == "ouster") return io::WriteOptions::LidarLayout::kOuster;
  throw std::invalid_argument("--lidar-layout '" + s + "': expected hesai, velodyne or ouster");
}

}  // namespace

void addInspectCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "inspect",
      "Summarise a recording (ROS1 bag or extractor folder: topics, counts, time range, rates, point "
      "fields, skipped items) or a point cloud (.pcd/.ply: points, fields, bounds)");
  static std::string recording, cloud;
  static bool json = false;
  static TopicArgs args;
  auto* rec = cmd->add_option("--recording", recording, "ROS1 .bag file or extractor folder");
  auto* cl = cmd->add_option("--cloud", cloud, ".pcd or .ply file")->check(CLI::ExistingFile);
  rec->excludes(cl);
  cmd->add_flag("--json", json, "machine-readable JSON on stdout");
  addTopicOptions(cmd, &args);
  cmd->footer("Examples:\n  crackscan inspect --recording run.bag\n  crackscan inspect --recording extracted/ --json\n"
              "  crackscan inspect --cloud map.ply");
  cmd->callback([] {
    if (!cloud.empty()) return inspectCloudCmd(cloud, json);
    if (recording.empty()) throw CLI::RequiredError("--recording or --cloud");
    inspectRecordingCmd(recording, args, json);
  });
}

void addConvertCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "convert",
      "Convert recordings (bag -> folder, folder -> bag, bag -> bag) or point clouds (pcd <-> ply)");
  static std::string in, out, layout = "hesai", image_format = "jpg", image_encoding;
  static bool compress = false, ascii = false;
  static int jpeg_quality = 95;
  static TopicArgs args;
  cmd->add_option("--in", in, "input: .bag, extractor folder, .pcd or .ply")->required();
  cmd->add_option("--out", out, "output: .bag, folder (no extension), .pcd or .ply")->required();
  addTopicOptions(cmd, &args);
  cmd->add_option("--lidar-layout", layout, "PointCloud2/PCD point layout written: hesai, velodyne, ouster")
      ->capture_default_str();
  cmd->add_option("--image-format", image_format, "jpg or png, for folders and --compress")->capture_default_str();
  cmd->add_option("--image-encoding", image_encoding, "raw Image encoding in bags (default from the pixel type: "
                                                      "mono8, bgr8, mono16, bgr16; or rgb8, rgb16, 16UC1)");
  cmd->add_flag("--compress", compress, "write sensor_msgs/CompressedImage on <image-topic>/compressed");
  cmd->add_option("--jpeg-quality", jpeg_quality, "0-100")->capture_default_str()->check(CLI::Range(0, 100));
  cmd->add_flag("--ascii", ascii, "point clouds: write ascii PCD/PLY instead of binary");
  cmd->footer("Examples:\n  crackscan convert --in run.bag --out extracted\n"
              "  crackscan convert --in extracted --out run.bag --compress\n"
              "  crackscan convert --in map.pcd --out map.ply");
  cmd->callback([] {
    if (isCloudFile(in) || isCloudFile(out)) {
      if (!isCloudFile(in) || !isCloudFile(out))
        throw std::invalid_argument("convert: point clouds convert only to .pcd or .ply (got " + in + " -> " + out + ")");
      const io::PointCloud c = io::readCloud(in);
      if (ext(out) == ".pcd") io::writePcd(out, c, ascii ? io::PcdFormat::kAscii : io::PcdFormat::kBinary);
      else io::writePly(out, c, ascii ? io::PlyFormat::kAscii : io::PlyFormat::kBinaryLittleEndian);
      spdlog::info("wrote {} ({} points, {} fields)", out, c.size(), c.fields.size());
      return;
    }
    io::WriteOptions wo;
    wo.topics = args.topics;
    wo.lidar_layout = parseLayout(layout);
    wo.image_format = image_format;
    wo.image_encoding = image_encoding;
    wo.compress_images = compress;
    wo.jpeg_quality = jpeg_quality;
    const bool to_bag = ext(out) == ".bag";
    if (!to_bag && !ext(out).empty())
      throw std::invalid_argument("convert: output '" + out + "' must be a .bag or a folder name without extension");
    auto writer = to_bag ? io::openBagWriter(out, wo) : io::openFolderWriter(out, wo);
    io::RecordingHandlers h;  // streams: one scan/image in memory at a time
    std::size_t n = 0;
    ProgressBar bar("convert");
    auto tick = [&] {
      if (++n % 100 == 0) bar.update(n, 0);
    };
    h.on_scan = [&](const LidarScan& s) { writer->write(s), tick(); };
    h.on_imu = [&](const ImuSample& s) { writer->write(s), tick(); };
    h.on_image = [&](const ImageFrame& f) { writer->write(f), tick(); };
    const io::ReadReport r = io::streamRecording(in, h, readOptions(args));
    writer->close();
    bar.finish();
    logReport(r);
    spdlog::info("wrote {}: {} scans, {} IMU samples, {} images", out, r.scans, r.imu_samples, r.images);
  });
}

}  // namespace crackscan::app
