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
  int trials = 0, overlay_width = 1280, overlay_frames = 3;
  int max_points = 0;  ///< per frame; 0: 120 000 shared by the frames, at least 15 000 each
  double trial_deg = 1.0, trial_m = 0.05;
  double image_scale = 0;   ///< 0: from working_width
  int working_width = 820;  ///< [px] images wider than this are scaled down to it first
  bool json = false, no_landscape = false, no_hold = false;
  calib::MapFrameOptions map;
  calib::LidarCameraOptions o;  // blur sigmas in px of the working (scaled) image
};

/// Registers every flag of the command on `lc` into `a` (in the order --help lists them).
void addLidarCameraOptions(CLI::App* lc, LidarCameraArgs* a);

}  // namespace crackscan::app
