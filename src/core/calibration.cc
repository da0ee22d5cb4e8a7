#include "core/calibration.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <stdexcept>

#include "core/atomic_file.h"

namespace crackscan {
namespace {

[[noreturn]] void fail(const std::string& path, const std::string& what) {
  throw std::runtime_error(path + ": " + what);
}

/// The document's top level must be a mapping (operator[] on a scalar or sequence throws).
void requireMap(const YAML::Node& root, const std::string& path, const std::string& what) {
  if (!root.IsMap()) fail(path, what + " must be a YAML mapping of fields, not " +
                                    (root.IsNull() ? "an empty document" : root.IsScalar() ? "a scalar" : "a sequence"));
}

void requireFinite(const std::vector<double>& v, const std::string& path, const std::string& field) {
  for (double x : v)
    if (!std::isfinite(x)) fail(path, "field '" + field + "' has a non-finite value");
}

YAML::Node need(const YAML::Node& n, const std::string& key, const std::string& path,
                const std::string& where) {
  if (!n[key]) fail(path, "missing field '" + where + key + "'");
  return n[key];
}

Pose poseFromYaml(const YAML::Node& node, const std::string& path, const std::string& field) {
  // Either a 4x4 row-major matrix (list of 4 lists or 16 numbers) or {rotation: 3x3, translation}.
  Eigen::Matrix4d M = Eigen::Matrix4d::Identity();
  try {
    if (node.IsSequence()) {
      std::vector<double> v;
      for (const auto& row : node) {
        if (row.IsSequence())
          for (const auto& x : row) v.push_back(x.as<double>());
        else
          v.push_back(row.as<double>());
      }
      if (v.size() != 16) fail(path, "field '" + field + "' needs 16 numbers, got " + std::to_string(v.size()));
      for (int i = 0; i < 16; ++i) M(i / 4, i % 4) = v[i];
    } else if (node["rotation"] && node["translation"]) {
      std::vector<double> r;
      for (const auto& row : node["rotation"]) {
        if (row.IsSequence())
          for (const auto& x : row) r.push_back(x.as<double>());
        else
          r.push_back(row.as<double>());
      }
      auto t = node["translation"].as<std::vector<double>>();
      if (r.size() != 9 || t.size() != 3) fail(path, "field '" + field + "' needs a 3x3 rotation and 3 translation values");
      requireFinite(t, path, field + ".translation");
      for (int i = 0; i < 9; ++i) M(i / 3, i % 3) = r[i];
      for (int i = 0; i < 3; ++i) M(i, 3) = t[i];
    } else {
      fail(path, "field '" + field + "' must be a 4x4 matrix or {rotation, translation}");
    }
  } catch (const YAML::Exception& e) {
    fail(path, "field '" + field + "': " + e.what());
  }
  if (!M.allFinite()) fail(path, "field '" + field + "' has a non-finite value");
  if ((M.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > 1e-6)
    fail(path, "field '" + field + "' last row must be [0, 0, 0, 1]");
  Mat3 R = M.block<3, 3>(0, 0);
  if (!R.allFinite() || std::abs(R.determinant() - 1.0) > 1e-3 ||
      (R * R.transpose() - Mat3::Identity()).norm() > 1e-3)
    fail(path, "field '" + field + "' rotation is not orthonormal");
  // Re-orthonormalise so that small rounding in files does not accumulate.
  Eigen::JacobiSVD<Mat3> svd(R, Eigen::ComputeFullU | Eigen::ComputeFullV);
  R = svd.matrixU() * svd.matrixV().transpose();
  return makePose(R, M.block<3, 1>(0, 3));
}

void emitPose(YAML::Emitter& out, const Pose& T) {
  out << YAML::BeginSeq;
  const Eigen::Matrix4d M = T.matrix();
  for (int r = 0; r < 4; ++r) {
    out << YAML::Flow << YAML::BeginSeq;
    for (int c = 0; c < 4; ++c) out << M(r, c);
    out << YAML::EndSeq;
  }
  out << YAML::EndSeq;
}

}  // namespace

void Calibration::check() const { camera.check(); }

Calibration loadCalibration(const std::string& path) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    fail(path, "cannot open calibration file");
  } catch (const YAML::Exception& e) {
    fail(path, std::string("YAML parse error: ") + e.what());
  }
  requireMap(root, path, "calibration");
  if (root["cam0"]) return loadKalibrCamchain(path, referenceRigCalibration());
  Calibration c;
  try {
    const auto cam = need(root, "camera", path, "");
    if (!cam.IsMap()) fail(path, "field 'camera' must be a mapping");
    const auto res = need(cam, "resolution", path, "camera.").as<std::vector<int>>();
    if (res.size() != 2) fail(path, "field 'camera.resolution' needs [width, height]");
    c.camera.width = res[0];
    c.camera.height = res[1];
    const auto k = need(cam, "intrinsics", path, "camera.").as<std::vector<double>>();
    if (k.size() != 4) fail(path, "field 'camera.intrinsics' needs [fx, fy, cx, cy]");
    requireFinite(k, path, "camera.intrinsics");
    c.camera.fx = k[0]; c.camera.fy = k[1]; c.camera.cx = k[2]; c.camera.cy = k[3];
    c.camera.model = distortionModelFromString(
        cam["distortion_model"] ? cam["distortion_model"].as<std::string>() : "radtan");
    if (cam["distortion"]) {
      const auto d = cam["distortion"].as<std::vector<double>>();
      if (d.size() > 5) fail(path, "field 'camera.distortion' has more than 5 coefficients");
      for (std::size_t i = 0; i < d.size(); ++i) c.camera.dist[i] = d[i];
    }
    c.T_lidar_camera = poseFromYaml(need(root, "T_lidar_camera", path, ""), path, "T_lidar_camera");
    c.T_imu_lidar = poseFromYaml(need(root, "T_imu_lidar", path, ""), path, "T_imu_lidar");
    if (root["camera_time_offset"]) c.camera_time_offset = root["camera_time_offset"].as<double>();
    requireFinite({c.camera_time_offset}, path, "camera_time_offset");
    if (root["imu_acc_in_g"]) c.imu_acc_in_g = root["imu_acc_in_g"].as<bool>();
  } catch (const YAML::Exception& e) {
    fail(path, std::string("bad value: ") + e.what());
  } catch (const std::invalid_argument& e) {
    fail(path, e.what());
  }
  try {
    c.check();
  } catch (const std::invalid_argument& e) {
    fail(path, e.what());
  }
  return c;
}

void saveCalibration(const Calibration& c, const std::string& path) {
  YAML::Emitter out;
  out.SetDoublePrecision(12);
  out << YAML::Comment("crackscan calibration (docs/calibration.md). T_a_b maps points from b into a.");
  out << YAML::BeginMap;
  out << YAML::Key << "camera" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "resolution" << YAML::Value << YAML::Flow
      << std::vector<int>{c.camera.width, c.camera.height};
  out << YAML::Key << "intrinsics" << YAML::Value << YAML::Flow
      << std::vector<double>{c.camera.fx, c.camera.fy, c.camera.cx, c.camera.cy};
  out << YAML::Key << "distortion_model" << YAML::Value << toString(c.camera.model);
  out << YAML::Key << "distortion" << YAML::Value << YAML::Flow
      << std::vector<double>(c.camera.dist.begin(), c.camera.dist.end());
  out << YAML::EndMap;
  out << YAML::Key << "T_lidar_camera" << YAML::Value;
  emitPose(out, c.T_lidar_camera);
  out << YAML::Key << "T_imu_lidar" << YAML::Value;
  emitPose(out, c.T_imu_lidar);
  out << YAML::Key << "camera_time_offset" << YAML::Value << c.camera_time_offset;
  out << YAML::Key << "imu_acc_in_g" << YAML::Value << c.imu_acc_in_g;
  out << YAML::EndMap;
  writeFileAtomically(path, std::string(out.c_str()) + "\n");
}

Calibration loadKalibrCamchain(const std::string& path, const Calibration& base) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    fail(path, std::string("cannot read Kalibr camchain: ") + e.what());
  }
  requireMap(root, path, "Kalibr camchain");
  Calibration c = base;
  try {
    const auto cam = need(root, "cam0", path, "");
    if (!cam.IsMap()) fail(path, "field 'cam0' must be a mapping");
    const auto model = cam["camera_model"] ? cam["camera_model"].as<std::string>() : "pinhole";
    if (model != "pinhole") fail(path, "field 'cam0.camera_model' = '" + model + "' not supported (pinhole only)");
    const auto k = need(cam, "intrinsics", path, "cam0.").as<std::vector<double>>();
    if (k.size() != 4) fail(path, "field 'cam0.intrinsics' needs 4 values");
    requireFinite(k, path, "cam0.intrinsics");
    c.camera.fx = k[0]; c.camera.fy = k[1]; c.camera.cx = k[2]; c.camera.cy = k[3];
    const auto res = need(cam, "resolution", path, "cam0.").as<std::vector<int>>();
    if (res.size() != 2) fail(path, "field 'cam0.resolution' needs 2 values");
    c.camera.width = res[0]; c.camera.height = res[1];
    c.camera.model = distortionModelFromString(
        cam["distortion_model"] ? cam["distortion_model"].as<std::string>() : "radtan");
    c.camera.dist = {0, 0, 0, 0, 0};
    const auto d = need(cam, "distortion_coeffs", path, "cam0.").as<std::vector<double>>();
    // Kalibr radtan is [k1 k2 r1 r2] = k1 k2 p1 p2; equidistant is k1..k4.
    for (std::size_t i = 0; i < d.size() && i < 5; ++i) c.camera.dist[i] = d[i];
    if (cam["T_cam_imu"]) {
      const Pose T_camera_imu = poseFromYaml(cam["T_cam_imu"], path, "cam0.T_cam_imu");
      c.T_lidar_camera = c.T_imu_lidar.inverse() * T_camera_imu.inverse();
    }
    if (cam["timeshift_cam_imu"]) c.camera_time_offset = cam["timeshift_cam_imu"].as<double>();
    requireFinite({c.camera_time_offset}, path, "cam0.timeshift_cam_imu");
  } catch (const YAML::Exception& e) {
    fail(path, std::string("bad value: ") + e.what());
  } catch (const std::invalid_argument& e) {  // distortion model name
    fail(path, e.what());
  }
  try {
    c.check();
  } catch (const std::invalid_argument& e) {
    fail(path, e.what());
  }
  return c;
}

Calibration referenceRigCalibration() {
  Calibration c;
  c.camera.width = 4096;
  c.camera.height = 3000;
  c.camera.fx = 4818.2004;
  c.camera.fy = 4819.1035;
  c.camera.cx = 2032.4179;
  c.camera.cy = 1535.1896;
  c.camera.model = DistortionModel::kRadTan;
  c.camera.dist = {0.0030435, 0.0663474, -0.0002177, -0.0006655, 0.0};
  Mat3 R_lc;
  R_lc << -0.99993085, -0.00561199, -0.0103344, 0.01032389, 0.00189784, -0.99994491, 0.0056313,
      -0.99998245, -0.00183977;
  Mat3 R_il;
  R_il << -0.99993283, 0.00906085, -0.00720715, -0.0092566, -0.99957592, 0.02760647, -0.00695394,
      0.02767132, 0.99959334;
  auto ortho = [](const Mat3& R) {
    Eigen::JacobiSVD<Mat3> svd(R, Eigen::ComputeFullU | Eigen::ComputeFullV);
    return Mat3(svd.matrixU() * svd.matrixV().transpose());
  };
  c.T_lidar_camera = makePose(ortho(R_lc), Vec3(0.071772, -0.049343, -0.067750));
  c.T_imu_lidar = makePose(ortho(R_il), Vec3(-0.064336, 0.047986, 0.100924));
  c.camera_time_offset = 0.0;
  c.imu_acc_in_g = false;
  return c;
}

}  // namespace crackscan
