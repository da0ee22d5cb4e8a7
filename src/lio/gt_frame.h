#pragma once
// Simulated data: an odometry's world is its first IMU frame; the simulator's ground truth lives in
// the scene frame. T_gt_est = T_gt(t0) * T_est(t0)^-1 at the estimate's first pose time t0
// (the "raw" frame relation of the ATE, no fitting), or with align = "se3" the Umeyama fit of the
// whole trajectory (the frame of the aligned ATE: a small error in the first pose, e.g. the
// gravity estimate of the static start, no longer tilts the whole cloud).
#include <string>

#include "core/pose.h"

namespace crackscan::lio {

/// T_gt_est between the TUM trajectory `est_tum` and GT_DIR/gt_body.tum (lio::relateFrames).
/// Throws std::invalid_argument for an align other than "first" / "se3", std::runtime_error naming
/// the file for an empty estimate or (align "first") a first pose outside the ground truth.
Pose gtFromEstFrame(const std::string& est_tum, const std::string& gt_dir, const std::string& align = "first");

}  // namespace crackscan::lio
