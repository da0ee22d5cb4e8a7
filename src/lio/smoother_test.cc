#include "lio/smoother.h"

#include <gtest/gtest.h>

#include <stdexcept>

namespace crackscan::lio {
namespace {

FilterStep step(TimeNs t, const NavState& prior, const NavState& posterior, double var_prior, double var_post) {
  FilterStep s;
  s.t = t;
  s.prior = prior;
  s.posterior = posterior;
  s.P_prior = var_prior * Eigen::MatrixXd::Identity(kBaseDim, kBaseDim);
  s.P_posterior = var_post * Eigen::MatrixXd::Identity(kBaseDim, kBaseDim);
  s.Phi = Eigen::MatrixXd::Identity(kBaseDim, kBaseDim);
  return s;
}

TEST(Smoother, LastStateIsTheFilters) {
  NavState a, b;
  b.p = Vec3(1, 2, 3);
  const auto r = smoothSteps({step(0, a, a, 1, 1), step(1, a, b, 2, 1)});
  ASSERT_EQ(r.states.size(), 2u);
  EXPECT_NEAR((r.states[1].p - b.p).norm(), 0, 1e-12);
}

TEST(Smoother, LateCorrectionGoesBackByTheCovarianceRatio) {
  // Random walk: P-[1] = P+[0] + q. A correction d at step 1 moves step 0 by P+[0] / P-[1] d.
  const double a = 4e-4, q = 1e-4;
  NavState x0, x1;
  x1.p = Vec3(0.1, 0, 0);
  const auto r = smoothSteps({step(0, x0, x0, a, a), step(TimeNs(1), x0, x1, a + q, 1e-6)});
  EXPECT_NEAR(r.states[0].p.x(), 0.1 * a / (a + q), 1e-9);
  EXPECT_NEAR(r.states[0].p.y(), 0.0, 1e-12);
  EXPECT_NEAR(r.max_correction_m, 0.1 * a / (a + q), 1e-9);
  EXPECT_EQ(r.max_correction_t, TimeNs(0));
}

TEST(Smoother, VelocityCorrectionMovesEarlierPositionsThroughTheModel) {
  // p[k+1] = p[k] + dt v[k]: a velocity learned at the end is carried back to the positions.
  const double dt = 0.1;
  const int n = 5;
  std::vector<FilterStep> steps;
  NavState x;
  for (int k = 0; k < n; ++k) {
    FilterStep s = step(TimeNs(k), x, x, 1.0, 1.0);
    s.Phi.block<3, 3>(kPos, kVel) = dt * Mat3::Identity();
    if (k > 0) s.P_prior = s.Phi * steps.back().P_posterior * s.Phi.transpose() + 1e-6 * Eigen::MatrixXd::Identity(kBaseDim, kBaseDim);
    steps.push_back(s);
  }
  // The last update says: the rig was at p = 0.4 moving at 1 m/s all along (0.1 m per step).
  steps.back().posterior.p = Vec3(0.4, 0, 0);
  steps.back().posterior.v = Vec3(1.0, 0, 0);
  const auto r = smoothSteps(steps);
  for (int k = 0; k + 1 < n; ++k) EXPECT_LT(r.states[k].p.x(), r.states[k + 1].p.x()) << k;
  EXPECT_GT(r.states[0].v.x(), 0.5);
}

TEST(Smoother, SizesMustAgree) {
  NavState x;
  std::vector<FilterStep> steps = {step(0, x, x, 1, 1), step(1, x, x, 1, 1)};
  steps[1].Phi = Eigen::MatrixXd::Identity(kFullDim, kFullDim);
  try {
    smoothSteps(steps);
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("step 1"), std::string::npos) << e.what();
  }
}

TEST(Smoother, CorrectionsAreInterpolatedBetweenScanEndsAndHeldOutside) {
  const std::vector<StampedPose> filtered = {{100, Pose::Identity()}, {200, Pose::Identity()}};
  Pose moved = Pose::Identity();
  moved.translation() = Vec3(1, 0, 0);
  const std::vector<StampedPose> smoothed = {{100, Pose::Identity()}, {200, moved}};
  Pose up = Pose::Identity();
  up.translation() = Vec3(0, 0, 2);
  const Trajectory imu({{50, up}, {150, up}, {200, up}, {250, up}});
  const Trajectory out = applyCorrections(imu, filtered, smoothed);
  ASSERT_EQ(out.size(), 4u);
  EXPECT_NEAR((out.poses()[0].T.translation() - Vec3(0, 0, 2)).norm(), 0, 1e-12);
  EXPECT_NEAR((out.poses()[1].T.translation() - Vec3(0.5, 0, 2)).norm(), 0, 1e-12);
  EXPECT_NEAR((out.poses()[2].T.translation() - Vec3(1, 0, 2)).norm(), 0, 1e-12);
  EXPECT_NEAR((out.poses()[3].T.translation() - Vec3(1, 0, 2)).norm(), 0, 1e-12);
  EXPECT_THROW(applyCorrections(imu, filtered, {smoothed.front()}), std::invalid_argument);
}

}  // namespace
}  // namespace crackscan::lio
