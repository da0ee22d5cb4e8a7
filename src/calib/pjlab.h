#pragma once
// Reader for the PJLab-ADG SensorsCalibration lidar2camera sample folders
// (/work/shared/data/lidar-camera/*): *-intrinsic.json (cam_K, cam_dist, img_dist_w/h),
// *-extrinsic.json ("lidar-to-camera" 4x4), one .pcd and one .png image.
#include <string>
#include <vector>

#include "core/calibration.h"
#include "io/point_cloud.h"

namespace crackscan::calib {

/// Camera from the intrinsic JSON: K and 4 or 5 radtan coefficients (k1 k2 p1 p2 [k3]).
/// Throws std::runtime_error naming the file and the missing/bad field.
CameraModel readPjlabIntrinsics(const std::string& path);
/// The 4x4 "lidar-to-camera" extrinsic. It maps LiDAR points into the camera frame
/// (p_camera = M * p_lidar, checked on the samples: its rotation sends LiDAR +x to camera +z),
/// so it is T_camera_lidar; our Calibration stores its inverse, T_lidar_camera.
Pose readPjlabExtrinsicCameraLidar(const std::string& path);

struct PjlabSample {
  Calibration calib;         ///< camera + T_lidar_camera (T_imu_lidar identity)
  std::string pcd, image, mask;  ///< paths (mask "" when absent)
  std::vector<std::string> warnings;  ///< e.g. image size differing from img_dist_w/h
};

/// Finds the files in `dir`. When the image size differs from the JSON's img_dist_w/h the
/// image's size wins (K kept) and a warning says so. Throws naming the missing file.
PjlabSample loadPjlabDir(const std::string& dir);

}  // namespace crackscan::calib
