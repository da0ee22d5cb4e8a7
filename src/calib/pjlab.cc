#include "calib/pjlab.h"
#include "core/json_file.h"

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include <filesystem>
#include <fstream>
#include <stdexcept>

namespace crackscan::calib {
namespace fs = std::filesystem;
namespace {

nlohmann::json readJson(const std::string& path) { return readJsonFile(path); }

/// The "param" object of the single top-level entry.
const nlohmann::json& param(const nlohmann::json& j, const std::string& path) {
  if (!j.is_object() || j.empty() || !j.begin()->is_object() || !j.begin()->contains("param"))
    throw std::runtime_error(path + ": expected {\"<name>\": {\"param\": {...}}}");
  return (*j.begin())["param"];
}

std::vector<double> matrixData(const nlohmann::json& p, const std::string& field, const std::string& path) {
  if (!p.contains(field) || !p[field].contains("data"))
    throw std::runtime_error(path + ": field '" + field + ".data' missing");
  std::vector<double> v;
  for (const auto& row : p[field]["data"]) {
    if (row.is_array())
      for (const auto& x : row) v.push_back(x.get<double>());
    else
      v.push_back(row.get<double>());
  }
  return v;
}

}  // namespace

CameraModel readPjlabIntrinsics(const std::string& path) {
  const nlohmann::json j = readJson(path);
  const auto& p = param(j, path);
  CameraModel c;
  try {
    c.width = p.at("img_dist_w").get<int>();
    c.height = p.at("img_dist_h").get<int>();
  } catch (const std::exception&) {
    throw std::runtime_error(path + ": field 'img_dist_w'/'img_dist_h' missing");
  }
  const auto K = matrixData(p, "cam_K", path);
  if (K.size() != 9) throw std::runtime_error(path + ": field 'cam_K' must have 9 values, has " + std::to_string(K.size()));
  c.fx = K[0], c.cx = K[2], c.fy = K[4], c.cy = K[5];
  const auto d = matrixData(p, "cam_dist", path);
  if (d.size() < 4 || d.size() > 5)
    throw std::runtime_error(path + ": field 'cam_dist' must have 4 or 5 values, has " + std::to_string(d.size()));
  c.model = DistortionModel::kRadTan;
  for (std::size_t i = 0; i < d.size(); ++i) c.dist[i] = d[i];
  try {
    c.check();
  } catch (const std::exception& e) {
    throw std::runtime_error(path + ": " + e.what());
  }
  return c;
}

Pose readPjlabExtrinsicCameraLidar(const std::string& path) {
  const nlohmann::json j = readJson(path);
  const auto m = matrixData(param(j, path), "sensor_calib", path);
  if (m.size() != 16) throw std::runtime_error(path + ": field 'sensor_calib' must be 4x4, has " + std::to_string(m.size()) + " values");
  Mat3 R;
  Vec3 t;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) R(r, c) = m[r * 4 + c];
    t(r) = m[r * 4 + 3];
  }
  if (std::abs(R.determinant() - 1.0) > 1e-3 || (R.transpose() * R - Mat3::Identity()).norm() > 1e-3)
    throw std::runtime_error(path + ": 'sensor_calib' rotation is not orthonormal");
  // Re-orthonormalise the 6-digit values.
  const Quat q(R);
  return makePose(q.normalized(), t);
}

PjlabSample loadPjlabDir(const std::string& dir) {
  if (!fs::is_directory(dir)) throw std::runtime_error(dir + ": not a directory");
  PjlabSample s;
  std::string intr, extr;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string(), ext = e.path().extension().string();
    if (name.find("intrinsic") != std::string::npos && ext == ".json") intr = e.path().string();
    else if (name.find("extrinsic") != std::string::npos && ext == ".json") extr = e.path().string();
    else if (ext == ".pcd") s.pcd = e.path().string();
    else if (name.rfind("mask", 0) == 0) s.mask = e.path().string();
    else if (ext == ".png" || ext == ".jpg") s.image = e.path().string();
  }
  if (intr.empty()) throw std::runtime_error(dir + ": no *intrinsic*.json");
  if (extr.empty()) throw std::runtime_error(dir + ": no *extrinsic*.json");
  if (s.pcd.empty()) throw std::runtime_error(dir + ": no .pcd scan");
  if (s.image.empty()) throw std::runtime_error(dir + ": no .png/.jpg image");
  s.calib.camera = readPjlabIntrinsics(intr);
  s.calib.T_lidar_camera = readPjlabExtrinsicCameraLidar(extr).inverse();
  const cv::Mat img = cv::imread(s.image, cv::IMREAD_UNCHANGED);
  if (img.empty()) throw std::runtime_error(s.image + ": cannot read image");
  if (img.cols != s.calib.camera.width || img.rows != s.calib.camera.height) {
    s.warnings.push_back(intr + " says " + std::to_string(s.calib.camera.width) + "x" +
                         std::to_string(s.calib.camera.height) + " but " + s.image + " is " +
                         std::to_string(img.cols) + "x" + std::to_string(img.rows) +
                         "; using the image size with the JSON's K");
    s.calib.camera.width = img.cols;
    s.calib.camera.height = img.rows;
  }
  return s;
}

}  // namespace crackscan::calib
