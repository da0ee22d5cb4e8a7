#include "calib/observability.h"

#include <gtest/gtest.h>

#include <cmath>

namespace crackscan::calib {
namespace {

const Pose kOptimum = makePose(expSO3(Vec3(0.1, -0.2, 0.3)), Vec3(0.05, -0.02, 0.1));

/// A cost with a known shape in the optimum's axis coordinates plus deterministic bumps of
/// amplitude `bump`.
double shapedCost(const Pose& T, const Eigen::Matrix<double, 6, 6>& H, double bump) {
  const Eigen::Matrix<double, 6, 1> x = axisCoordinates(kOptimum, T);
  double b = 0;
  for (int a = 0; a < 6; ++a) b += std::sin(1e3 * x(a) + a);
  return 0.8 + 0.5 * x.dot(H * x) + bump * b / 6;
}

/// Two searches that both ended at the optimum, and options that also require the cost to curve up.
const std::vector<std::pair<Pose, double>> kAgreeing{{kOptimum, 0.8}, {kOptimum, 0.8}};
ObservabilityOptions curvatureToo() {
  ObservabilityOptions o;
  o.require_curvature = true;
  o.per_axis = true;
  return o;
}
/// Verdicts per axis (the default is one verdict for the whole pose).
ObservabilityOptions perAxis() {
  ObservabilityOptions o;
  o.per_axis = true;
  return o;
}

/// Curvature per axis in cost units per unit^2 ([deg] or [m]).
Eigen::Matrix<double, 6, 6> diagonalCurvature(double rot, double trans) {
  Eigen::Matrix<double, 6, 1> d;
  d << rot, rot, rot, trans, trans, trans;
  return d.asDiagonal();
}

TEST(Observability, CoordinatesRoundTrip) {
  Eigen::Matrix<double, 6, 1> x;
  x << 0.3, -0.2, 0.1, 0.004, -0.002, 0.01;
  const Pose T = poseFromAxisCoordinates(kOptimum, x);
  EXPECT_TRUE(axisCoordinates(kOptimum, T).isApprox(x, 1e-9));
}

TEST(Observability, SharpAxesAreObservedAndAFlatOneIsNot) {
  // 0.05 deg off costs 0.5 * 4 * 0.05^2 = 0.005; 1 mm off costs 0.5 * 4e4 * 1e-6 = 0.02.
  Eigen::Matrix<double, 6, 6> H = diagonalCurvature(4.0, 4e4);
  H(5, 5) = 0;  // tz does not change the cost at all
  const auto cost = [&](const Pose& T) { return shapedCost(T, H, 1e-5); };
  const Observability o = assessObservability(cost, kOptimum, kAgreeing, curvatureToo());
  for (int a = 0; a < 5; ++a) EXPECT_TRUE(o.axes[a].observed) << o.axes[a].name << " " << o.axes[a].resolution;
  EXPECT_FALSE(o.axes[5].observed);
  EXPECT_EQ(o.unobservedAxes(), "tz");
  EXPECT_FALSE(o.allObserved());
  EXPECT_GT(o.axes[5].resolution, 0.003);
  EXPECT_LT(o.fit_residual, 1e-4);
}

TEST(Observability, AValleyOfTwoCoupledAxesMarksBoth) {
  // Only ry + 20 * tx is constrained (a shift a rotation mimics at one depth): ry and tx each
  // curve up alone, but their valley is flat.
  Eigen::Matrix<double, 6, 1> v = Eigen::Matrix<double, 6, 1>::Zero();
  v(1) = 1, v(3) = 20;
  Eigen::Matrix<double, 6, 6> H = diagonalCurvature(4.0, 4e4);
  H(1, 1) = H(3, 3) = H(1, 3) = H(3, 1) = 0;
  H += 4.0 * v * v.transpose();
  const auto cost = [&](const Pose& T) { return shapedCost(T, H, 1e-5); };
  const Observability o = assessObservability(cost, kOptimum, kAgreeing, curvatureToo());
  EXPECT_EQ(o.unobservedAxes(), "ry tx");
}

TEST(Observability, BumpsBeyondTheCurvatureMakeAnAxisUnresolved) {
  // Same curvature, but bumps of 0.01: a 0.1 deg offset (0.02 cost) no longer stands out.
  const Eigen::Matrix<double, 6, 6> H = diagonalCurvature(4.0, 4e4);
  const Observability sharp =
      assessObservability([&](const Pose& T) { return shapedCost(T, H, 1e-5); }, kOptimum, kAgreeing, curvatureToo());
  const Observability bumpy =
      assessObservability([&](const Pose& T) { return shapedCost(T, H, 0.01); }, kOptimum, kAgreeing, curvatureToo());
  EXPECT_TRUE(sharp.allObserved());
  EXPECT_GT(bumpy.fit_residual, 10 * sharp.fit_residual);
  EXPECT_GT(bumpy.axes[0].resolution, 5 * sharp.axes[0].resolution);
}

TEST(Observability, StartsThatDisagreeWithinTheBandMarkTheAxis) {
  const Eigen::Matrix<double, 6, 6> H = diagonalCurvature(4.0, 4e4);
  const auto cost = [&](const Pose& T) { return shapedCost(T, H, 1e-5); };
  Eigen::Matrix<double, 6, 1> x = Eigen::Matrix<double, 6, 1>::Zero();
  x(4) = 0.006;  // another start ended 6 mm along ty at the same cost
  const Pose other = poseFromAxisCoordinates(kOptimum, x);
  x(4) = 0, x(0) = 2.0;  // and one 2 deg away at a clearly higher cost: a failed search, not a disagreement
  const Pose failed = poseFromAxisCoordinates(kOptimum, x);
  const Observability o = assessObservability(cost, kOptimum, {{kOptimum, 0.8}, {other, 0.8}, {failed, 0.9}}, perAxis());
  EXPECT_EQ(o.agreeing_starts, 2);
  EXPECT_NEAR(o.axes[4].start_spread, 0.006, 1e-9);
  EXPECT_EQ(o.unobservedAxes(), "ty");
}

TEST(Observability, WithoutAgreeingStartsNothingIsObserved) {
  // The default verdict is the agreement: a sharp cost alone, or a single search, is not enough.
  const Eigen::Matrix<double, 6, 6> H = diagonalCurvature(4.0, 4e4);
  const auto cost = [&](const Pose& T) { return shapedCost(T, H, 1e-5); };
  EXPECT_EQ(assessObservability(cost, kOptimum, {}).unobservedAxes(), "rx ry rz tx ty tz");
  EXPECT_EQ(assessObservability(cost, kOptimum, {{kOptimum, 0.8}}).agreeing_starts, 1);
  EXPECT_TRUE(assessObservability(cost, kOptimum, kAgreeing).allObserved());
  // Without require_curvature a flat axis on which the starts agree counts as observed.
  Eigen::Matrix<double, 6, 6> flat = H;
  flat(5, 5) = 0;
  EXPECT_TRUE(assessObservability([&](const Pose& T) { return shapedCost(T, flat, 1e-5); }, kOptimum, kAgreeing)
                  .allObserved());
}

TEST(Observability, StartsMustAgreeWithinHalfTheToleranceAndHalvesWithinIt) {
  const Eigen::Matrix<double, 6, 6> H = diagonalCurvature(4.0, 4e4);
  const auto cost = [&](const Pose& T) { return shapedCost(T, H, 1e-5); };
  Eigen::Matrix<double, 6, 1> x = Eigen::Matrix<double, 6, 1>::Zero();
  x(5) = 0.002;  // 2 mm along tz: inside the 3 mm tolerance, outside half of it
  const Pose tz2 = poseFromAxisCoordinates(kOptimum, x);
  EXPECT_EQ(assessObservability(cost, kOptimum, {{kOptimum, 0.8}, {tz2, 0.8}}, perAxis()).unobservedAxes(), "tz");
  EXPECT_TRUE(assessObservability(cost, kOptimum, kAgreeing, {}, {tz2, kOptimum}).allObserved());
  x(5) = 0.004;
  const Observability o = assessObservability(cost, kOptimum, kAgreeing, perAxis(), {poseFromAxisCoordinates(kOptimum, x)});
  EXPECT_NEAR(o.axes[5].subset_spread, 0.004, 1e-9);
  EXPECT_EQ(o.unobservedAxes(), "tz");
  // One verdict for the whole pose (the default): one failing axis makes all six not observed,
  // while `passed` keeps what each axis's own tests said.
  const Observability whole = assessObservability(cost, kOptimum, kAgreeing, {}, {poseFromAxisCoordinates(kOptimum, x)});
  EXPECT_EQ(whole.unobservedAxes(), "rx ry rz tx ty tz");
  EXPECT_TRUE(whole.axes[0].passed);
  EXPECT_FALSE(whole.axes[5].passed);
}

TEST(Observability, BadOptionsNameTheField) {
  ObservabilityOptions o;
  o.samples = 10;
  try {
    assessObservability([](const Pose&) { return 0.0; }, kOptimum, {}, o);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("samples"), std::string::npos);
  }
}

}  // namespace
}  // namespace crackscan::calib
