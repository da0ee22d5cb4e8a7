#include "lio/trajectory_eval.h"

#include <gtest/gtest.h>

#include <cmath>

namespace crackscan::lio {
namespace {

Trajectory circle(double radius, int n, double dt_s) {
  std::vector<StampedPose> poses;
  for (int i = 0; i < n; ++i) {
    const double a = 2 * 3.14159265358979 * i / n;
    const Vec3 p(radius * std::cos(a), radius * std::sin(a), 0.1 * std::sin(3 * a));
    poses.push_back({fromSeconds(100.0 + i * dt_s), makePose(Mat3(Eigen::AngleAxisd(a, Vec3::UnitZ())), p)});
  }
  return Trajectory(std::move(poses));
}

Trajectory transformed(const Trajectory& t, const Pose& T) {
  std::vector<StampedPose> out;
  for (const auto& p : t.poses()) out.push_back({p.t, T * p.T});
  return Trajectory(std::move(out));
}

TEST(Umeyama, RecoversRigidTransform) {
  const Pose T = makePose(Mat3(Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized())), Vec3(1, -2, 0.5));
  std::vector<Vec3> src = {{0, 0, 0}, {1, 0, 0}, {0, 2, 0}, {0, 0, 3}, {1, 1, 1}};
  std::vector<Vec3> dst;
  for (const auto& p : src) dst.push_back(T * p);
  EXPECT_TRUE(umeyamaSE3(src, dst).isApprox(T, 1e-9));
  EXPECT_THROW(umeyamaSE3(src, {}), std::invalid_argument);
}

TEST(TrajectoryEval, RigidlyMovedCopyHasZeroAlignedAte) {
  const Trajectory gt = circle(2.0, 400, 0.05);
  const Pose T = makePose(Mat3(Eigen::AngleAxisd(0.4, Vec3(0.2, 0.3, 1).normalized())), Vec3(3, 1, -1));
  const Trajectory est = transformed(gt, T);
  const auto r = evaluateTrajectory(est, gt);
  EXPECT_EQ(r.matched, 400u);
  EXPECT_LT(r.ate_aligned.rmse_m, 1e-9);
  EXPECT_LT(r.ate_aligned.rot_rmse_deg, 1e-6);
  EXPECT_GT(r.ate_raw.rmse_m, 1.0);
  EXPECT_TRUE(r.T_gt_est.isApprox(T.inverse(), 1e-9));
  // Relative errors ignore the global frame.
  EXPECT_GT(r.rpe.pairs, 0u);
  EXPECT_LT(r.rpe.trans_rmse_m, 1e-9);
  EXPECT_LT(r.rpe.rot_deg_per_m, 1e-6);
}

TEST(TrajectoryEval, RelateFramesAtTheFirstPoseOrByTheFit) {
  const Trajectory gt = circle(2.0, 200, 0.05);
  const Pose T = makePose(Mat3(Eigen::AngleAxisd(0.3, Vec3(0.1, 0.2, 1).normalized())), Vec3(1, -2, 0.3));
  const Trajectory est = transformed(gt, T.inverse());  // est world = T^-1 gt world
  EXPECT_TRUE(relateFrames(est, gt, "first").isApprox(T, 1e-9));
  EXPECT_TRUE(relateFrames(est, gt, "se3").isApprox(T, 1e-6));
  EXPECT_THROW(relateFrames(est, gt, "sim3"), std::invalid_argument);
  EXPECT_THROW(relateFrames(Trajectory(), gt, "first"), std::invalid_argument);
  std::vector<StampedPose> late{{gt.endTime() + fromSeconds(1.0), Pose::Identity()}};
  EXPECT_THROW(relateFrames(Trajectory(late), gt, "first"), std::invalid_argument);
}

TEST(TrajectoryEval, KnownOffsetAndScaleDrift) {
  const Trajectory gt = circle(2.0, 400, 0.05);
  // Constant 1 cm offset: raw ATE = 1 cm, aligned 0.
  const Trajectory shifted = transformed(gt, makePose(Mat3::Identity(), Vec3(0.01, 0, 0)));
  auto r = evaluateTrajectory(shifted, gt);
  EXPECT_NEAR(r.ate_raw.rmse_m, 0.01, 1e-12);
  EXPECT_NEAR(r.ate_raw.max_m, 0.01, 1e-12);
  EXPECT_LT(r.ate_aligned.rmse_m, 1e-9);
  // 1 % scale error: RPE 1 % of the distance travelled (chord vs. arc: within 0.02 %).
  std::vector<StampedPose> scaled;
  for (const auto& p : gt.poses()) {
    Pose T = p.T;
    T.translation() *= 1.01;
    scaled.push_back({p.t, T});
  }
  r = evaluateTrajectory(Trajectory(scaled), gt, {true, 1.0});
  EXPECT_NEAR(r.rpe.trans_percent, 1.0, 0.02);
}

TEST(TrajectoryEval, InterpolatesAndCountsUnmatched) {
  const Trajectory gt = circle(1.0, 100, 0.1);
  std::vector<StampedPose> est;
  for (const auto& p : gt.poses()) est.push_back({p.t + fromSeconds(0.05), p.T});  // half-way stamps
  const auto r = evaluateTrajectory(Trajectory(est), gt);
  EXPECT_EQ(r.unmatched, 1u);  // the last one lies after the ground truth
  EXPECT_EQ(r.matched, 99u);
  EXPECT_GT(r.ate_raw.rmse_m, 0.0);
  EXPECT_THROW(evaluateTrajectory(Trajectory(), gt), std::invalid_argument);
}

}  // namespace
}  // namespace crackscan::lio
