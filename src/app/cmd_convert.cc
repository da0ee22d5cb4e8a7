// `crackscan convert`: recordings (bag <-> folder, bag -> bag) and point clouds (pcd <-> ply), src/io.
#include <spdlog/spdlog.h>

#include <filesystem>
#include <memory>

#include "app/commands.h"
#include "app/topic_args.h"
#include "core/progress.h"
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
bool isCloudFile(const std::string& p) { return ext(p) == ".pcd" || ext(p) == ".ply"; }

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
  std::string in, out, layout = "hesai", image_format = "jpg", image_encoding;
  bool compress = false, ascii = false;
  int jpeg_quality = 95;
  TopicArgs args;
};

}  // namespace

void addConvertCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "convert",
      "Convert recordings (bag -> folder, folder -> bag, bag -> bag) or point clouds (pcd <-> ply)");
  auto a = std::make_shared<ConvertArgs>();
  cmd->add_option("--in", a->in, "input: .bag, extractor folder, .pcd or .ply")->required();
  cmd->add_option("--out", a->out, "output: .bag, folder (no extension), .pcd or .ply")->required();
  addTopicOptions(cmd, &a->args);
  cmd->add_option("--lidar-layout", a->layout, "PointCloud2/PCD point layout written: hesai, velodyne, ouster")
      ->capture_default_str();
  cmd->add_option("--image-format", a->image_format, "jpg or png, for folders and --compress")->capture_default_str();
  cmd->add_option("--image-encoding", a->image_encoding, "raw Image encoding in bags (default from the pixel type: "
                                                      "mono8, bgr8, mono16, bgr16; or rgb8, rgb16, 16UC1)");
  cmd->add_flag("--compress", a->compress, "write sensor_msgs/CompressedImage on <image-topic>/compressed");
  cmd->add_option("--jpeg-quality", a->jpeg_quality, "0-100")->capture_default_str()->check(CLI::Range(0, 100));
  cmd->add_flag("--ascii", a->ascii, "point clouds: write ascii PCD/PLY instead of binary");
  cmd->footer("Examples:\n  crackscan convert --in run.bag --out extracted\n"
              "  crackscan convert --in extracted --out run.bag --compress\n"
              "  crackscan convert --in map.pcd --out map.ply");
  cmd->callback([a] {
    if (isCloudFile(a->in) || isCloudFile(a->out)) {
      if (!isCloudFile(a->in) || !isCloudFile(a->out))
        throw std::invalid_argument("convert: point clouds convert only to .pcd or .ply (got " + a->in + " -> " + a->out + ")");
      const io::PointCloud c = io::readCloud(a->in);
      if (ext(a->out) == ".pcd") io::writePcd(a->out, c, a->ascii ? io::PcdFormat::kAscii : io::PcdFormat::kBinary);
      else io::writePly(a->out, c, a->ascii ? io::PlyFormat::kAscii : io::PlyFormat::kBinaryLittleEndian);
      spdlog::info("wrote {} ({} points, {} fields)", a->out, c.size(), c.fields.size());
      return;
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
