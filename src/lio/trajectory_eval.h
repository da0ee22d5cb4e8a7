#pragma once
// Trajectory evaluation: absolute trajectory error (with and without SE(3) Umeyama alignment)
// and relative pose error per metre travelled.
#include <string>
#include <vector>

#include "core/pose.h"

namespace crackscan::lio {

struct TrajectoryEvalOptions {
  bool align_se3 = true;   ///< the "primary" ATE uses the SE(3)-aligned estimate
  double rpe_delta_m = 1.0;  ///< [m] path length over which relative errors are taken
};

struct AteStats {
  std::size_t n = 0;
  double rmse_m = 0, mean_m = 0, median_m = 0, max_m = 0;  ///< [m] translation error
  double rot_rmse_deg = 0;  ///< [deg] rotation error
};

struct RpeStats {
  std::size_t pairs = 0;
  double delta_m = 0;          ///< [m] requested path length
  double trans_rmse_m = 0;     ///< [m] of the relative translation errors
  double trans_percent = 0;    ///< [%] mean of error / travelled length
  double rot_deg_per_m = 0;    ///< [deg/m] mean of rotation error / travelled length
};

struct TrajectoryEvalResult {
  std::size_t matched = 0;     ///< estimate poses with a ground-truth pose at their time
  std::size_t unmatched = 0;   ///< estimate poses outside the ground truth's time range
  double gt_length_m = 0;      ///< [m] ground-truth path length over the matched poses
  AteStats ate_aligned;        ///< after T_gt_est alignment
  AteStats ate_raw;            ///< frames taken as equal
  Pose T_gt_est = Pose::Identity();  ///< alignment: p_gt ~ T_gt_est * p_est
  RpeStats rpe;
};

/// Rigid transform T (no scale) minimising sum |dst_i - T src_i|^2 (Umeyama 1991, c = 1).
/// Fewer than 3 pairs: translation only. Throws std::invalid_argument for size mismatch.
Pose umeyamaSE3(const std::vector<Vec3>& src, const std::vector<Vec3>& dst);

/// Associates each estimate pose with the ground truth interpolated at its stamp.
/// Throws std::invalid_argument when fewer than 2 poses can be associated.
TrajectoryEvalResult evaluateTrajectory(const Trajectory& est, const Trajectory& gt,
                                        const TrajectoryEvalOptions& options = {});

/// T_gt_est relating an estimate's world (an odometry's first IMU frame) to the ground truth's:
/// align "first": T_gt(t0) T_est(t0)^-1 at the estimate's first pose (no fit); "se3": the Umeyama
/// fit of evaluateTrajectory (the aligned ATE's frame). Throws std::invalid_argument for another
/// mode, an empty estimate or a first pose outside `gt` ("first"), and as evaluateTrajectory ("se3").
Pose relateFrames(const Trajectory& est, const Trajectory& gt, const std::string& align);

}  // namespace crackscan::lio
