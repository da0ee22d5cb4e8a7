#include "calib/report_io.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <stdexcept>

#include "calib/pjlab.h"
#include "core/atomic_file.h"
#include "io/pcd.h"
#include "io/tum.h"

namespace crackscan::calib {
namespace fs = std::filesystem;

CalibFrame loadSingleFrame(const std::string& scan, const std::string& image, const std::string& mask) {
  CalibFrame f;
  f.name = fs::path(image).filename().string() + " + " + fs::path(scan).filename().string();
  const io::PointCloud cloud = io::readPcd(scan);
  if (cloud.size() == 0) throw std::runtime_error(scan + ": the scan has no points");
  if (!cloud.has("intensity")) throw std::runtime_error(scan + ": no 'intensity' field (NID needs LiDAR intensity)");
  const auto& in = cloud.field("intensity");
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (!cloud.xyz[i].allFinite()) continue;
    f.points_lidar.push_back(cloud.xyz[i]);
    f.intensity.push_back(static_cast<float>(in[i]));
  }
  f.image = cv::imread(image, cv::IMREAD_UNCHANGED);
  if (f.image.empty()) throw std::runtime_error(image + ": cannot read image");
  if (!mask.empty()) {
    f.mask = cv::imread(mask, cv::IMREAD_GRAYSCALE);
    if (f.mask.empty()) throw std::runtime_error(mask + ": cannot read mask");
    cv::threshold(f.mask, f.mask, 127, 255, cv::THRESH_BINARY);
  }
  return f;
}

LidarCameraFrames loadLidarCameraFrames(const LidarCameraInputs& in, const MapFrameOptions& map) {
  LidarCameraFrames out;
  out.scan = in.scan, out.image = in.image;
  if (!in.pjlab_dir.empty()) {
    const PjlabSample s = loadPjlabDir(in.pjlab_dir);
    out.warnings = s.warnings;
    out.calib = s.calib;
    if (out.scan.empty()) out.scan = s.pcd;
    if (out.image.empty()) out.image = s.image;
  }
  if (!in.calib.empty()) {
    const Calibration c = loadCalibration(in.calib);
    if (in.pjlab_dir.empty()) out.calib = c;
    else out.calib.T_lidar_camera = c.T_lidar_camera;  // the YAML overrides the PJLab guess
  }
  out.map_mode = !in.recording.empty();
  if (out.map_mode) {
    const io::Recording rec = io::readRecording(in.recording);
    const Trajectory traj = io::readTum(in.trajectory, in.tum_wxyz ? io::TumOrder::kWxyz : io::TumOrder::kXyzw);
    out.frames = buildMapFrames(rec, traj, out.calib, map, &out.map_report);
  } else {
    out.frames.push_back(loadSingleFrame(out.scan, out.image, in.mask));
  }
  return out;
}

CameraModel scaleFrames(std::vector<CalibFrame>& frames, const CameraModel& camera, double scale) {
  if (scale == 1.0) return camera;
  const CameraModel cam = camera.scaled(scale);
  for (auto& f : frames) {
    if (f.image.cols != camera.width || f.image.rows != camera.height)
      throw std::runtime_error("frame '" + f.name + "': image is " + std::to_string(f.image.cols) + "x" +
                               std::to_string(f.image.rows) + " but the calibration's camera is " +
                               std::to_string(camera.width) + "x" + std::to_string(camera.height));
    cv::resize(f.image, f.image, cv::Size(cam.width, cam.height), 0, 0, cv::INTER_AREA);
    if (!f.mask.empty()) cv::resize(f.mask, f.mask, cv::Size(cam.width, cam.height), 0, 0, cv::INTER_NEAREST);
  }
  return cam;
}

void writePng(const std::string& path, const cv::Mat& img, int max_width) {
  cv::Mat out = img;
  if (max_width > 0 && img.cols > max_width)
    cv::resize(img, out, cv::Size(max_width, img.rows * max_width / img.cols), 0, 0, cv::INTER_AREA);
  if (!cv::imwrite(path, out)) throw std::runtime_error("cannot write " + path);
}

std::string reportDir(const std::string& out, const std::string& report) {
  return report.empty() ? (fs::path(out).replace_extension("").string() + "_report") : report;
}

nlohmann::json writeLidarCameraReportFiles(const NidCalibrator& calibrator, const Pose& T_guess, const Pose& T_result,
                                           const std::string& dir, int overlay_frames, int overlay_width,
                                           bool landscape) {
  const int nf = std::min<int>(overlay_frames, static_cast<int>(calibrator.frames().size()));
  for (int k = 0; k < nf; ++k) {
    writePng((fs::path(dir) / ("overlay_before_" + std::to_string(k) + ".png")).string(), calibrator.overlay(k, T_guess),
             overlay_width);
    writePng((fs::path(dir) / ("overlay_after_" + std::to_string(k) + ".png")).string(),
             calibrator.overlay(k, T_result), overlay_width);
  }
  if (!landscape) return nullptr;
  const auto axes = calibrator.landscape(T_result, 2.0, 0.05, 21);
  writePng((fs::path(dir) / "landscape.png").string(), drawLandscape(axes), 0);
  std::string csv = "axis,offset,nid\n";
  nlohmann::json jl;
  for (const auto& ax : axes) {
    for (std::size_t i = 0; i < ax.offsets.size(); ++i) {
      char line[96];
      std::snprintf(line, sizeof(line), ",%.6g,%.6f\n", ax.offsets[i], ax.nid[i]);
      csv += ax.name + line;
    }
    const auto mn = std::min_element(ax.nid.begin(), ax.nid.end()) - ax.nid.begin();
    jl[ax.name] = {{"offsets", ax.offsets}, {"nid", ax.nid}, {"argmin", ax.offsets[mn]}};
  }
  writeFileAtomically((fs::path(dir) / "landscape.csv").string(), csv);
  return jl;
}

std::vector<std::string> listBoardImages(const std::string& dir) {
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(dir)) {
    std::string ext = e.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
    if (ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".bmp" || ext == ".tif" || ext == ".tiff")
      files.push_back(e.path().string());
  }
  std::sort(files.begin(), files.end());
  if (files.empty()) throw std::runtime_error(dir + ": no images (png/jpg/bmp/tif)");
  return files;
}

BoardDetections detectBoards(const std::vector<std::string>& files, const BoardSpec& board) {
  BoardDetections d;
  for (const auto& f : files) {
    const cv::Mat img = cv::imread(f, cv::IMREAD_GRAYSCALE);
    if (img.empty()) throw std::runtime_error(f + ": cannot read image");
    if (d.size.area() == 0) d.size = img.size();
    if (img.size() != d.size)
      throw std::runtime_error(f + ": image is " + std::to_string(img.cols) + "x" + std::to_string(img.rows) +
                               " but " + files.front() + " is " + std::to_string(d.size.width) + "x" +
                               std::to_string(d.size.height));
    BoardView v;
    v.name = fs::path(f).filename().string();
    if (detectBoard(img, board, v))
      d.views.push_back(v);
    else
      d.missed.push_back(v.name);
  }
  return d;
}

nlohmann::json intrinsicsReportJson(const IntrinsicsResult& r, const std::vector<std::string>& missed) {
  const CameraModel& c = r.camera;
  nlohmann::json j = {{"camera", {{"width", c.width}, {"height", c.height}, {"fx", c.fx}, {"fy", c.fy}, {"cx", c.cx},
                                  {"cy", c.cy}, {"model", toString(c.model)},
                                  {"distortion", std::vector<double>(c.dist.begin(), c.dist.end())}}},
                      {"rms_px", r.rms_px}, {"views_used", r.views_used}, {"views_rejected", r.views_rejected},
                      {"coverage", r.coverage}, {"not_detected", missed}};
  nlohmann::json jv = nlohmann::json::array();
  for (std::size_t i = 0; i < r.view_names.size(); ++i)
    jv.push_back({{"image", r.view_names[i]}, {"rms_px", r.view_rms_px[i]}, {"used", static_cast<bool>(r.view_used[i])}});
  j["views"] = jv;
  return j;
}

}  // namespace crackscan::calib
