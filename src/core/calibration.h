#pragma once
// Rig calibration: camera intrinsics, extrinsics and the camera time offset.
// File format: docs/calibration.md (YAML). Kalibr camchain-imucam.yaml is read too.
#include <string>

#include "core/camera.h"

namespace crackscan {

struct Calibration {
  CameraModel camera;
  /// Camera pose in the LiDAR frame: p_lidar = T_lidar_camera * p_camera.
  Pose T_lidar_camera = Pose::Identity();
  /// LiDAR pose in the IMU frame: p_imu = T_imu_lidar * p_lidar.
  Pose T_imu_lidar = Pose::Identity();
  /// [s] camera-to-IMU time offset, Kalibr's sense: t_imu = t_camera + camera_time_offset.
  double camera_time_offset = 0.0;
  /// Whether the IMU's accelerometer reports in g (converted to m/s^2 on reading).
  bool imu_acc_in_g = false;

  Pose T_imu_camera() const { return T_imu_lidar * T_lidar_camera; }
  void check() const;
};

/// Reads crackscan's calibration YAML; throws std::runtime_error naming the file and field.
Calibration loadCalibration(const std::string& path);
/// Writes it atomically (temporary file + rename).
void saveCalibration(const Calibration& calib, const std::string& path);
/// Reads Kalibr's camchain-imucam.yaml (cam0: intrinsics, distortion_coeffs, T_cam_imu,
/// timeshift_cam_imu, resolution). T_imu_lidar is taken from `base` (Kalibr has no LiDAR);
/// T_lidar_camera is derived as inverse(T_imu_lidar) * T_imu_camera.
Calibration loadKalibrCamchain(const std::string& path, const Calibration& base);
/// The reference rig's values (reference-code-facts.md): HikRobot 4096x3000, Hesai XT32M2X.
Calibration referenceRigCalibration();

}  // namespace crackscan
