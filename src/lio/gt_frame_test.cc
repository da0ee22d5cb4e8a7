#include "lio/gt_frame.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "io/tum.h"

namespace crackscan::lio {
namespace {

namespace fs = std::filesystem;

Trajectory line(int n, const Pose& T_world) {
  std::vector<StampedPose> poses;
  for (int i = 0; i < n; ++i) {
    const double a = 0.1 * i;
    poses.push_back({fromSeconds(10.0 + 0.1 * i),
                     T_world * makePose(Mat3(Eigen::AngleAxisd(a, Vec3::UnitZ())), Vec3(a, std::sin(a), 0.2 * a))});
  }
  return Trajectory(std::move(poses));
}

TEST(GtFromEstFrame, RecoversTheFrameRelation) {
  const fs::path dir = fs::temp_directory_path() / "crackscan_gt_frame_test";
  fs::create_directories(dir);
  const Pose T_gt_est = makePose(Mat3(Eigen::AngleAxisd(0.4, Vec3(1, 2, 3).normalized())), Vec3(1, -2, 0.5));
  io::writeTum((dir / "gt_body.tum").string(), line(30, T_gt_est));
  io::writeTum((dir / "est.tum").string(), line(30, Pose::Identity()));
  const std::string est = (dir / "est.tum").string();
  EXPECT_TRUE(gtFromEstFrame(est, dir.string()).isApprox(T_gt_est, 1e-6));
  EXPECT_TRUE(gtFromEstFrame(est, dir.string(), "se3").isApprox(T_gt_est, 1e-5));
  EXPECT_THROW(gtFromEstFrame(est, dir.string(), "sim3"), std::invalid_argument);
  // A first pose before the ground truth starts.
  std::vector<StampedPose> early = line(30, Pose::Identity()).poses();
  early.insert(early.begin(), {fromSeconds(1.0), Pose::Identity()});
  io::writeTum((dir / "early.tum").string(), Trajectory(early));
  EXPECT_THROW(gtFromEstFrame((dir / "early.tum").string(), dir.string()), std::runtime_error);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace crackscan::lio
