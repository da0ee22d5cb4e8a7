#include "core/pose.h"

#include <gtest/gtest.h>

namespace crackscan {
namespace {

TEST(Pose, InterpolationMidpointOfRotationAboutZ) {
  const Pose a = makePose(Quat::Identity(), Vec3(0, 0, 0));
  const Pose b = makePose(Quat(Eigen::AngleAxisd(M_PI / 2, Vec3::UnitZ())), Vec3(2, 4, -6));
  const Pose m = interpolatePose(a, b, 0.25);
  const Eigen::AngleAxisd aa(m.linear());
  EXPECT_NEAR(aa.angle(), M_PI / 8, 1e-12);
  EXPECT_NEAR(aa.axis().z(), 1.0, 1e-12);
  EXPECT_TRUE(m.translation().isApprox(Vec3(0.5, 1, -1.5), 1e-12));
}

TEST(Pose, SlerpTakesShortestPath) {
  const Pose a = makePose(Quat(Eigen::AngleAxisd(0.1, Vec3::UnitX())), Vec3::Zero());
  const Pose b = makePose(Quat(Eigen::AngleAxisd(-0.1, Vec3::UnitX())), Vec3::Zero());
  const Eigen::AngleAxisd aa(interpolatePose(a, b, 0.5).linear());
  EXPECT_NEAR(aa.angle(), 0.0, 1e-12);
}

TEST(Trajectory, InterpolatesAndRefusesOutsideRange) {
  Trajectory traj({{1000, makePose(Quat::Identity(), Vec3(0, 0, 0))},
                   {2000, makePose(Quat::Identity(), Vec3(1, 0, 0))},
                   {4000, makePose(Quat::Identity(), Vec3(1, 2, 0))}});
  EXPECT_NEAR(traj.at(1500).translation().x(), 0.5, 1e-12);
  EXPECT_NEAR(traj.at(3000).translation().y(), 1.0, 1e-12);
  EXPECT_NEAR(traj.at(4000).translation().y(), 2.0, 1e-12);
  EXPECT_THROW(traj.at(999), std::out_of_range);
  EXPECT_THROW(traj.at(4001), std::out_of_range);
  EXPECT_FALSE(traj.tryAt(5000).has_value());
  try {
    traj.at(5000);
  } catch (const std::out_of_range& e) {
    EXPECT_NE(std::string(e.what()).find("outside the range"), std::string::npos);
  }
}

TEST(Trajectory, RejectsNonIncreasingStamps) {
  EXPECT_THROW(Trajectory({{10, Pose::Identity()}, {10, Pose::Identity()}}), std::invalid_argument);
  Trajectory t;
  t.push_back({5, Pose::Identity()});
  EXPECT_THROW(t.push_back({4, Pose::Identity()}), std::invalid_argument);
  EXPECT_THROW(Trajectory().at(0), std::out_of_range);
}

TEST(SO3, ExpLogRoundTrip) {
  const Vec3 w(0.3, -0.2, 1.1);
  EXPECT_TRUE(logSO3(expSO3(w)).isApprox(w, 1e-12));
  EXPECT_TRUE(expSO3(Vec3::Zero()).isApprox(Mat3::Identity()));
}

TEST(Time, SecondsRoundTripKeepsNanosecondsForAbsoluteStamps) {
  const TimeNs t = 1700000000123456789LL;
  EXPECT_NEAR(static_cast<double>(fromSeconds(toSeconds(t)) - t), 0.0, 300.0);  // double has ~240 ns here
  EXPECT_EQ(formatStampSeconds6(1700000000123456789LL), "1700000000.123457");
  EXPECT_EQ(fromSecNsec(3, 5), 3000000005LL);
}

}  // namespace
}  // namespace crackscan
