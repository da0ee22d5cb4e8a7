#include "calib/pjlab.h"

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "io/pcd.h"

namespace crackscan::calib {
namespace fs = std::filesystem;
namespace {

nlohmann::json readJson(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open");
  try {
    return nlohmann::json::parse(in);
  } catch (const std::exception& e) {
    throw std::runtime_error(path + ": not valid JSON: " + e.what());
  }
}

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

/// LZF decompression (liblzf format: literal runs ctrl < 32, back references otherwise).
std::vector<char> lzfDecompress(const char* in, std::size_t n_in, std::size_t n_out, const std::string& path) {
  std::vector<char> out(n_out);
  std::size_t ip = 0, op = 0;
  auto bad = [&] { return std::runtime_error(path + ": corrupt binary_compressed data"); };
  while (ip < n_in) {
    const unsigned ctrl = static_cast<unsigned char>(in[ip++]);
    if (ctrl < 32) {
      const std::size_t len = ctrl + 1;
      if (op + len > n_out || ip + len > n_in) throw bad();
      std::memcpy(&out[op], in + ip, len);
      op += len, ip += len;
    } else {
      std::size_t len = ctrl >> 5;
      if (len == 7) {
        if (ip >= n_in) throw bad();
        len += static_cast<unsigned char>(in[ip++]);
      }
      if (ip >= n_in) throw bad();
      const std::size_t back = ((ctrl & 0x1f) << 8) + static_cast<unsigned char>(in[ip++]) + 1;
      len += 2;
      if (back > op || op + len > n_out) throw bad();
      for (std::size_t k = 0; k < len; ++k, ++op) out[op] = out[op - back];  // may overlap
    }
  }
  if (op != n_out) throw bad();
  return out;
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

io::PointCloud readPcdAnyFormat(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open");
  std::vector<std::string> names, types;
  std::vector<int> sizes, counts;
  std::size_t points = 0;
  std::string line, data;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream ls(line);
    std::string key;
    ls >> key;
    if (key == "FIELDS") for (std::string v; ls >> v;) names.push_back(v);
    else if (key == "SIZE") for (int v; ls >> v;) sizes.push_back(v);
    else if (key == "TYPE") for (std::string v; ls >> v;) types.push_back(v);
    else if (key == "COUNT") for (int v; ls >> v;) counts.push_back(v);
    else if (key == "POINTS") ls >> points;
    else if (key == "DATA") {
      ls >> data;
      break;
    }
  }
  if (data != "binary_compressed") return io::readPcd(path);
  if (counts.empty()) counts.assign(names.size(), 1);
  if (sizes.size() != names.size() || types.size() != names.size() || counts.size() != names.size())
    throw std::runtime_error(path + ": FIELDS/SIZE/TYPE/COUNT lengths differ");
  std::uint32_t nc = 0, nu = 0;
  in.read(reinterpret_cast<char*>(&nc), 4);
  in.read(reinterpret_cast<char*>(&nu), 4);
  std::vector<char> comp(nc);
  in.read(comp.data(), nc);
  if (!in) throw std::runtime_error(path + ": truncated binary_compressed data");
  const std::vector<char> raw = lzfDecompress(comp.data(), nc, nu, path);
  // Field-major layout: all values of field 0, then field 1, ...
  std::size_t expect = 0;
  for (std::size_t f = 0; f < names.size(); ++f) expect += static_cast<std::size_t>(sizes[f]) * counts[f] * points;
  if (expect != raw.size()) throw std::runtime_error(path + ": decompressed size does not match POINTS x SIZE");
  io::PointCloud cloud;
  cloud.xyz.assign(points, Eigen::Vector3f::Zero());
  std::size_t off = 0;
  for (std::size_t f = 0; f < names.size(); ++f) {
    const int sz = sizes[f], cnt = counts[f];
    std::vector<double> vals(points);
    for (std::size_t i = 0; i < points; ++i) {
      const char* p = &raw[off + i * sz * cnt];
      double v = 0;
      const char t = types[f][0];
      if (t == 'F' && sz == 4) { float x; std::memcpy(&x, p, 4); v = x; }
      else if (t == 'F' && sz == 8) { double x; std::memcpy(&x, p, 8); v = x; }
      else if (t == 'U' && sz == 1) v = static_cast<unsigned char>(*p);
      else if (t == 'U' && sz == 2) { std::uint16_t x; std::memcpy(&x, p, 2); v = x; }
      else if (t == 'U' && sz == 4) { std::uint32_t x; std::memcpy(&x, p, 4); v = x; }
      else if (t == 'I' && sz == 1) v = static_cast<signed char>(*p);
      else if (t == 'I' && sz == 2) { std::int16_t x; std::memcpy(&x, p, 2); v = x; }
      else if (t == 'I' && sz == 4) { std::int32_t x; std::memcpy(&x, p, 4); v = x; }
      else throw std::runtime_error(path + ": field '" + names[f] + "' has unsupported TYPE/SIZE");
      vals[i] = v;
    }
    off += static_cast<std::size_t>(sz) * cnt * points;
    if (names[f] == "x") for (std::size_t i = 0; i < points; ++i) cloud.xyz[i].x() = static_cast<float>(vals[i]);
    else if (names[f] == "y") for (std::size_t i = 0; i < points; ++i) cloud.xyz[i].y() = static_cast<float>(vals[i]);
    else if (names[f] == "z") for (std::size_t i = 0; i < points; ++i) cloud.xyz[i].z() = static_cast<float>(vals[i]);
    else cloud.setField(names[f], std::move(vals));
  }
  return cloud;
}

}  // namespace crackscan::calib
