#include "core/calibration.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

namespace crackscan {
namespace {

std::string tmpPath(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("crackscan_core_" + name)).string();
}

TEST(Calibration, SaveLoadRoundTrip) {
  Calibration c = referenceRigCalibration();
  c.camera_time_offset = -0.0123;
  const auto path = tmpPath("calib.yaml");
  saveCalibration(c, path);
  const Calibration d = loadCalibration(path);
  EXPECT_EQ(d.camera.width, 4096);
  EXPECT_DOUBLE_EQ(d.camera.fx, c.camera.fx);
  EXPECT_NEAR(d.camera.dist[1], 0.0663474, 1e-12);
  EXPECT_TRUE(d.T_lidar_camera.isApprox(c.T_lidar_camera, 1e-9));
  EXPECT_TRUE(d.T_imu_lidar.isApprox(c.T_imu_lidar, 1e-9));
  EXPECT_NEAR(d.camera_time_offset, -0.0123, 1e-12);
}

TEST(Calibration, ReferenceRigCameraLooksAlongLidarMinusY) {
  // The camera's optical axis (z) in the LiDAR frame is the third column of R_lidar_camera.
  const Calibration c = referenceRigCalibration();
  const Vec3 z = c.T_lidar_camera.linear().col(2);
  EXPECT_NEAR(z.y(), -1.0, 1e-3);
}

TEST(Calibration, MissingFieldIsNamed) {
  const auto path = tmpPath("bad.yaml");
  std::ofstream(path) << "camera:\n  resolution: [640, 480]\n  intrinsics: [500, 500, 320, 240]\n";
  try {
    loadCalibration(path);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("T_lidar_camera"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos);
  }
  EXPECT_THROW(loadCalibration(tmpPath("does_not_exist.yaml")), std::runtime_error);
}

TEST(Calibration, NonOrthonormalRotationRejected) {
  const auto path = tmpPath("badrot.yaml");
  std::ofstream(path) << "camera:\n  resolution: [640, 480]\n  intrinsics: [500, 500, 320, 240]\n"
                         "T_lidar_camera: [[2,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]\n"
                         "T_imu_lidar: [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]\n";
  EXPECT_THROW(loadCalibration(path), std::runtime_error);
}

TEST(Calibration, KalibrCamchain) {
  const auto path = tmpPath("camchain-imucam.yaml");
  std::ofstream(path) << "cam0:\n  camera_model: pinhole\n  intrinsics: [1000.0, 1001.0, 640.0, 480.0]\n"
                         "  distortion_model: radtan\n  distortion_coeffs: [-0.1, 0.01, 0.001, -0.002]\n"
                         "  resolution: [1280, 960]\n  timeshift_cam_imu: 0.0042\n"
                         "  T_cam_imu:\n  - [0.0, -1.0, 0.0, 0.01]\n  - [0.0, 0.0, -1.0, 0.02]\n"
                         "  - [1.0, 0.0, 0.0, 0.03]\n  - [0.0, 0.0, 0.0, 1.0]\n";
  Calibration base;
  base.T_imu_lidar = makePose(Quat::Identity(), Vec3(0.1, 0, 0));
  const Calibration c = loadKalibrCamchain(path, base);
  EXPECT_EQ(c.camera.width, 1280);
  EXPECT_NEAR(c.camera.dist[3], -0.002, 1e-12);
  EXPECT_NEAR(c.camera_time_offset, 0.0042, 1e-12);
  // T_imu_camera recomposed from the result equals inverse(T_cam_imu).
  Eigen::Matrix4d T_cam_imu;
  T_cam_imu << 0, -1, 0, 0.01, 0, 0, -1, 0.02, 1, 0, 0, 0.03, 0, 0, 0, 1;
  EXPECT_TRUE(c.T_imu_camera().matrix().isApprox(T_cam_imu.inverse(), 1e-9));
  // loadCalibration recognises the Kalibr layout too.
  EXPECT_EQ(loadCalibration(path).camera.height, 960);
}

}  // namespace
}  // namespace crackscan
