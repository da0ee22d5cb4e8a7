#pragma once
// Simulated data: an odometry's world is its first IMU frame; the simulator's ground truth lives in
// the scene frame. T_gt_est = T_gt(t0) * T_est(t0)^-1 at the estimate's first pose time t0
// (the "raw" frame relation of the ATE, no fitting), or with align = "se3" the Umeyama fit of the
// whole trajectory (the frame of the aligned ATE: a small error in the first pose, e.g. the
// gravity estimate of the static start, no longer tilts the whole cloud).
#include <filesystem>
#include <stdexcept>
#include <string>

#include "core/pose.h"
#include "io/tum.h"
#include "lio/trajectory_eval.h"

namespace crackscan::app {

inline Pose gtFromEstFrame(const std::string& est_tum, const std::string& gt_dir, const std::string& align = "first") {
  if (align != "first" && align != "se3")
    throw std::invalid_argument("--align must be first or se3, got '" + align + "'");
  const Trajectory est = io::readTum(est_tum);
  const std::string gt_path = (std::filesystem::path(gt_dir) / "gt_body.tum").string();
  const Trajectory truth = io::readTum(gt_path);
  if (est.empty()) throw std::runtime_error(est_tum + ": empty trajectory");
  if (align == "first" && !truth.contains(est.startTime()))
    throw std::runtime_error(est_tum + ": first pose lies outside " + gt_path);
  return lio::relateFrames(est, truth, align);
}

}  // namespace crackscan::app
