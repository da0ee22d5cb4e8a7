#pragma once
// Flags of `crackscan calib lidar-camera` (cmd_calib_lidar_camera.cc): inputs, map frames, the NID
// optimiser (src/calib) and the report.
#include <CLI/CLI.hpp>

#include <string>

#include "calib/lidar_camera.h"
#include "calib/lidar_map.h"
#include "calib/report_io.h"

namespace crackscan::app {

struct LidarCameraArgs {
  calib::LidarCameraInputs in;
  std::string out, report, trajectory_frame = "imu", tum_order = "xyzw", truth, occlusion = "reference-and-every-pose";
  int trials = 0, overlay_width = 1280, overlay_frames = 3, max_points = 60000;
  double trial_deg = 1.0, trial_m = 0.05, image_scale = 1.0;
  bool json = false, no_landscape = false;
  calib::MapFrameOptions map;
  calib::LidarCameraOptions o;  // blur sigmas at full resolution, scaled with image_scale
};

/// Registers every flag of the command on `lc` into `a` (in the order --help lists them).
void addLidarCameraOptions(CLI::App* lc, LidarCameraArgs* a);

}  // namespace crackscan::app
