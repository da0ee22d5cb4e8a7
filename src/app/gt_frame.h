#pragma once
// Simulated data: an odometry's world is its first IMU frame; the simulator's ground truth lives in
// the scene frame. T_gt_est = T_gt(t0) * T_est(t0)^-1 at the estimate's first pose time t0
// (the "raw" frame relation of the ATE, no fitting).
#include <filesystem>
#include <stdexcept>
#include <string>

#include "core/pose.h"
#include "io/tum.h"

namespace crackscan::app {

inline Pose gtFromEstFrame(const std::string& est_tum, const std::string& gt_dir) {
  const Trajectory est = io::readTum(est_tum);
  const std::string gt_path = (std::filesystem::path(gt_dir) / "gt_body.tum").string();
  const Trajectory truth = io::readTum(gt_path);
  if (est.empty()) throw std::runtime_error(est_tum + ": empty trajectory");
  const auto& first = est.poses().front();
  const auto T = truth.tryAt(first.t);
  if (!T) throw std::runtime_error(est_tum + ": first pose lies outside " + gt_path);
  return *T * first.T.inverse();
}

}  // namespace crackscan::app
