#include "cloud/crop.h"

#include <gtest/gtest.h>

namespace crackscan::cloud {
namespace {

// A 100 x 100 px pinhole camera at the origin looking along +z (identity calibration).
Calibration camera() {
  Calibration c;
  c.camera.width = c.camera.height = 100;
  c.camera.fx = c.camera.fy = 100;
  c.camera.cx = c.camera.cy = 50;
  return c;
}

TEST(Crop, ViewKeepsWhatACameraSeesWithinTheDepth) {
  io::PointCloud c;
  c.xyz = {{0, 0, 1.0f}, {0, 0, -1.0f}, {0, 0, 3.0f}, {2.0f, 0, 1.0f}, {0.1f, 0.1f, 0.5f}};
  c.setField("id", {0, 1, 2, 3, 4});
  const Trajectory traj({{0, Pose::Identity()}});
  const io::PointCloud v = cropToView(c, traj, camera(), 1.5);
  ASSERT_EQ(v.size(), 2u);  // in front within 1.5 m and inside the image; behind, too far, outside dropped
  EXPECT_DOUBLE_EQ(v.field("id")[0], 0);
  EXPECT_DOUBLE_EQ(v.field("id")[1], 4);
}

TEST(Crop, CameraPosesAndPathAreSpaced) {
  std::vector<StampedPose> poses;
  for (int i = 0; i <= 100; ++i) poses.push_back({i * 1000000, makePose(Quat::Identity(), Vec3(0.001 * i, 0, 0))});
  const Trajectory traj(poses);  // 10 cm in 1 mm steps
  EXPECT_EQ(cameraPath(traj, camera(), 0.05).size(), 3u);  // 0, 5, 10 cm
  EXPECT_EQ(cameraPoses(traj, camera(), 0.05, 10).size(), 3u);
  // The lever arm moves the path: T_imu_camera = T_imu_lidar * T_lidar_camera.
  Calibration lever = camera();
  lever.T_lidar_camera = makePose(Quat::Identity(), Vec3(0, 0.2, 0));
  EXPECT_NEAR(cameraPath(traj, lever).front().y(), 0.2, 1e-12);
}

}  // namespace
}  // namespace crackscan::cloud
