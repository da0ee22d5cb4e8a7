#include "pipeline/stage_context.h"

#include "core/profile.h"
#include "core/json_file.h"

#include <opencv2/imgcodecs.hpp>
#include <spdlog/spdlog.h>

#include <filesystem>
#include <fstream>
#include <stdexcept>

#include "core/atomic_file.h"
#include "io/tum.h"

namespace crackscan::pipeline {
namespace fs = std::filesystem;

std::string StageContext::path(const std::string& rel) const { return (fs::path(outDir()) / rel).string(); }

std::string StageContext::file(const std::string& ref) const { return path(stageFile(ref)); }

std::string StageContext::own(const std::string& name) const { return path(stage.folder + "/" + name); }

Trajectory StageContext::trajectory() const { return io::readTum(file("odometry/trajectory_imu.tum")); }

RunFrames StageContext::frames() const {
  RunFrames f;
  if (!inputs.frame_file.empty()) f.exports = loadOutputFrame(inputs.frame_file);
  const std::string kf = file("keyframes/keyframes.json");
  if (fs::exists(kf)) f.T_firstcamera_world = firstCameraFromKeyframesJson(kf);
  return f;
}

void StageContext::warn(const std::string& w) const {
  spdlog::warn("{}", w);
  result.warnings.push_back(w);
}

const std::vector<int>& fastPng() {
  static const std::vector<int> p = {cv::IMWRITE_PNG_COMPRESSION, 1};
  return p;
}

const std::vector<int>& rawTiff() {
  static const std::vector<int> p = {cv::IMWRITE_TIFF_COMPRESSION, 1};  // 1 = none (libtiff COMPRESSION_NONE)
  return p;
}

cv::Mat readImageOrThrow(const std::string& p, int flags) {
  ScopedStep step("io/read image");
  cv::Mat m = cv::imread(p, flags);
  if (m.empty()) throw std::runtime_error(p + ": cannot read image");
  return m;
}

void writeImage(const std::string& p, const cv::Mat& image, const std::vector<int>& params) {
  ScopedStep step("io/write image");
  std::vector<std::uint8_t> buf;
  const std::string ext = fs::path(p).extension().string();
  if (!cv::imencode(ext, image, buf, params)) throw std::runtime_error(p + ": cannot encode image as " + ext);
  writeFileAtomically(p, std::string(buf.begin(), buf.end()));
}

nlohmann::json readJson(const std::string& p) { return readJsonFile(p); }

AsyncImageWriter::~AsyncImageWriter() {
  for (auto& f : pending_)
    if (f.valid()) f.wait();
}

void AsyncImageWriter::write(const std::string& path, const cv::Mat& image, const std::vector<int>& params) {
  while (pending_.size() >= max_pending_) {
    std::future<void> f = std::move(pending_.front());
    pending_.pop_front();
    f.get();
  }
  pending_.push_back(std::async(std::launch::async, [path, image, params] { writeImage(path, image, params); }));
}

void AsyncImageWriter::finish() {
  while (!pending_.empty()) {
    std::future<void> f = std::move(pending_.front());
    pending_.pop_front();
    f.get();
  }
}

}  // namespace crackscan::pipeline
