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

// Regression inputs found by fuzz/calibration_fuzz and fuzz/kalibr_fuzz (docs/fuzzing.md): each is
// a std::runtime_error naming the file and the field, never a bare YAML or std::invalid_argument.
void expectCalibError(const std::string& name, const std::string& text, const std::string& what, bool kalibr) {
  const auto path = tmpPath(name);
  std::ofstream(path) << text;
  try {
    if (kalibr)
      loadKalibrCamchain(path, referenceRigCalibration());
    else
      loadCalibration(path);
    ADD_FAILURE() << name << ": no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
  }
  std::filesystem::remove(path);
}

TEST(Calibration, DocumentThatIsNotAMappingNamesTheFile) {
  // A scalar document threw yaml-cpp's "operator[] call on a scalar" without the file name.
  expectCalibError("scalar.yaml", "17 0 0\n", "calibration must be a YAML mapping", false);
  expectCalibError("seq.yaml", "- 1\n- 2\n", "calibration must be a YAML mapping", false);
  expectCalibError("empty.yaml", "", "not an empty document", false);
  expectCalibError("kscalar.yaml", "cam0\n", "Kalibr camchain must be a YAML mapping", true);
  expectCalibError("kcam.yaml", "cam0: 3\n", "field 'cam0' must be a mapping", true);
  expectCalibError("camera.yaml", "camera: [1, 2]\n", "field 'camera' must be a mapping", false);
}

TEST(Calibration, KalibrBadValuesNameTheFileAndField) {
  const std::string cam = "cam0:\n  intrinsics: [458.6, 457.3, 367.2, 248.4]\n  resolution: [752, 480]\n"
                          "  distortion_coeffs: [-0.28, 0.07, 0.0002, 0.00002]\n";
  // An unknown model name escaped as a bare std::invalid_argument.
  expectCalibError("kmodel.yaml", cam + "  distortion_model: radta\n", "unknown distortion model 'radta'", true);
  // The camera check (resolution) escaped without the file name too.
  expectCalibError("kres.yaml",
                   "cam0:\n  intrinsics: [458.6, 457.3, 367.2, 248.4]\n  resolution: [0, 480]\n"
                   "  distortion_coeffs: [0, 0, 0, 0]\n",
                   "resolution must be positive", true);
  expectCalibError("knan.yaml",
                   "cam0:\n  intrinsics: [458.6, .nan, 367.2, 248.4]\n  resolution: [752, 480]\n"
                   "  distortion_coeffs: [0, 0, 0, 0]\n",
                   "field 'cam0.intrinsics' has a non-finite value", true);
  expectCalibError("kshift.yaml", cam + "  timeshift_cam_imu: .inf\n",
                   "field 'cam0.timeshift_cam_imu' has a non-finite value", true);
  expectCalibError("kpose.yaml",
                   cam + "  T_cam_imu: [[1, 0, 0, .nan], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]\n",
                   "field 'cam0.T_cam_imu' has a non-finite value", true);
}

TEST(Calibration, PoseLastRowAndNonFiniteValuesRejected) {
  const std::string cam = "camera:\n  resolution: [640, 480]\n  intrinsics: [500, 500, 320, 240]\n";
  const std::string id = "[[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]";
  // A transposed matrix puts the translation in the last row, which used to be ignored.
  expectCalibError("row.yaml", cam + "T_lidar_camera: [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0.1,0,0,1]]\nT_imu_lidar: " + id + "\n",
                   "field 'T_lidar_camera' last row must be [0, 0, 0, 1]", false);
  expectCalibError("t.yaml",
                   cam + "T_lidar_camera: {rotation: [[1,0,0],[0,1,0],[0,0,1]], translation: [0, .inf, 0]}\n"
                         "T_imu_lidar: " + id + "\n",
                   "field 'T_lidar_camera.translation' has a non-finite value", false);
  expectCalibError("k.yaml",
                   "camera:\n  resolution: [640, 480]\n  intrinsics: [500, 500, .nan, 240]\nT_lidar_camera: " + id +
                       "\nT_imu_lidar: " + id + "\n",
                   "field 'camera.intrinsics' has a non-finite value", false);
  expectCalibError("dt.yaml", cam + "T_lidar_camera: " + id + "\nT_imu_lidar: " + id + "\ncamera_time_offset: .nan\n",
                   "field 'camera_time_offset' has a non-finite value", false);
}

}  // namespace
}  // namespace crackscan
