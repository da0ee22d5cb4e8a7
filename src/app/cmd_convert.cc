// `crackscan convert`: recordings (bag <-> folder, bag -> bag) and point clouds (pcd, ply, las), src/io.
#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <filesystem>
#include <memory>

#include "app/commands.h"
#include "app/topic_args.h"
#include "core/output_frame.h"
#include "core/progress.h"
#include "io/las.h"
#include "io/pcd.h"
#include "io/ply.h"

namespace crackscan::app {
namespace {

namespace fs = std::filesystem;

std::string ext(const std::string& p) {
  std::string e = fs::path(p).extension().string();
  for (char& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return e;
}
bool isCloudFile(const std::string& p) { return ext(p) == ".pcd" || ext(p) == ".ply" || ext(p) == ".las"; }

/// Clouds: .las through io/las.h (exported in --frame, classes from a fused cloud's labels), else readCloud.
void convertCloud(const std::string& in, const std::string& out, bool ascii, const std::string& frame) {
  if (!frame.empty() && ext(out) != ".las") throw std::invalid_argument("convert: --frame applies to .las output only");
  io::PointCloud c;
  if (ext(in) == ".las") {
    const io::LasCloud las = io::readLas(in);
    // A LAS in another frame than world (crackscan's statement, VLR "crackscan" 1) or without a
    // statement: its coordinates cannot be restated as world, nor moved into a --frame.
    std::string frame_name = "?", units = "file units";
    for (const auto& v : las.vlrs)
      if (v.user_id == "crackscan" && v.record_id == 1) {
        const auto j = nlohmann::json::parse(v.data, nullptr, false);
        if (j.is_object()) frame_name = j.value("name", "?"), units = j.value("units", "?");
      }
    const bool world = frame_name == "world" && units == "m";
    if (ext(out) == ".las" && !world)
      throw std::invalid_argument("convert: " + in + " is in frame '" + frame_name + "' [" + units +
                                  "], not world [m]; convert the run's cloud.ply instead");
    if (!world)
      spdlog::warn("{}: coordinates stay in frame '{}' [{}] (not world); {} has no frame statement", in, frame_name,
                   units, out);
    // PCD/PLY positions are float32: survey-sized coordinates would lose far more than the LAS grid.
    double lost = 0;
    for (const auto& p : las.xyz) lost = std::max(lost, (p - p.cast<float>().cast<double>()).cwiseAbs().maxCoeff());
    if (ext(out) != ".las" && lost > las.header.scale.maxCoeff())
      throw std::invalid_argument(fmt::format("convert: {} -> {}: float32 positions would be off by up to {:g} {} "
                                              "(LAS grid {:g}); keep the LAS, or convert the run's cloud.ply",
                                              in, out, lost, units, las.header.scale.maxCoeff()));
    c = las.cloud;
  } else {
    c = io::readCloud(in);
  }
  if (ext(out) == ".las") {
    RunFrames f;
    if (!frame.empty()) f.exports = loadOutputFrame(frame);
    const io::LasExport e = io::lasExport(c, f);
    const io::LasWriteResult r = io::writeLas(out, e.cloud, e.options);
    if (r.skipped_non_finite) spdlog::warn("{}: {} non-finite points left out", out, r.skipped_non_finite);
  } else if (ext(out) == ".pcd") {
    io::writePcd(out, c, ascii ? io::PcdFormat::kAscii : io::PcdFormat::kBinary);
  } else {
    io::writePly(out, c, ascii ? io::PlyFormat::kAscii : io::PlyFormat::kBinaryLittleEndian);
  }
  spdlog::info("wrote {} ({} points, {} fields)", out, c.size(), c.fields.size());
}

void logReport(const io::ReadReport& r) {
  for (const auto& w : r.warnings) spdlog::warn("{}", w);
  if (r.skipped_scans + r.skipped_imu + r.skipped_images + r.dropped_nan_points > 0)
    spdlog::warn("skipped: {} scans, {} IMU samples, {} images; dropped {} non-finite points",
                 r.skipped_scans, r.skipped_imu, r.skipped_images, r.dropped_nan_points);
}

io::WriteOptions::LidarLayout parseLayout(const std::string& s) {
  if (s == "hesai") return io::WriteOptions::LidarLayout::kHesai;
  if (s == "velodyne") return io::WriteOptions::LidarLayout::kVelodyne;
  if (s == "ouster") return io::WriteOptions::LidarLayout::kOuster;
  throw std::invalid_argument("--lidar-layout '" + s + "': expected hesai, velodyne or ouster");
}

struct ConvertArgs {
  std::string in, out, layout = "hesai", image_format = "jpg", image_encoding, frame;
  bool compress = false, ascii = false;
  int jpeg_quality = 95;
  TopicArgs args;
};

}  // namespace

void addConvertCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "convert",
      "Convert recordings (bag -> folder, folder -> bag, bag -> bag) or point clouds (pcd, ply, las)");
  auto a = std::make_shared<ConvertArgs>();
  cmd->add_option("--in", a->in, "input: .bag, extractor folder, .pcd, .ply or .las")->required();
  cmd->add_option("--out", a->out, "output: .bag, folder (no extension), .pcd, .ply or .las")->required();
  addTopicOptions(cmd, &a->args);
  cmd->add_option("--lidar-layout", a->layout, "PointCloud2/PCD point layout written: hesai, velodyne, ouster")
      ->capture_default_str();
  cmd->add_option("--image-format", a->image_format, "jpg or png, for folders and --compress")->capture_default_str();
  cmd->add_option("--image-encoding", a->image_encoding, "raw Image encoding in bags (default from the pixel type: "
                                                      "mono8, bgr8, mono16, bgr16; or rgb8, rgb16, 16UC1)");
  cmd->add_flag("--compress", a->compress, "write sensor_msgs/CompressedImage on <image-topic>/compressed");
  cmd->add_option("--jpeg-quality", a->jpeg_quality, "0-100")->capture_default_str()->check(CLI::Range(0, 100));
  cmd->add_flag("--ascii", a->ascii, "point clouds: write ascii PCD/PLY instead of binary");
  cmd->add_option("--frame", a->frame, ".las output: frame YAML of the coordinates (docs/frames.md)")
      ->check(CLI::ExistingFile);
  cmd->footer("Examples:\n  crackscan convert --in run.bag --out extracted\n"
              "  crackscan convert --in extracted --out run.bag --compress\n"
              "  crackscan convert --in map.pcd --out map.ply\n  crackscan convert --in cloud.ply --out cloud.las");
  cmd->callback([a] {
    if (isCloudFile(a->in) || isCloudFile(a->out)) {
      if (!isCloudFile(a->in) || !isCloudFile(a->out))
        throw std::invalid_argument("convert: point clouds convert only to .pcd, .ply or .las (got " + a->in + " -> " +
                                    a->out + ")");
      return convertCloud(a->in, a->out, a->ascii, a->frame);
    }
    io::WriteOptions wo;
    wo.topics = a->args.topics;
    wo.lidar_layout = parseLayout(a->layout);
    wo.image_format = a->image_format;
    wo.image_encoding = a->image_encoding;
    wo.compress_images = a->compress;
    wo.jpeg_quality = a->jpeg_quality;
    const bool to_bag = ext(a->out) == ".bag";
    if (!to_bag && !ext(a->out).empty())
      throw std::invalid_argument("convert: output '" + a->out + "' must be a .bag or a folder name without extension");
    auto writer = to_bag ? io::openBagWriter(a->out, wo) : io::openFolderWriter(a->out, wo);
    io::RecordingHandlers h;  // streams: one scan/image in memory at a time
    std::size_t n = 0;
    ProgressBar bar("convert");
    auto tick = [&] {
      if (++n % 100 == 0) bar.update(n, 0);
    };
    h.on_scan = [&](const LidarScan& s) { writer->write(s), tick(); };
    h.on_imu = [&](const ImuSample& s) { writer->write(s), tick(); };
    h.on_image = [&](const ImageFrame& f) { writer->write(f), tick(); };
    const io::ReadReport r = io::streamRecording(a->in, h, readOptions(a->args));
    writer->close();
    bar.finish();
    logReport(r);
    spdlog::info("wrote {}: {} scans, {} IMU samples, {} images", a->out, r.scans, r.imu_samples, r.images);
  });
}

}  // namespace crackscan::app
