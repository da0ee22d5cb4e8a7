#pragma once
// Crops of a map by where the camera went: what some camera pose along the trajectory sees, or
// what lies near the camera path. T_world_camera = T_world_imu * T_imu_camera.
#include <vector>

#include "core/calibration.h"
#include "core/pose.h"
#include "io/point_cloud.h"

namespace crackscan::cloud {

/// Camera poses along the trajectory, a new one after `min_step_m` [m] or `min_turn_deg` [deg].
std::vector<Pose> cameraPoses(const Trajectory& T_world_imu, const Calibration& calib, double min_step_m = 0.05,
                              double min_turn_deg = 10.0);

/// Camera positions along the trajectory, one every `spacing_m` [m] (the path crop's samples).
std::vector<Vec3> cameraPath(const Trajectory& T_world_imu, const Calibration& calib, double spacing_m = 0.05);

/// The points some camera pose (cameraPoses) sees within `max_depth_m` [m]: a frustum test per
/// 2 cm voxel centre, occlusion ignored (fusion handles it). Order and fields are kept.
io::PointCloud cropToView(const io::PointCloud& cloud, const Trajectory& T_world_imu, const Calibration& calib,
                          double max_depth_m);

}  // namespace crackscan::cloud
